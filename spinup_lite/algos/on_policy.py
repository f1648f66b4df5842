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
from spinup_lite.utils import checks, parallel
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

    With ``num_envs`` environments stepped side by side, the rows are in time order, all environments' steps
    of time ``t`` together (rows ``t * num_envs`` to ``(t + 1) * num_envs``), and each environment's
    trajectories are finished on their own, with their own bootstrap value: GAE never runs from one
    environment into another. With one environment this is exactly the single-stream buffer of Spinning Up.

    Args:
        obs_shape (tuple): shape of one observation, e.g. ``(obs_dim,)``.
        act_shape (tuple): shape of one action: ``(act_dim,)`` for Box, ``()`` for Discrete.
        size (int): number of steps the buffer holds, summed over the environments.
        gamma (float): discount factor, in [0, 1].
        lam (float): GAE lambda, in [0, 1] (0: one-step TD advantage; 1: Monte-Carlo return minus V).
        num_envs (int): environments stepped together; must divide ``size``.
    """

    def __init__(self, obs_shape, act_shape, size, gamma=0.99, lam=0.95, num_envs=1):
        assert size % num_envs == 0, "size must be a multiple of num_envs"
        self.obs_buf = np.zeros((size,) + tuple(obs_shape), dtype=np.float32)
        self.act_buf = np.zeros((size,) + tuple(act_shape), dtype=np.float32)
        self.rew_buf = np.zeros(size, dtype=np.float32)
        self.val_buf = np.zeros(size, dtype=np.float32)   # V(s_t) under the critic of this epoch
        self.logp_buf = np.zeros(size, dtype=np.float32)  # log pi(a_t|s_t) under the policy that acted
        self.adv_buf = np.zeros(size, dtype=np.float32)   # GAE-lambda advantages
        self.ret_buf = np.zeros(size, dtype=np.float32)   # rewards-to-go, the targets for V
        self.gamma, self.lam = gamma, lam
        self.num_envs, self.steps_per_env = num_envs, size // num_envs
        # Views [steps_per_env, num_envs, ...] of the same memory: [t, i] is environment i's step t, so
        # store() writes a whole time step with one (cheap) integer index, and [start:end, i] is a
        # trajectory of environment i.
        self.by_step = {name: getattr(self, name + "_buf").reshape((self.steps_per_env, num_envs)
                                                                    + getattr(self, name + "_buf").shape[1:])
                        for name in ("obs", "act", "rew", "val", "logp", "adv", "ret")}
        # (The three store() writes to, as attributes: it runs on every step, a dict look-up is not free.)
        self._obs_steps, self._act_steps, self._rew_steps = (self.by_step[name] for name in ("obs", "act", "rew"))
        self.ptr = 0                                              # the time step stored next (per environment)
        self.path_start = np.zeros(num_envs, dtype=np.int64)      # where each environment's trajectory began
        self.max_size = size

    def store(self, obs, act, rew):
        """Append one time step of every environment: observations, actions taken in them, rewards received.

        Shapes ``[num_envs, *obs_shape]``, ``[num_envs, *act_shape]`` and ``[num_envs]``; with one
        environment, one step's ``[*obs_shape]``, ``[*act_shape]`` and a scalar do as well.
        """
        assert self.ptr < self.steps_per_env, "buffer full: call get() before storing more"
        t = self.ptr
        self._obs_steps[t], self._act_steps[t], self._rew_steps[t] = obs, act, rew
        self.ptr = t + 1

    def _path(self, env):
        """Index of environment ``env``'s open trajectory in the ``by_step`` views."""
        return slice(int(self.path_start[env]), self.ptr), env

    def current_path(self, env=0):
        """Observations ``[n, *obs_shape]`` and actions ``[n, *act_shape]`` of environment ``env``'s open trajectory.

        They are tensors sharing memory with the buffer (no copy), for evaluating V and log pi on them.
        """
        path = self._path(env)
        return torch.from_numpy(self.by_step["obs"][path]), torch.from_numpy(self.by_step["act"][path])

    def finish_path(self, vals, logps, last_val=0.0, env=0):
        """Close the current trajectory of ``n`` steps of environment ``env``: store its estimates, compute its targets.

        Args:
            vals (array ``[n]``): V(s_t) for each step of the trajectory.
            logps (array ``[n]``): log pi(a_t|s_t) for each step, under the policy that acted.
            last_val (float): the value of the state *after* the last stored step: 0 if the episode
                terminated, V(s_T) if it was truncated (time limit, ``max_ep_len``, end of the epoch).
            env (int): which environment's trajectory (0 when there is only one).

        With rewards ``r_t``, values ``V_t`` and ``V_T = last_val``:
        ``delta_t = r_t + gamma * V_{t+1} - V_t``, advantage ``A_t = sum_k (gamma*lam)**k * delta_{t+k}``,
        reward-to-go ``R_t = sum_k gamma**k * r_{t+k} + gamma**(T-t) * last_val``.
        """
        path, buf = self._path(env), self.by_step
        buf["val"][path] = vals
        buf["logp"][path] = logps
        rews = np.append(buf["rew"][path], last_val)
        vals = np.append(buf["val"][path], last_val)
        deltas = rews[:-1] + self.gamma * vals[1:] - vals[:-1]
        buf["adv"][path] = discount_cumsum(deltas, self.gamma * self.lam)
        # The bootstrap value sits after the last reward, so it enters every reward-to-go, discounted.
        buf["ret"][path] = discount_cumsum(rews, self.gamma)[:-1]
        self.path_start[env] = self.ptr

    def get(self):
        """Return the epoch's data as float32 tensors and reset the buffer (it must be full).

        Advantages are normalized to mean 0 and standard deviation 1, with the statistics taken over the
        buffers of *all* processes, so every process scales its advantages the same way.

        Returns:
            dict with ``obs`` ``[size, *obs_shape]``, ``act`` ``[size, *act_shape]``, ``ret`` ``[size]``,
            ``adv`` ``[size]``, ``logp`` ``[size]``.
        """
        assert self.ptr == self.steps_per_env, "the buffer must be full before get()"
        assert np.all(self.path_start == self.ptr), "call finish_path() before get()"
        self.ptr = 0
        self.path_start[:] = 0
        adv_mean, adv_std = parallel.statistics_scalar(self.adv_buf)
        adv = (self.adv_buf - adv_mean) / (adv_std + 1e-8)
        adv = self.adv_buf if bugs.on("advantage_not_normalized") else adv   # debugging atlas: off by default
        adv = -adv if bugs.on("advantage_sign_flipped") else adv             # debugging atlas: off by default
        data = dict(obs=self.obs_buf, act=self.act_buf, ret=self.ret_buf, adv=adv, logp=self.logp_buf)
        # Copies, so that the next epoch's writes into the buffer cannot change these tensors.
        return {k: torch.tensor(v, dtype=torch.float32) for k, v in data.items()}


