"""What DDPG, TD3 and SAC share: the replay buffer and the interaction / update / test loop (DQN shares the
buffer, the set-up and the epoch end, and has its own loop in ``dqn.py``).

The three algorithms differ only in their networks, their losses and how one gradient update works. Everything
else is the same and lives here, so that ``ddpg.py``, ``td3.py`` and ``sac.py`` read like their pseudocode:

* :class:`ReplayBuffer` stores transitions ``(s, a, r, s', d)`` in preallocated float32 arrays and samples
  random minibatches from them.
* :func:`make_envs` builds and seeds the training and test environments and checks the action space.
* :func:`train_loop` runs the environment and decides *when* to update (:func:`updates_due`);
  :func:`load_resume_point` starts a run or restores its checkpoint, and :func:`end_epoch` tests the
  deterministic policy after every epoch, logs, saves the model and writes the resume checkpoint. DQN's
  loop calls these two as well; its schedule (epsilon by step, a target copy every few steps) is its own.

Update schedule (the same for all three algorithms; Spinning Up's PyTorch convention for the warm-up):

* the first ``start_steps`` environment steps use uniformly random actions (exploration before the policy
  has learned anything);
* no gradient update runs before ``update_after`` steps have been collected (default 1000), so that the
  first minibatches are not drawn from a handful of transitions; after that there is one update for every
  further environment step, *also* while the actions are still random (the default ``start_steps=10000``
  is much longer than ``update_after=1000``). ``update_after=start_steps`` starts learning only when the
  policy takes over, which is what spinup_lite did before it had ``update_after``;
* ``update_every=None`` (default): when an episode ends (terminated, truncated by a time limit, or cut at
  ``max_ep_len``), run one gradient update for every environment step counted since the last block of
  updates (the grouping of Spinning Up's TensorFlow code, which updated at every episode end);
* ``update_every=N``: every N counted environment steps, run N updates (Spinning Up's PyTorch code, N=50).

Either way there is one update per environment step after the first ``update_after``; only the grouping
differs.
"""
import contextlib
import time

import numpy as np
import torch

from spinup_lite.debug import bugs
from spinup_lite.utils import parallel
from spinup_lite.utils.space_checks import check_action_space, check_flat_observations
from spinup_lite.utils.errors import UserError


