"""What VPG, TRPO and PPO have in common: the experience buffer and the loop that collects one epoch.

All three algorithms repeat the same cycle:

1. run the current policy in the environment for ``steps_per_epoch`` steps (:func:`collect_epoch`),
   storing every transition in a :class:`GAEBuffer`;
2. when a trajectory ends (or is cut), compute its GAE-lambda advantages and rewards-to-go
   (:meth:`GAEBuffer.finish_path`);
3. update the policy and the value function on the whole batch (this part differs per algorithm);
4. log the epoch's diagnostics (:func:`log_epoch`) and save a checkpoint.

**Terminated vs truncated.** Gymnasium tells two kinds of episode end apart. ``terminated`` means the MDP
really ended (the pole fell): there is no future reward, so the return after the last state is 0.
``truncated`` means we stopped for an outside reason (a time limit, ``max_ep_len``, or the end of the epoch)
although the episode could have continued; then the rewards we did not see are estimated by the value
function, V(s_T), the "bootstrap" value.
"""
import time

import numpy as np
import torch
from gymnasium import spaces

from spinup_lite.debug import bugs
from spinup_lite.utils import parallel
from spinup_lite.utils.errors import UserError


def discount_cumsum(x, discount):
    """Discounted cumulative sums from each index to the end: ``y[t] = sum_k discount**k * x[t+k]``.

    Args:
        x (array-like): ``[T]`` values (rewards, or TD residuals); integers are fine.
        discount (float): the factor applied per step into the future.

    Returns:
        np.ndarray ``[T]`` of floats: the dtype of ``x`` when that is a float type (float32 buffers stay
        float32), float64 otherwise (integer rewards would be rounded down).

    Example: ``discount_cumsum([1, 1, 1], 0.5)`` is ``array([1.75, 1.5, 1.0])``.
    """
    x = np.asarray(x)
    out = np.zeros(x.shape, dtype=x.dtype if np.issubdtype(x.dtype, np.floating) else np.float64)
    running = 0.0
    for t in reversed(range(len(x))):  # y[t] = x[t] + discount * y[t+1]
        running = x[t] + discount * running
        out[t] = running
    return out