def local_steps_per_epoch(steps_per_epoch, num_envs=1):
    """This process's share of an epoch's steps (the epoch is split evenly over the processes).

    Raises:
        UserError: fewer steps than processes, or a share that the ``num_envs`` environments of a process
            cannot split evenly (the training functions check this first thing, in ``check_arguments``).
    """
    checks.check_epoch_split("on-policy training", steps_per_epoch, parallel.num_procs(), num_envs)
    return steps_per_epoch // parallel.num_procs()


def make_envs(env_fn, num_envs):
    """``num_envs`` environments from ``env_fn``, in a list (this process's; each process makes its own).

    A plain list stepped one after the other, not Gymnasium's ``SyncVectorEnv``: that class runs the same
    loop, plus stacking observations and merging the ``info`` dicts the rollout never reads (1.2 to 1.4
    times the plain loop's CPU time on HalfCheetah-v5 with 8 environments, ``bench/bench_vector_env.py``),
    and its default autoreset defers each reset to the next ``step`` call, a step that must not be stored.
    The rollout resets an environment itself, in the step its episode ends.
    """
    return [env_fn() for _ in range(num_envs)]


def make_buffer(env, local_steps, gamma, lam, num_envs=1):
    """A :class:`GAEBuffer` shaped for ``env``'s spaces, holding ``local_steps`` steps of ``num_envs`` environments."""
    return GAEBuffer(env.observation_space.shape, env.action_space.shape, local_steps, gamma, lam, num_envs)