class ReplayBuffer:
    """A first-in-first-out store of transitions for off-policy learning, preallocated as float32 arrays.

    When the buffer is full, new transitions overwrite the oldest ones. The arrays are allocated once with
    ``np.zeros``; the operating system only commits memory for the part that has been written, so a 1M-entry
    buffer costs little until it fills: ``(2 * obs_dim + act_dim + 2) * 4`` bytes per transition
    (108 MB for Hopper, obs_dim 11 and act_dim 3, at one million transitions).
    """

    def __init__(self, obs_dim, act_dim, size):
        """
        Args:
            obs_dim (int): length of an observation vector.
            act_dim (int): length of an action vector.
            size (int): capacity, in transitions.
        """
        self.obs_buf = np.zeros((size, obs_dim), dtype=np.float32)
        self.obs2_buf = np.zeros((size, obs_dim), dtype=np.float32)
        self.act_buf = np.zeros((size, act_dim), dtype=np.float32)
        self.rew_buf = np.zeros(size, dtype=np.float32)
        self.done_buf = np.zeros(size, dtype=np.float32)
        # Tensors that share memory with the arrays above: sampling indexes them directly, so a minibatch
        # is gathered in one copy and no numpy -> torch conversion is needed per batch.
        self._tensors = dict(obs=torch.from_numpy(self.obs_buf), obs2=torch.from_numpy(self.obs2_buf),
                             act=torch.from_numpy(self.act_buf), rew=torch.from_numpy(self.rew_buf),
                             done=torch.from_numpy(self.done_buf))
        self.ptr = 0        # where the next transition goes
        self.size = 0       # how many slots are filled
        self.max_size = size

    def store(self, obs, act, rew, next_obs, done):
        """Add one transition.

        Args:
            obs (array [obs_dim]): observation s.
            act (array [act_dim]): action a taken in s.
            rew (float): reward r.
            next_obs (array [obs_dim]): the observation s' that followed.
            done (bool): True only if s' is *terminal* (Gymnasium's ``terminated``); a time-limit truncation
                is not terminal, because the return would have continued had the episode not been cut.
        """
        self.obs_buf[self.ptr] = obs
        self.obs2_buf[self.ptr] = next_obs
        self.act_buf[self.ptr] = act
        self.rew_buf[self.ptr] = rew
        self.done_buf[self.ptr] = done
        self.ptr = (self.ptr + 1) % self.max_size
        self.size = min(self.size + 1, self.max_size)

    def sample_batch(self, batch_size=32):
        """A minibatch drawn uniformly with replacement from the filled part (uses numpy's global RNG).

        Returns:
            dict of float32 tensors: ``obs`` [B, obs_dim], ``obs2`` [B, obs_dim], ``act`` [B, act_dim],
            ``rew`` [B], ``done`` [B] (1.0 where s' is terminal).
        """
        idxs = torch.from_numpy(np.random.randint(0, self.size, size=batch_size))
        return {key: tensor[idxs] for key, tensor in self._tensors.items()}

    def state_dict(self):
        """The filled part of the buffer plus its write position, for checkpoints.

        The arrays are *views* of the buffer's memory (no copy, so a checkpoint of a full 1M buffer needs no
        extra 108 MB); save them before storing more transitions. ``torch.save`` of ``torch.from_numpy`` of
        such a view writes only the viewed rows.
        """
        state = {key: arr[:self.size] for key, arr in self._arrays().items()}
        state.update(ptr=self.ptr, size=self.size)
        return state

    def load_state_dict(self, state):
        """Restore what :meth:`state_dict` returned (arrays or tensors); the capacity must be large enough."""
        size = int(state["size"])
        if size > self.max_size:
            raise UserError("the checkpoint's replay buffer holds %d transitions but replay_size is %d; resume "
                            "with replay_size of at least %d" % (size, self.max_size, size))
        for key, arr in self._arrays().items():
            arr[:size] = np.asarray(state[key])
        self.ptr, self.size = int(state["ptr"]) % self.max_size, size

    def _arrays(self):
        return dict(obs=self.obs_buf, obs2=self.obs2_buf, act=self.act_buf, rew=self.rew_buf,
                    done=self.done_buf)


# ----------------------------------------------------------------------------------------------------------
# Set-up shared by the three algorithms.
# ----------------------------------------------------------------------------------------------------------

def require_single_process(algo_name):
    """Join the process group if there is one (as every algorithm does), then refuse to run in parallel."""
    parallel.setup_pytorch_for_parallel()
    if parallel.num_procs() > 1:
        raise UserError("%s runs in one process; use vpg, trpo or ppo for --cpu N" % algo_name)


def make_envs(env_fn, seed, algo_name, check_actions=check_action_space):
    """Build the training and the test environment, check their spaces, and seed both.

    ``check_actions(action_space, algo_name)`` raises :class:`UserError` for an action space the algorithm
    cannot use: a symmetric bounded Box by default (DDPG, TD3, SAC); DQN passes its Discrete check.

    The training env is seeded with ``seed`` (its first ``reset`` and its action space, whose RNG draws the
    random warm-up actions); the test env with ``seed + 1`` so that test episodes start from different
    states than training episodes but are still reproducible. These seeded resets only seed the
    environments' random generators; the loop starts every episode, the first one included, with a plain
    ``reset()``.

    Returns:
        ``(env, test_env)``
    """
    env, test_env = env_fn(), env_fn()
    check_actions(env.action_space, algo_name)
    check_flat_observations(env.observation_space, algo_name)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    test_env.reset(seed=seed + 1)
    test_env.action_space.seed(seed + 1)
    return env, test_env