class GAEBuffer:
    """Stores one epoch of on-policy experience and computes GAE-lambda advantages.

    Every array is allocated once, with room for exactly ``size`` steps (this process's share of an
    epoch). During a trajectory, :meth:`store` records each step's observation, action and reward. When the
    trajectory ends, :meth:`finish_path` receives the values V(s_t) and log-probabilities log pi(a_t|s_t)
    of its steps (computed for the whole trajectory at once: the policy does not change during an epoch)
    and fills in advantages and rewards-to-go. At the end of the epoch, :meth:`get` hands everything to
    the update as torch tensors and empties the buffer.

    Args:
        obs_shape (tuple): shape of one observation, e.g. ``(obs_dim,)``.
        act_shape (tuple): shape of one action: ``(act_dim,)`` for Box, ``()`` for Discrete.
        size (int): number of steps the buffer holds.
        gamma (float): discount factor, in [0, 1].
        lam (float): GAE lambda, in [0, 1] (0: one-step TD advantage; 1: Monte-Carlo return minus V).
    """

    def __init__(self, obs_shape, act_shape, size, gamma=0.99, lam=0.95):
        self.obs_buf = np.zeros((size,) + tuple(obs_shape), dtype=np.float32)
        self.act_buf = np.zeros((size,) + tuple(act_shape), dtype=np.float32)
        self.rew_buf = np.zeros(size, dtype=np.float32)
        self.val_buf = np.zeros(size, dtype=np.float32)   # V(s_t) under the critic of this epoch
        self.logp_buf = np.zeros(size, dtype=np.float32)  # log pi(a_t|s_t) under the policy that acted
        self.adv_buf = np.zeros(size, dtype=np.float32)   # GAE-lambda advantages
        self.ret_buf = np.zeros(size, dtype=np.float32)   # rewards-to-go, the targets for V
        self.gamma, self.lam = gamma, lam
        self.ptr = 0              # where the next step goes
        self.path_start_idx = 0   # where the current trajectory began
        self.max_size = size

    def store(self, obs, act, rew):
        """Append one step: the observation, the action taken in it, and the reward received."""
        assert self.ptr < self.max_size, "buffer full: call get() before storing more"
        self.obs_buf[self.ptr] = obs
        self.act_buf[self.ptr] = act
        self.rew_buf[self.ptr] = rew
        self.ptr += 1

    def current_path(self):
        """Observations ``[n, *obs_shape]`` and actions ``[n, *act_shape]`` of the open trajectory.

        They are tensors sharing memory with the buffer (no copy), for evaluating V and log pi on them.
        """
        path = slice(self.path_start_idx, self.ptr)
        return torch.from_numpy(self.obs_buf[path]), torch.from_numpy(self.act_buf[path])

    def finish_path(self, vals, logps, last_val=0.0):
        """Close the current trajectory of ``n`` steps: store its estimates, compute its targets.

        Args:
            vals (array ``[n]``): V(s_t) for each step of the trajectory.
            logps (array ``[n]``): log pi(a_t|s_t) for each step, under the policy that acted.
            last_val (float): the value of the state *after* the last stored step: 0 if the episode
                terminated, V(s_T) if it was truncated (time limit, ``max_ep_len``, end of the epoch).

        With rewards ``r_t``, values ``V_t`` and ``V_T = last_val``:
        ``delta_t = r_t + gamma * V_{t+1} - V_t``, advantage ``A_t = sum_k (gamma*lam)**k * delta_{t+k}``,
        reward-to-go ``R_t = sum_k gamma**k * r_{t+k} + gamma**(T-t) * last_val``.
        """
        path = slice(self.path_start_idx, self.ptr)
        self.val_buf[path] = vals
        self.logp_buf[path] = logps
        rews = np.append(self.rew_buf[path], last_val)
        vals = np.append(self.val_buf[path], last_val)
        deltas = rews[:-1] + self.gamma * vals[1:] - vals[:-1]
        self.adv_buf[path] = discount_cumsum(deltas, self.gamma * self.lam)
        # The bootstrap value sits after the last reward, so it enters every reward-to-go, discounted.
        self.ret_buf[path] = discount_cumsum(rews, self.gamma)[:-1]
        self.path_start_idx = self.ptr

    def get(self):
        """Return the epoch's data as float32 tensors and reset the buffer (it must be full).

        Advantages are normalized to mean 0 and standard deviation 1, with the statistics taken over the
        buffers of *all* processes, so every process scales its advantages the same way.

        Returns:
            dict with ``obs`` ``[size, *obs_shape]``, ``act`` ``[size, *act_shape]``, ``ret`` ``[size]``,
            ``adv`` ``[size]``, ``logp`` ``[size]``.
        """
        assert self.ptr == self.max_size, "the buffer must be full before get()"
        assert self.path_start_idx == self.ptr, "call finish_path() before get()"
        self.ptr, self.path_start_idx = 0, 0
        adv_mean, adv_std = parallel.statistics_scalar(self.adv_buf)
        adv = (self.adv_buf - adv_mean) / (adv_std + 1e-8)
        adv = self.adv_buf if bugs.on("advantage_not_normalized") else adv   # debugging atlas: off by default
        adv = -adv if bugs.on("advantage_sign_flipped") else adv             # debugging atlas: off by default
        data = dict(obs=self.obs_buf, act=self.act_buf, ret=self.ret_buf, adv=adv, logp=self.logp_buf)
        # Copies, so that the next epoch's writes into the buffer cannot change these tensors.
        return {k: torch.tensor(v, dtype=torch.float32) for k, v in data.items()}


