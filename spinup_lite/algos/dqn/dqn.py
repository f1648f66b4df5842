"""Deep Q-Networks (DQN), with the Double DQN target, dueling heads and n-step returns as options.

DQN learns the action-value function of the greedy policy from a replay buffer. For a minibatch of
transitions it regresses ``Q(s, a)`` on the target

    y = R + discount * (1 - d) * max_a' Q_targ(s', a')

where ``Q_targ`` is a *target network*: a copy of the Q-network that is refreshed only every
``target_update_every`` environment steps (or moved slowly by Polyak averaging), so that the regression
target does not shift with every gradient step. Acting is epsilon-greedy, with epsilon falling linearly
from ``eps_start`` to ``eps_end`` over the first ``eps_decay_steps`` steps; the test episodes and
``test_policy`` use the greedy policy (epsilon = 0).

The three options, each one argument (Hessel et al. 2018 combine them, with three more, in Rainbow):

* ``double=True`` (van Hasselt et al. 2016): the online network chooses the next action and the target
  network evaluates it, ``y = R + discount * (1 - d) * Q_targ(s', argmax_a' Q(s', a'))``, which removes most
  of the overestimation that the max of noisy estimates brings.
* ``dueling=True`` (Wang et al. 2016): the network has a value head and an advantage head (see
  :class:`core.MLPQFunction`); the targets do not change.
* ``n_step=n`` (Sutton & Barto 2018, ch. 7): ``R`` sums ``n`` discounted rewards
  ``r_t + gamma r_{t+1} + ... + gamma^{n-1} r_{t+n-1}``, ``s'`` is the state ``n`` steps later and
  ``discount = gamma^n``. A window that an episode's end cuts short sums only the ``m < n`` rewards it has,
  with ``discount = gamma^m``: ``d = 1`` if the episode *terminated* (no bootstrap), ``d = 0`` if it was
  truncated by a time limit or ``max_ep_len`` (bootstrap from the last state, as our other off-policy
  algorithms do). :class:`NStepReplayBuffer` builds these transitions.

Where the schedule differs from Stable-Baselines3's DQN: epsilon follows its linear schedule from the first
step (SB3 acts uniformly at random until ``learning_starts``, with epsilon = 1 there being nearly the same),
and ``eps_decay_steps`` is a number of steps rather than a fraction of the run, so that resuming a run for
more epochs does not change the schedule of the steps already taken.

The loop's steps carry comments that the DQN page's listings start at (``# Act epsilon-greedily``, ``# Store
the step``, ``# Every train_every steps``, ``# Every target_update_every steps``); keep them when editing.

The buffer's arrays, the test episodes, logging, saving and resuming are shared with DDPG, TD3 and SAC
(:mod:`spinup_lite.algos.off_policy`); the interaction loop is DQN's own, at the end of :func:`dqn`,
because its schedule (epsilon by step, ``train_every``, a target copy every ``target_update_every`` steps)
is not theirs.
"""
import collections
import time
from copy import deepcopy

import numpy as np
import torch
import torch.nn.functional as F

from spinup_lite.algos import off_policy
from spinup_lite.algos.dqn import core
from spinup_lite.utils import checks, space_checks
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.logx import EpochLogger