def polyak_update(params, targ_params, polyak):
    """Move the target parameters towards the main ones, in place: ``p_targ <- polyak * p_targ + (1-polyak) * p``.

    Args:
        params, targ_params (lists of tensors): main and target parameters in matching order, built once
            by the caller (e.g. ``list(ac.parameters())``, or only the Q-functions' parameters), so that no
            update walks the module tree.
        polyak (float): between 0 and 1; how much of the old target value is kept.

    Why it is written this way (faster, same maths): ``torch._foreach_lerp_`` updates every tensor of the
    list in one call, ``p_targ + (1 - polyak) * (p - p_targ)``, which is the same convex combination as
    ``polyak * p_targ + (1 - polyak) * p``. A Python loop over the parameters would launch two small kernels
    per tensor: about 5x slower for SAC's networks.
    """
    if bugs.on("target_network_frozen"):
        return   # debugging atlas: off by default
    with torch.no_grad():
        torch._foreach_lerp_(targ_params, params, 1 - polyak)


class FusedAdam(torch.optim.Adam):
    """``torch.optim.Adam(params, lr, fused=True)`` whose ``step()`` skips the per-parameter Python work.

    Same maths and same ``state_dict`` as ``torch.optim.Adam`` with ``fused=True`` (a test checks that both
    produce identical parameters), so checkpoints of one load into the other.

    Why: fused Adam does the whole update of a tensor in one kernel (about 2.5x faster on CPU than the
    default loop of element-wise operations), but ``Adam.step()`` first walks every parameter in Python to
    collect its gradient and its state into lists. The off-policy algorithms take one or two optimizer
    steps per environment step, and for their few mid-sized tensors that bookkeeping cost about as much as
    the arithmetic. Here the lists of state tensors are built once, at the first step (the optimizer
    updates them in place, so they stay valid until ``load_state_dict`` replaces them), and every later
    step is two calls: count the step, then the fused kernel (see bench/README.md for what it saves).
    Only the plain case takes this path (one parameter group, no amsgrad, no weight decay, no closure,
    every parameter with a gradient); anything else goes through ``torch.optim.Adam.step``.
    """

    def __init__(self, params, lr=1e-3):
        super().__init__(params, lr=lr, fused=True)
        self._state_lists = None    # (exp_avgs, exp_avg_sqs, steps), in the order of the parameters

    def load_state_dict(self, state_dict):
        super().load_state_dict(state_dict)
        self._state_lists = None    # the state tensors were replaced by the loaded ones

    @torch.no_grad()
    def step(self, closure=None):
        group = self.param_groups[0]
        params = group["params"]
        grads = [p.grad for p in params]
        plain = (closure is None and len(self.param_groups) == 1 and not group["amsgrad"]
                 and not group["maximize"] and group["weight_decay"] == 0 and all(g is not None for g in grads))
        if not plain or self._state_lists is None:
            loss = super().step(closure)    # also creates the state at the first step
            if plain:
                self._state_lists = tuple([self.state[p][key] for p in params]
                                          for key in ("exp_avg", "exp_avg_sq", "step"))
            return loss
        exp_avgs, exp_avg_sqs, steps = self._state_lists
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False, lr=group["lr"],
                           beta1=beta1, beta2=beta2, weight_decay=0.0, eps=group["eps"], maximize=False,
                           grad_scale=None, found_inf=None)
        return None


def check_batch_shapes(data, **values):
    """Raise :class:`UserError` unless every tensor in ``values`` holds one number per transition, ``[B]``.

    The losses mix Q-values, targets and log-probabilities element-wise. A network that returns ``[B, 1]``
    (forgetting to squeeze its single output) would silently broadcast against a ``[B]`` target into a
    ``[B, B]`` matrix, and the loss would train on the wrong numbers without any error: the bug of
    Spinning Up's exercise 2.2. Checking costs a few Python comparisons per update.

    Args:
        data (dict): the minibatch (its ``rew`` has the shape ``[B]`` every value must have).
        **values: name -> tensor, named as in the loss, e.g. ``q=q, q_pi_targ=q_pi_targ``.

    ``SPINUP_LITE_SHAPE_CHECKS=0`` in the environment turns the check off (exercise 2.2 does, to reproduce
    the silent bug), and so does the debugging atlas's ``q_not_squeezed`` bug switch
    (:mod:`spinup_lite.debug.bugs`); nothing else should.
    """
    if bugs.shape_checks_off():
        return  # exercise 2.2 switches the guard off to show what the bug does when nothing catches it
    expected = data["rew"].shape
    for name, value in values.items():
        if value.shape != expected:
            raise UserError("%s has shape %s but the loss needs %s, one value per transition of the batch; a "
                            "network with one output must squeeze it (e.g. .squeeze(-1)), or [B, 1] against "
                            "[B] broadcasts to [B, B]" % (name, list(value.shape), list(expected)))