def local_steps_per_epoch(steps_per_epoch):
    """This process's share of an epoch's steps (the epoch is split evenly over the processes)."""
    local_steps = steps_per_epoch // parallel.num_procs()
    if local_steps < 1:
        raise UserError("steps_per_epoch=%d is smaller than the number of processes (%d); use more steps "
                        "per epoch or fewer processes" % (steps_per_epoch, parallel.num_procs()))
    return local_steps


def make_buffer(env, local_steps, gamma, lam):
    """A :class:`GAEBuffer` shaped for ``env``'s spaces, holding ``local_steps`` steps."""
    return GAEBuffer(env.observation_space.shape, env.action_space.shape, local_steps, gamma, lam)


def collect_epoch(env, ac, buf, logger, max_ep_len):
    """Run the policy in ``env`` until ``buf`` is full, closing each trajectory as it ends.

    The epoch starts with a fresh ``env.reset()`` (so a resumed run picks up exactly where it stopped).
    Logged into ``logger`` (an EpochLogger): ``VVals`` for every step, ``EpRet`` and ``EpLen`` for every
    episode that ended within the epoch. An episode the epoch cuts short is bootstrapped but not logged,
    because its partial return would drag the average down.

    Each step only *samples* an action (``ac.act``). The value estimates and log-probabilities the update
    needs are computed once per trajectory, as one batch, when it ends: the networks do not change during
    the epoch, so the numbers are the same, and one batched pass costs far less than a thousand tiny ones.

    Args:
        env (gymnasium.Env): the environment.
        ac: an actor-critic with ``act(obs)``, ``pi(obs, act) -> (distribution, logp)`` and ``v(obs)``.
        buf (GAEBuffer): an empty buffer; ``buf.max_size`` is the number of steps taken.
        logger (EpochLogger): where to store the per-step and per-episode diagnostics.
        max_ep_len (int): cut (and bootstrap) an episode after this many steps, whatever the env says.
    """
    n_steps = buf.max_size
    box_actions = isinstance(env.action_space, spaces.Box)
    if box_actions:
        low, high = env.action_space.low, env.action_space.high
    # One float32 tensor reused for every observation: filling it through a numpy view of the same memory
    # converts the env's float64 observation without allocating a new tensor on each step.
    obs_tensor = torch.zeros(env.observation_space.shape, dtype=torch.float32)
    obs_tensor = obs_tensor.double() if bugs.on("observations_float64") else obs_tensor   # debugging atlas
    obs_array = obs_tensor.numpy()
    vvals = []

    obs, _ = env.reset()
    ep_ret, ep_len = 0.0, 0
    for t in range(n_steps):
        obs_array[...] = obs
        a = ac.act(obs_tensor)
        # The policy's Gaussian is unbounded: the buffer keeps the raw action (its log-probability is what
        # the update needs); only the environment sees it clipped to the action bounds.
        # (ndarray.clip rather than np.clip: the same result, with a third of np.clip's call overhead.)
        next_obs, rew, terminated, truncated, _ = env.step(a.clip(low, high) if box_actions else a)
        buf.store(obs_array, a, rew)
        ep_ret += rew
        ep_len += 1
        obs = next_obs

        episode_over = terminated or truncated or ep_len == max_ep_len
        epoch_ended = t == n_steps - 1
        if episode_over or epoch_ended:
            path_obs, path_act = buf.current_path()
            obs_array[...] = obs
            with torch.no_grad():
                _, logps = ac.pi(path_obs, path_act)
                vals = ac.v(path_obs)
                # After a terminal state nothing follows; after a truncation, V(s_T) stands in for the
                # rewards we did not get to see.
                terminal = terminated
                terminal = episode_over if bugs.on("truncation_as_terminal") else terminal   # debugging atlas
                terminal = False if bugs.on("done_ignored") else terminal                     # debugging atlas
                last_val = 0.0 if terminal else float(ac.v(obs_tensor))
            buf.finish_path(vals.numpy(), logps.numpy(), last_val)
            vvals.append(vals.numpy())
            if episode_over:
                logger.store(EpRet=ep_ret, EpLen=ep_len)
                if not epoch_ended:
                    obs, _ = env.reset()
                    ep_ret, ep_len = 0.0, 0
    logger.store(VVals=np.concatenate(vvals))