class NStepReplayBuffer(off_policy.ReplayBuffer):
    """A replay buffer of n-step transitions for discrete actions.

    Each stored row is ``(s_t, a_t, R, s', d, discount)`` with ``R = sum_{k<m} gamma^k r_{t+k}``,
    ``s' = s_{t+m}``, ``discount = gamma^m`` and ``m = n`` unless the episode ended first. ``d`` is 1 only
    when the episode terminated within the window. With ``n_step=1`` it is the usual one-step buffer
    (``discount = gamma`` everywhere).

    :meth:`store` takes one environment step at a time and keeps the last ``n - 1`` steps in a small window
    until their ``n``-step sums are complete; :meth:`end_episode` writes out what a time limit cut short.
    The window is not part of the checkpoint: a resumed run abandons the running episode anyway (see
    :func:`spinup_lite.algos.off_policy.train_loop`).
    """

    def __init__(self, obs_dim, size, gamma, n_step=1):
        """
        Args:
            obs_dim (int): length of an observation vector.
            size (int): capacity, in transitions.
            gamma (float): discount factor per step.
            n_step (int): rewards summed per transition (1 is plain DQN).
        """
        super().__init__(obs_dim, 1, size)
        # Actions are indices: int64, shape [size], ready for gather() without a conversion per batch.
        self.act_buf = np.zeros(size, dtype=np.int64)
        self.discount_buf = np.zeros(size, dtype=np.float32)
        self._tensors = {key: torch.from_numpy(arr) for key, arr in self._arrays().items()}
        self.gamma, self.n_step = float(gamma), int(n_step)
        self._window = collections.deque()      # (obs, act, rew) of the steps whose sum is not complete yet
        self._next_obs = None                   # the newest s_{t+1}, the s' of every window row

    def _arrays(self):
        arrays = super()._arrays()
        arrays["discount"] = self.discount_buf
        return arrays

    def _write_oldest(self, done):
        """Write the window's oldest step as a transition to ``self._next_obs``, then drop it."""
        ret, discount = 0.0, 1.0
        for _, _, rew in self._window:
            ret += discount * rew
            discount *= self.gamma
        obs, act, _ = self._window.popleft()
        i = self.ptr
        self.obs_buf[i], self.act_buf[i], self.rew_buf[i] = obs, act, ret
        self.obs2_buf[i], self.done_buf[i], self.discount_buf[i] = self._next_obs, done, discount
        self.ptr = (self.ptr + 1) % self.max_size
        self.size = min(self.size + 1, self.max_size)

    def store(self, obs, act, rew, next_obs, done):
        """Add one environment step ``(s_t, a_t, r_t, s_{t+1}, terminated)``.

        Writes the transition that starts ``n - 1`` steps earlier once its window is full; when the episode
        terminates, writes every step still in the window (with ``d = 1`` and the rewards they have).
        """
        self._window.append((obs, act, float(rew)))
        self._next_obs = next_obs
        if done:
            while self._window:
                self._write_oldest(done=1.0)
        elif len(self._window) == self.n_step:
            self._write_oldest(done=0.0)

    def end_episode(self):
        """The episode stopped without terminating (time limit, ``max_ep_len``): write the window's steps
        with ``d = 0``, so that they bootstrap from the last state. Does nothing after a termination."""
        while self._window:
            self._write_oldest(done=0.0)

    def sample_batch(self, batch_size=32):
        """A uniform minibatch: ``obs`` [B, obs_dim], ``act`` [B] (int64), ``rew`` [B] (the n-step sum R),
        ``obs2`` [B, obs_dim], ``done`` [B] (1.0 if terminated within the window), ``discount`` [B]."""
        return super().sample_batch(batch_size)


def clip_grad_norm(params, max_norm):
    """Scale the gradients of ``params`` down so that their global L2 norm is at most ``max_norm``.

    The same operations, so the same numbers, as ``torch.nn.utils.clip_grad_norm_(params, max_norm,
    foreach=True)`` for parameters on one device: ``g <- g * min(max_norm / (||g|| + 1e-6), 1)``. Why not
    that function: it first groups the tensors by device and dtype in Python on every call, which cost about
    as much as the backward pass of DQN's small networks (profiled on CartPole); here it is three calls.
    """
    grads = [p.grad for p in params if p.grad is not None]   # as torch's: parameters without a gradient are skipped
    if not grads:
        return
    with torch.no_grad():
        total_norm = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(grads)))
        torch._foreach_mul_(grads, torch.clamp(max_norm / (total_norm + 1e-6), max=1.0))


def linear_epsilon(t, eps_start, eps_end, eps_decay_steps):
    """Exploration rate after ``t`` environment steps: from ``eps_start`` to ``eps_end`` in a straight line
    over ``eps_decay_steps`` steps, then constant (``eps_decay_steps=0`` starts at ``eps_end``)."""
    if t >= eps_decay_steps:
        return eps_end
    return eps_start + (eps_end - eps_start) * t / eps_decay_steps