def _flushing_denormals():
    """True if this thread currently flushes denormal floats to zero.

    ``1e-30 * 1e-10 = 1e-40`` is below float32's smallest normal number (about 1.2e-38): it stays a tiny
    nonzero denormal unless the CPU is told to flush such results to zero.
    """
    return (torch.tensor(1e-30) * torch.tensor(1e-10)).item() == 0.0


@contextlib.contextmanager
def denormals_flushed_to_zero():
    """Inside this block, float operations on the CPU treat denormal numbers as zero.

    Why: during training, many entries of Adam's first-moment estimates (``exp_avg``) decay geometrically
    (by 0.9 per update) where a gradient stays at zero, e.g. behind a ReLU unit that no longer fires. On
    their way to 0 they pass through the denormal range (below 1.2e-38), where x86 CPUs compute tens of
    times more slowly. After 3000 SAC updates on Hopper we found about 40% (Q-functions) and 65% (policy) of
    the exp_avg entries denormal; the Adam step then took 10-20x longer and a whole update about 20% longer.
    Flushing them to zero changes nothing that matters: such a number moves a parameter by less than 1e-30.

    The previous setting is restored at the end, so the rest of the user's program is unaffected. On a CPU
    where PyTorch cannot flush denormals, ``torch.set_flush_denormal`` does nothing and returns False.
    """
    was_flushing = _flushing_denormals()
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(was_flushing)


def diagnostic_array(tensor):
    """A detached numpy *copy* of ``tensor``, for values kept in the logger until the end of the epoch.

    Why a copy and not ``tensor.detach().numpy()`` (a view of the tensor's memory): keeping thousands of
    such views alive made a run's memory grow by about 140 KB per update with (400, 300) networks, about
    0.7 GB per epoch of 5000 updates, while copies keep it flat (measured; the likely cause is that each
    kept view pins a small torch allocation in between the large temporary buffers of an update, so the
    memory allocator can neither reuse nor release the space around it). A numpy copy is a separate small
    allocation of numpy's own.
    """
    return tensor.detach().numpy().copy()


def updates_due(episode_over, pending, update_every):
    """How many gradient updates to run now (the one place that decides the update schedule).

    Args:
        episode_over (bool): the step just taken ended an episode (terminated, truncated or cut).
        pending (int): environment steps taken after the first ``update_after`` since the last block of
            updates.
        update_every (int or None): None for "update at the end of each episode", N for "every N steps".

    Returns:
        int: the number of updates to run now (0 means not yet).
    """
    if update_every is None:
        return pending if episode_over else 0
    return pending if pending >= update_every else 0


def _restore(obj, saved):
    """Load a checkpoint entry into a module / optimizer (``load_state_dict``) or a tensor (in place)."""
    if hasattr(obj, "load_state_dict"):
        obj.load_state_dict(saved)
    else:
        with torch.no_grad():
            obj.copy_(saved)


def _snapshot(obj):
    return obj.state_dict() if hasattr(obj, "state_dict") else obj.detach().clone()


# ----------------------------------------------------------------------------------------------------------
# The loop.
# ----------------------------------------------------------------------------------------------------------

def run_test_episodes(test_env, get_action, num_episodes, max_ep_len, logger):
    """Run the deterministic policy for ``num_episodes`` episodes and store TestEpRet / TestEpLen."""
    for _ in range(num_episodes):
        obs, _ = test_env.reset()
        ep_ret, ep_len, over = 0.0, 0, False
        while not over:
            obs, rew, terminated, truncated, _ = test_env.step(get_action(obs, True))
            ep_ret += float(rew)
            ep_len += 1
            over = terminated or truncated or ep_len == max_ep_len
        logger.store(TestEpRet=ep_ret, TestEpLen=ep_len)