def value_loss(ac, data):
    """Mean squared error between the critic's V(s_t) and the rewards-to-go ``data['ret']`` (a scalar tensor)."""
    return ((ac.v(data["obs"]) - data["ret"]) ** 2).mean()


def fit_value_function(ac, vf_optimizer, data, train_v_iters):
    """Regress V on the rewards-to-go: ``train_v_iters`` full-batch steps of ``vf_optimizer``.

    Gradients are averaged over processes before each step, so all copies of the critic stay identical.

    Returns:
        (float, float): the value loss before and after the steps (this process's batch).
    """
    with torch.no_grad():
        loss_before = value_loss(ac, data).item()
    for _ in range(train_v_iters):
        vf_optimizer.zero_grad()
        loss = value_loss(ac, data)
        loss.backward()
        parallel.avg_grads(ac.v)
        vf_optimizer.step()
    with torch.no_grad():
        loss_after = value_loss(ac, data).item()
    return loss_before, loss_after


def restore_checkpoint(ckpt, **objects):
    """Load the state_dicts of a checkpoint into the matching objects (network, optimizers).

    Args:
        ckpt (dict or None): what ``logger.load_checkpoint`` returned.
        **objects: ``name=object`` pairs; ``ckpt[name]`` is loaded into each with ``load_state_dict``.

    Returns:
        (int, Stopwatch): the first epoch still to run (0 for a fresh run), and a stopwatch that continues
        the saved training time.
    """
    if ckpt is None:
        return 0, Stopwatch()
    for name, obj in objects.items():
        obj.load_state_dict(ckpt[name])
    return int(ckpt["epoch"]) + 1, Stopwatch(float(ckpt.get("elapsed_time", 0.0)))


def log_epoch(logger, epoch, total_env_interacts, elapsed_time, extra_keys=()):
    """Log the diagnostics every on-policy algorithm reports, in Spinning Up's order, then dump the row.

    Args:
        logger (EpochLogger): holds the values stored during the epoch.
        epoch (int): the epoch just finished (0-based).
        total_env_interacts (int): environment steps so far, summed over all processes.
        elapsed_time (float): seconds of training so far (continues across a resume).
        extra_keys (sequence of str): algorithm-specific stored keys logged (as averages) before Time,
            e.g. ``('ClipFrac', 'StopIter')`` for PPO.
    """
    logger.log_tabular("Epoch", epoch)
    logger.log_tabular("EpRet", with_min_and_max=True)
    logger.log_tabular("EpLen", average_only=True)
    logger.log_tabular("VVals", with_min_and_max=True)
    logger.log_tabular("TotalEnvInteracts", total_env_interacts)
    for key in ("LossPi", "LossV", "DeltaLossPi", "DeltaLossV", "Entropy", "KL") + tuple(extra_keys):
        logger.log_tabular(key, average_only=True)
    logger.log_tabular("Time", elapsed_time)
    logger.dump_tabular()


def seed_everything(seed, env):
    """Seed torch, numpy, the environment and its action space; each process gets its own seed.

    Returns:
        int: the seed actually used by this process, ``seed + 10000 * proc_id()``.
    """
    seed = seed + 10000 * parallel.proc_id()
    torch.manual_seed(seed)
    np.random.seed(seed)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return seed


class Stopwatch:
    """Seconds of training so far, continuing from ``already_elapsed`` (the time saved before a resume)."""

    def __init__(self, already_elapsed=0.0):
        self.start = time.time() - already_elapsed

    def elapsed(self):
        return time.time() - self.start