def collect_epoch(envs, ac, buf, logger, max_ep_len):
    """Run the policy in the environments until ``buf`` is full, closing each trajectory as it ends.

    The epoch starts with a fresh ``reset()`` of every environment (so a resumed run picks up exactly
    where it stopped). Logged into ``logger`` (an EpochLogger): ``VVals`` for every step, ``EpRet`` and
    ``EpLen`` for every episode that ended within the epoch. An episode the epoch cuts short is
    bootstrapped but not logged, because its partial return would drag the average down.

    Each step evaluates the policy once, on the observations of all environments together, and only
    *samples* actions (``ac.act``; with one environment, the default policies' numpy sampler,
    ``ac.rollout_sampler()``, which draws the same actions for less). The value estimates and
    log-probabilities the update needs are computed once per trajectory, as one batch, when it ends: the
    networks do not change during the epoch, so the numbers are the same, and one batched pass costs far
    less than a thousand tiny ones.

    An environment whose episode ends is reset at once, in the same step, after its trajectory has been
    finished with its own bootstrap value; the other environments carry on.

    Args:
        envs (gymnasium.Env or list of them): the environment(s), ``buf.num_envs`` of them.
        ac: an actor-critic with ``act(obs)``, ``pi(obs, act) -> (distribution, logp)`` and ``v(obs)``.
        buf (GAEBuffer): an empty buffer; ``buf.max_size`` is the number of steps taken, over all
            environments.
        logger (EpochLogger): where to store the per-step and per-episode diagnostics.
        max_ep_len (int): cut (and bootstrap) an episode after this many steps, whatever the env says.
    """
    envs = list(envs) if isinstance(envs, (list, tuple)) else [envs]
    n_envs = len(envs)
    assert n_envs == buf.num_envs, "the buffer was made for %d environments" % buf.num_envs
    action_space = envs[0].action_space
    box_actions = isinstance(action_space, spaces.Box)
    if box_actions:
        low, high = action_space.low, action_space.high
    # One float32 tensor [n_envs, *obs_shape] reused for every step's observations: filling it through a
    # numpy view of the same memory converts the envs' float64 observations without allocating on each step.
    # With one environment the tensor is a single observation, [obs_dim], whose one-sample kernels are the
    # cheapest (and give the numbers of Spinning Up's one-environment loop, to the last bit).
    obs_shape = envs[0].observation_space.shape
    obs_tensor = torch.zeros(((n_envs,) if n_envs > 1 else ()) + obs_shape, dtype=torch.float32)
    obs_tensor = obs_tensor.double() if bugs.on("observations_float64") else obs_tensor   # debugging atlas
    obs_array = obs_tensor.numpy().reshape((n_envs,) + obs_shape)   # [n_envs, *obs_shape], the same memory
    obs_of_env = [obs_tensor] if n_envs == 1 else list(obs_tensor)  # environment i's row, as a tensor
    action_shape = (n_envs,) + action_space.shape
    vvals = []
    # One environment: the default policies draw each action with numpy, for about a third of the cost of
    # PyTorch's small operations (the same draw: the numpy_sampler of MLPGaussianActor and of
    # MLPCategoricalActor). Made once per epoch, while the policy stays fixed. Any other actor-critic acts
    # through its act(), and so do float64 observations (the debugging atlas's bug must reach the network as
    # it would).
    act = ac.act
    numpy_sampler = None
    if n_envs == 1 and obs_tensor.dtype == torch.float32 and hasattr(ac, "rollout_sampler"):
        numpy_sampler = ac.rollout_sampler()
    if numpy_sampler is not None:
        def act(obs):
            return numpy_sampler(obs.numpy())

    def end_trajectory(i, terminated, episode_over):
        """Finish environment ``i``'s trajectory; ``obs_array[i]`` holds the state after its last step."""
        path_obs, path_act = buf.current_path(i)
        with torch.no_grad():
            _, logps = ac.pi(path_obs, path_act)
            vals = ac.v(path_obs)
            # After a terminal state nothing follows; after a truncation, V(s_T) stands in for the
            # rewards we did not get to see.
            terminal = terminated
            terminal = episode_over if bugs.on("truncation_as_terminal") else terminal   # debugging atlas
            terminal = False if bugs.on("done_ignored") else terminal                     # debugging atlas
            last_val = 0.0 if terminal else float(ac.v(obs_of_env[i]))
        buf.finish_path(vals.numpy(), logps.numpy(), last_val, env=i)
        vvals.append(vals.numpy())

    for i, env in enumerate(envs):
        obs_array[i] = env.reset()[0]
    ep_ret, ep_len = [0.0] * n_envs, [0] * n_envs
    # The step's rewards in an array: copying it into the buffer is cheaper than converting a list (of numpy
    # floats, for MuJoCo) on every step. float64, as the environments return them; the buffer rounds.
    rewards = np.zeros(n_envs)
    for t in range(buf.steps_per_env):
        actions = act(obs_tensor)   # one forward pass for all environments
        # The policy's Gaussian is unbounded: the buffer keeps the raw action (its log-probability is what
        # the update needs); only the environment sees it clipped to the action bounds.
        # (ndarray.clip rather than np.clip: the same result, with a third of np.clip's call overhead.)
        sent = (actions.clip(low, high) if box_actions else actions).reshape(action_shape)
        results = []   # (next_obs, rew, terminated, truncated, info) of each environment
        for i, env in enumerate(envs):
            results.append(env.step(sent[i]))
            rewards[i] = results[i][1]
        buf.store(obs_array, actions, rewards)

        epoch_ended = t == buf.steps_per_env - 1
        for i, (next_obs, rew, terminated, truncated, _) in enumerate(results):
            obs_array[i] = next_obs
            ep_ret[i] += rew
            ep_len[i] += 1
            episode_over = terminated or truncated or ep_len[i] == max_ep_len
            if episode_over or epoch_ended:
                end_trajectory(i, terminated, episode_over)
                if episode_over:
                    logger.store(EpRet=ep_ret[i], EpLen=ep_len[i])
                    if not epoch_ended:
                        obs_array[i] = envs[i].reset()[0]
                        ep_ret[i], ep_len[i] = 0.0, 0
    logger.store(VVals=np.concatenate(vvals))