def load_resume_point(logger, env, test_env, replay_buffer, checkpoint_items, counters):
    """Where a run starts: a fresh start, or the last checkpoint when the logger was made with ``resume=True``.

    On resume, the networks, optimizers and tensors of ``checkpoint_items``, the replay buffer, the test
    env's random generator and (through the logger) every other random generator get their saved state.

    Args:
        counters (dict): name -> starting value of the loop's own counters (e.g. ``t=0``); each is replaced
            by its saved value on resume.

    Returns:
        ``(first_epoch, elapsed_before, counters)``: the epoch to run next (1 on a fresh start), the seconds
        the run had taken before, and the counters as ints.
    """
    counters = dict(counters)
    state = logger.load_checkpoint(env=env)
    if state is None:
        return 1, 0.0, counters
    for name, obj in checkpoint_items.items():
        _restore(obj, state[name])
    replay_buffer.load_state_dict(state["replay_buffer"])
    test_env.unwrapped.np_random.bit_generator.state = state["test_env_rng"]
    counters = {name: int(state[name]) for name in counters}
    return int(state["epoch"]) + 1, float(state["elapsed"]), counters


def end_epoch(epoch, epochs, elapsed, counters, *, env, test_env, logger, get_action, replay_buffer,
              checkpoint_items, log_keys, num_test_episodes, max_ep_len, save_freq):
    """What ends every epoch of an off-policy run: test, save the model, log one row, write a resume point.

    Args:
        epoch, epochs (int): the epoch just finished and the last one.
        elapsed (float): seconds since the run began (resumed runs included).
        counters (dict): the loop's counters (``t``, the number of environment steps so far, is logged as
            TotalEnvInteracts); all of them go into the checkpoint.
        get_action (callable): ``get_action(obs, deterministic)``; the test episodes use
            ``deterministic=True``.
        the others: as in :func:`train_loop`.

    Columns: Epoch, EpRet (with min and max), TestEpRet (with min and max), EpLen, TestEpLen,
    TotalEnvInteracts, then the algorithm's ``log_keys`` in their order, then Time.
    """
    run_test_episodes(test_env, get_action, num_test_episodes, max_ep_len, logger)
    if epoch % save_freq == 0 or epoch == epochs:
        logger.save_state({"env": env}, None)

    logger.log_tabular("Epoch", epoch)
    logger.log_tabular("EpRet", with_min_and_max=True)
    logger.log_tabular("TestEpRet", with_min_and_max=True)
    logger.log_tabular("EpLen", average_only=True)
    logger.log_tabular("TestEpLen", average_only=True)
    logger.log_tabular("TotalEnvInteracts", counters["t"])
    for key, options in log_keys.items():
        logger.log_tabular(key, **options)
    logger.log_tabular("Time", elapsed)
    logger.dump_tabular()

    # Every epoch ends with a resume point (after dump_tabular, so progress.txt never lags behind it).
    checkpoint = {name: _snapshot(obj) for name, obj in checkpoint_items.items()}
    checkpoint.update(counters)
    checkpoint.update(epoch=epoch, elapsed=elapsed, replay_buffer=replay_buffer.state_dict(),
                      test_env_rng=test_env.unwrapped.np_random.bit_generator.state)
    logger.save_checkpoint(checkpoint, env=env)