def gradient_steps_due(t, learning_starts, train_every, gradient_steps):
    """How many gradient steps to take right after environment step ``t`` (counted from 1): ``gradient_steps``
    every ``train_every`` steps once ``t`` is past ``learning_starts``, else 0. The one place that decides
    DQN's update schedule (as :func:`spinup_lite.algos.off_policy.updates_due` is for DDPG, TD3 and SAC)."""
    return gradient_steps if t > learning_starts and t % train_every == 0 else 0


def compute_targets(q_targ, data, gamma, double=False, q_net=None):
    """The regression targets ``y`` [B] of DQN (or Double DQN), without gradients.

    ``y = R + discount * (1 - d) * Q_targ(s', a*)`` with ``a* = argmax_a Q_targ(s', a)`` (Mnih et al. 2015)
    or, with ``double=True``, ``a* = argmax_a Q(s', a)`` chosen by the online network ``q_net`` (van Hasselt
    et al. 2016).

    Args:
        q_targ (callable): target network, ``obs [B, obs_dim] -> q [B, n_actions]``.
        data (dict): ``rew`` [B] (the n-step reward sum), ``obs2`` [B, obs_dim] (the state the window ends
            in), ``done`` [B] (1 if the episode terminated in the window) and ``discount`` [B] (``gamma**m``
            for the ``m`` rewards summed); a batch without ``discount`` is a one-step batch (``gamma``).
        gamma (float): discount per step, used only when ``data`` has no ``discount``.
        double (bool): Double DQN's target.
        q_net (callable): the online network (needed with ``double=True``).
    """
    discount = data.get("discount", gamma)
    with torch.no_grad():
        q_next = q_targ(data["obs2"])
        if double:
            if q_net is None:
                raise ValueError("the Double DQN target needs the online network: pass q_net")
            best = q_net(data["obs2"]).argmax(-1, keepdim=True)
            q_best = q_next.gather(-1, best).squeeze(-1)
        else:
            q_best = q_next.max(-1).values
        return data["rew"] + discount * (1 - data["done"]) * q_best


def compute_loss_q(q_net, q_targ, data, gamma, double=False, loss="huber"):
    """The loss between ``Q(s, a)`` and the targets of :func:`compute_targets`.

    Args:
        q_net, q_targ: online and target networks (``obs -> [B, n_actions]``).
        data (dict): a batch of :meth:`NStepReplayBuffer.sample_batch` (``act`` [B] int64).
        gamma (float), double (bool): as in :func:`compute_targets`.
        loss (str): ``'huber'`` (smooth L1 with threshold 1: quadratic for errors below 1, linear above, so
            one large TD error cannot dominate a gradient step; the error clipping of Mnih et al. 2015) or
            ``'mse'``.

    Returns:
        ``(loss, info)``: a scalar tensor and ``dict(QVals=np.ndarray [B])``, the Q-values of the actions taken.
    """
    q = q_net(data["obs"]).gather(-1, data["act"].unsqueeze(-1)).squeeze(-1)
    y = compute_targets(q_targ, data, gamma, double=double, q_net=q_net)
    off_policy.check_batch_shapes(data, q=q, y=y)    # [B, 1] against [B] would broadcast to [B, B]
    value = F.smooth_l1_loss(q, y) if loss == "huber" else F.mse_loss(q, y)
    return value, dict(QVals=off_policy.diagnostic_array(q))