def value_loss(ac, data):
    """Mean squared error between the critic's V(s_t) and the rewards-to-go ``data['ret']`` (a scalar tensor)."""
    return ((ac.v(data["obs"]) - data["ret"]) ** 2).mean()


def gradient_batches(data, minibatch_size, update_epochs, full_batch_steps):
    """The batches of an update's gradient steps, one per step, made as they are asked for.

    Args:
        data (dict of tensors): the epoch's data, every tensor with the same first axis ``n``.
        minibatch_size (int or None): None: every step sees the whole batch (Spinning Up's update).
            Otherwise each pass over the data takes a fresh random order of its ``n`` samples and cuts it
            into minibatches of this size (the last one shorter when the size does not divide ``n``).
        update_epochs (int or None): passes over the data in minibatch mode (ignored without minibatches).
        full_batch_steps (int): number of whole-batch steps without minibatches (``train_pi_iters``,
            ``train_v_iters``).

    Yields:
        dict of tensors: ``data`` itself, or its rows for one minibatch.
    """
    if minibatch_size is None:
        for _ in range(full_batch_steps):
            yield data
        return
    n = len(data["obs"])
    for _ in range(update_epochs):
        order = torch.randperm(n)
        for start in range(0, n, minibatch_size):
            rows = order[start:start + minibatch_size]
            yield {key: value[rows] for key, value in data.items()}


def fit_value_function(ac, vf_optimizer, data, train_v_iters, minibatch_size=None, update_epochs=None):
    """Regress V on the rewards-to-go: ``train_v_iters`` full-batch steps of ``vf_optimizer``.

    With ``minibatch_size`` (PPO's minibatch option), instead one step per minibatch, over
    ``update_epochs`` passes through the data (see :func:`gradient_batches`).
    Gradients are averaged over processes before each step, so all copies of the critic stay identical.

    Returns:
        (float, float): the value loss before and after the steps (this process's whole batch).
    """
    with torch.no_grad():
        loss_before = value_loss(ac, data).item()
    for batch in gradient_batches(data, minibatch_size, update_epochs, train_v_iters):
        vf_optimizer.zero_grad()
        loss = value_loss(ac, batch)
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
    """Seed torch, numpy, the environment(s) and their action spaces; each process gets its own seed.

    Args:
        seed (int): the run's seed.
        env (gymnasium.Env or list of them): with a list, environment ``i`` gets ``seed + i`` (the first
            one the process's seed itself, as with a single environment).

    Returns:
        int: the seed actually used by this process, ``seed + 10000 * proc_id()``.
    """
    seed = seed + 10000 * parallel.proc_id()
    torch.manual_seed(seed)
    np.random.seed(seed)
    for i, one_env in enumerate(env if isinstance(env, (list, tuple)) else [env]):
        one_env.reset(seed=seed + i)
        one_env.action_space.seed(seed + i)
    return seed


class Stopwatch:
    """Seconds of training so far, continuing from ``already_elapsed`` (the time saved before a resume)."""

    def __init__(self, already_elapsed=0.0):
        self.start = time.time() - already_elapsed

    def elapsed(self):
        return time.time() - self.start