def train_loop(env, test_env, logger, replay_buffer, get_action, update, checkpoint_items, log_keys, *,
               steps_per_epoch, epochs, start_steps, update_after, batch_size, max_ep_len, num_test_episodes,
               update_every, save_freq):
    """Interact, update, test, log and save: the main loop of DDPG, TD3 and SAC.

    Args:
        env, test_env: Gymnasium environments from :func:`make_envs`.
        logger (EpochLogger): with ``setup_pytorch_saver`` already called.
        replay_buffer (ReplayBuffer): where transitions go.
        get_action (callable): ``get_action(obs, deterministic) -> np.ndarray [act_dim]``; with
            ``deterministic=False`` it includes the algorithm's exploration (noise or sampling).
        update (callable): ``update(batch, timer)`` runs one gradient update on a batch from
            :meth:`ReplayBuffer.sample_batch` and stores its diagnostics in ``logger``; ``timer`` counts the
            updates done before this one in the whole run (TD3 uses it for its delayed policy updates).
            Updates run inside :func:`denormals_flushed_to_zero` (about 20% faster, same results).
        checkpoint_items (dict): name -> module, optimizer or tensor to save in / restore from checkpoints.
        log_keys (dict): the algorithm's own diagnostics, key -> keyword arguments of
            ``logger.log_tabular`` (e.g. ``{'QVals': dict(with_min_and_max=True)}``), logged in this order
            after the shared ones.
        steps_per_epoch, epochs, start_steps, update_after, batch_size, max_ep_len, num_test_episodes,
        update_every, save_freq: as documented in the algorithms (the schedule: see this module's docstring).

    Resuming: when the logger was made with ``resume=True`` the checkpoint restores the networks, optimizers,
    replay buffer, counters and all random number generators (:func:`load_resume_point`); the episode that
    was running at the end of the saved epoch is abandoned and a new one starts with ``env.reset()`` (its
    transitions stay in the buffer). When episodes end exactly at epoch boundaries, a resumed run continues
    exactly like an uninterrupted one.

    Checkpoint cost: the filled part of the replay buffer is written every epoch,
    ``(2 * obs_dim + act_dim + 2) * 4`` bytes per transition: 110 MB and about 0.7 s for a full 1M buffer on
    Hopper (measured by ``bench/bench_off_policy.py``), small next to the tens of seconds an epoch of 5000
    steps with updates takes, so checkpoints are written after every epoch rather than every ``save_freq``.
    """
    if update_every is not None and (int(update_every) != update_every or update_every < 1):
        raise UserError("update_every must be None or a positive integer, got %r" % (update_every,))
    if int(update_after) != update_after or update_after < 0:
        raise UserError("update_after must be a whole number >= 0, got %r" % (update_after,))
    if steps_per_epoch < 1 or epochs < 1:
        raise UserError("steps_per_epoch and epochs must be at least 1, got %r and %r" % (steps_per_epoch, epochs))

    first_epoch, elapsed_before, counters = load_resume_point(
        logger, env, test_env, replay_buffer, checkpoint_items, dict(t=0, num_updates=0, pending=0))
    t, num_updates, pending = counters["t"], counters["num_updates"], counters["pending"]

    start_time = time.time()
    obs, ep_ret, ep_len = None, 0.0, 0
    for epoch in range(first_epoch, epochs + 1):
        for _ in range(steps_per_epoch):
            # Episodes start lazily, so a run resumed at an epoch boundary calls reset() exactly where an
            # uninterrupted run would have.
            if obs is None:
                obs, _ = env.reset()
                ep_ret, ep_len = 0.0, 0

            # Uniformly random actions at first, for exploration; then the policy (with its exploration).
            act = env.action_space.sample() if t < start_steps else get_action(obs, False)
            next_obs, rew, terminated, truncated, _ = env.step(act)
            t += 1
            ep_ret += float(rew)
            ep_len += 1

            # Only a true terminal state stops bootstrapping; truncation and the max_ep_len cut do not.
            done = terminated
            done = terminated or truncated or ep_len == max_ep_len if bugs.on("truncation_as_terminal") else done
            done = False if bugs.on("done_ignored") else done   # debugging atlas: both off by default
            replay_buffer.store(obs, act, rew, next_obs, done)
            obs = next_obs

            episode_over = terminated or truncated or ep_len == max_ep_len
            if episode_over:
                logger.store(EpRet=ep_ret, EpLen=ep_len)
                obs = None

            # Learning starts once update_after steps are in the buffer, whether or not the actions are still
            # the random ones of the first start_steps steps.
            if t > update_after:
                pending += 1
            num_due = updates_due(episode_over, pending, update_every)
            if num_due:
                with denormals_flushed_to_zero():   # 15-25% faster updates, see its docstring
                    for _ in range(num_due):
                        update(replay_buffer.sample_batch(batch_size), num_updates)
                        num_updates += 1
                pending -= num_due

        end_epoch(epoch, epochs, elapsed_before + time.time() - start_time,
                  dict(t=t, num_updates=num_updates, pending=pending), env=env, test_env=test_env,
                  logger=logger, get_action=get_action, replay_buffer=replay_buffer,
                  checkpoint_items=checkpoint_items, log_keys=log_keys, num_test_episodes=num_test_episodes,
                  max_ep_len=max_ep_len, save_freq=save_freq)