def dqn(env_fn, q_network=core.MLPQFunction, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=20,
        replay_size=int(1e5), gamma=0.99, lr=1e-3, batch_size=64, learning_starts=1000, train_every=4,
        gradient_steps=1, target_update_every=500, polyak=None, eps_start=1.0, eps_end=0.05,
        eps_decay_steps=10000, loss="huber", max_grad_norm=10.0, double=False, dueling=False, n_step=1,
        num_test_episodes=10, max_ep_len=1000, logger_kwargs=dict(), save_freq=1):
    """Deep Q-Networks, for discrete (Discrete) action spaces and flat Box observations.

    Args:
        env_fn (callable): makes a new copy of the Gymnasium environment (called twice: training and test).
        q_network (class): built as ``q_network(observation_space, action_space, dueling=dueling,
            **ac_kwargs)``; ``forward(obs [B, obs_dim]) -> [B, n_actions]`` and ``act(obs, epsilon)``, like
            :class:`core.MLPQFunction`.
        ac_kwargs (dict): keyword arguments for ``q_network`` (default network: ``hidden_sizes=(256,
            256)``, ``activation=nn.ReLU``, as the RL Zoo's tuned classic-control settings use).
        seed (int): seed for torch, numpy and the environments.
        steps_per_epoch (int): environment steps per epoch.
        epochs (int): number of epochs; the run takes ``steps_per_epoch * epochs`` environment steps.
        replay_size (int): capacity of the replay buffer, in transitions (1e5 holds the whole of a
            classic-control run, as in the RL Zoo).
        gamma (float): discount factor, between 0 and 1.
        lr (float): learning rate of Adam.
        batch_size (int): transitions per gradient step.
        learning_starts (int): environment steps collected before the first gradient step.
        train_every (int): after ``learning_starts``, every ``train_every`` environment steps run
            ``gradient_steps`` gradient steps (the defaults 4 and 1 are DQN's: one update per 4 steps).
        gradient_steps (int): gradient steps per training round.
        target_update_every (int): with ``polyak=None``, copy the Q-network into the target network every
            this many environment steps.
        polyak (float or None): None for the periodic hard copy; a number in [0, 1) moves the target network
            after every gradient step as ``theta_targ <- polyak * theta_targ + (1 - polyak) * theta``.
        eps_start, eps_end (float): exploration rate at the start and after ``eps_decay_steps`` steps
            (between 0 and 1).
        eps_decay_steps (int): environment steps over which epsilon falls linearly (10% of the default run,
            as in Stable-Baselines3).
        loss (str): ``'huber'`` or ``'mse'``, see :func:`compute_loss_q`.
        max_grad_norm (float or None): clip the gradient's global L2 norm to this before each step (None: no
            clipping). 10 is Stable-Baselines3's default.
        double (bool): use the Double DQN target.
        dueling (bool): give the default network a value and an advantage head.
        n_step (int): rewards summed in each target (1 is one-step Q-learning).
        num_test_episodes (int): greedy (epsilon = 0) episodes at the end of each epoch.
        max_ep_len (int): episodes are cut after this many steps (a time limit: it bootstraps, it is not
            terminal).
        logger_kwargs (dict): keyword arguments for :class:`~spinup_lite.utils.logx.EpochLogger`
            (``output_dir``, ``exp_name``, ``resume``).
        save_freq (int): save the model every ``save_freq`` epochs (and after the last one).

    Returns:
        the trained Q-network (``nn.Module``).

    Each epoch logs Epoch, EpRet, TestEpRet (with min and max), EpLen, TestEpLen, TotalEnvInteracts, QVals
    (with min and max), LossQ, Epsilon (at the epoch's last step) and Time. A checkpoint with the replay
    buffer is written after every epoch (see :func:`spinup_lite.algos.off_policy.train_loop` for what
    resuming restores: with episodes that end at epoch boundaries, a resumed run is the uninterrupted one).
    """
    checks.check_arguments(dqn, locals())  # bad values fail here, before anything is made
    off_policy.require_single_process("DQN")
    logger = EpochLogger(**logger_kwargs)
    logger.save_config(locals())

    torch.manual_seed(seed)
    np.random.seed(seed)
    env, test_env = off_policy.make_envs(env_fn, seed, "DQN", check_actions=space_checks.check_discrete_actions)
    obs_dim = env.observation_space.shape[0]

    # The Q-network and its target network, which only the copy below (or Polyak averaging) changes.
    q_kwargs = dict(ac_kwargs, dueling=dueling)
    q_net = q_network(env.observation_space, env.action_space, **q_kwargs)
    q_targ = deepcopy(q_net)
    for p in q_targ.parameters():
        p.requires_grad = False
    q_params, q_targ_params = list(q_net.parameters()), list(q_targ.parameters())
    logger.log("\nNumber of parameters: \t q: %d\n" % sum(p.numel() for p in q_params))

    replay_buffer = NStepReplayBuffer(obs_dim, replay_size, gamma, n_step)

    # Adam, computed by one fused kernel per step (same maths as torch.optim.Adam, faster; see FusedAdam).
    q_optimizer = off_policy.FusedAdam(q_params, lr=lr)
    checkpoint_items = dict(q_net=q_net, q_targ=q_targ, q_optimizer=q_optimizer)
    log_keys = dict(QVals=dict(with_min_and_max=True), LossQ=dict(average_only=True),
                    Epsilon=dict(average_only=True))
    logger.setup_pytorch_saver(q_net, env.observation_space, env.action_space, q_kwargs)

    def update(data):
        """One gradient step on the loss of a minibatch (then Polyak averaging, if chosen)."""
        for p in q_params:      # what q_optimizer.zero_grad() does, without its profiler bookkeeping
            p.grad = None
        loss_q, info = compute_loss_q(q_net, q_targ, data, gamma, double=double, loss=loss)
        loss_q.backward()
        if max_grad_norm is not None:
            clip_grad_norm(q_params, max_grad_norm)
        q_optimizer.step()
        if polyak is not None:
            off_policy.polyak_update(q_params, q_targ_params, polyak)
        logger.store(LossQ=loss_q.item(), **info)

    def copy_to_target():
        with torch.no_grad():
            torch._foreach_copy_(q_targ_params, q_params)

    def get_action(obs, deterministic):
        """The test episodes' action: greedy (``deterministic`` is always True there)."""
        return q_net.act(torch.as_tensor(obs, dtype=torch.float32))

    first_epoch, elapsed_before, counters = off_policy.load_resume_point(
        logger, env, test_env, replay_buffer, checkpoint_items, dict(t=0))
    t = counters["t"]
    start_time = time.time()
    obs, ep_ret, ep_len = None, 0.0, 0
    for epoch in range(first_epoch, epochs + 1):
        for _ in range(steps_per_epoch):
            if obs is None:     # episodes start lazily, so a resumed run resets where an uninterrupted one would
                obs, _ = env.reset()
                ep_ret, ep_len = 0.0, 0

            # Act epsilon-greedily with respect to Q, epsilon decaying linearly with the steps taken.
            epsilon = linear_epsilon(t, eps_start, eps_end, eps_decay_steps)
            act = q_net.act(torch.as_tensor(obs, dtype=torch.float32), epsilon)
            next_obs, rew, terminated, truncated, _ = env.step(act)
            t += 1
            ep_ret += float(rew)
            ep_len += 1

            # Store the step; only a true terminal state stops bootstrapping.
            replay_buffer.store(obs, act, rew, next_obs, terminated)
            obs = next_obs
            if terminated or truncated or ep_len == max_ep_len:
                replay_buffer.end_episode()     # windows cut by a time limit bootstrap from the last state
                logger.store(EpRet=ep_ret, EpLen=ep_len)
                obs = None

            # Every train_every steps after learning_starts: gradient steps on random minibatches.
            num_due = gradient_steps_due(t, learning_starts, train_every, gradient_steps)
            if num_due:
                with off_policy.denormals_flushed_to_zero():   # faster updates, see its docstring
                    for _ in range(num_due):
                        update(replay_buffer.sample_batch(batch_size))

            # Every target_update_every steps: the target network becomes a copy of the Q-network.
            if polyak is None and t % target_update_every == 0:
                copy_to_target()

        logger.store(Epsilon=epsilon)
        off_policy.end_epoch(epoch, epochs, elapsed_before + time.time() - start_time, dict(t=t), env=env,
                             test_env=test_env, logger=logger, get_action=get_action,
                             replay_buffer=replay_buffer, checkpoint_items=checkpoint_items, log_keys=log_keys,
                             num_test_episodes=num_test_episodes, max_ep_len=max_ep_len, save_freq=save_freq)
    return q_net
