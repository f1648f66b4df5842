"""Deep Deterministic Policy Gradient (DDPG).

DDPG learns a Q-function by minimising the mean-squared Bellman error against a slowly moving target network,
and a deterministic policy mu(s) by gradient ascent on Q(s, mu(s)). The losses are module-level functions so
that they can be checked on a hand-made batch; :func:`ddpg` wires them into the loop shared with TD3 and SAC
(:mod:`spinup_lite.algos.off_policy`).
"""
from copy import deepcopy

import numpy as np
import torch

from spinup_lite.algos import off_policy
from spinup_lite.algos.ddpg import core
from spinup_lite.utils import checks
from spinup_lite.utils.logx import EpochLogger


def compute_loss_q(ac, ac_targ, data, gamma):
    """Mean-squared Bellman error of ``ac.q`` on a batch.

    Target: ``y = r + gamma * (1 - d) * Q_targ(s', mu_targ(s'))``, computed without gradients.

    Args:
        ac, ac_targ: actor-critics with ``pi(obs) -> [B, act_dim]`` and ``q(obs, act) -> [B]``.
        data (dict): a batch from ``ReplayBuffer.sample_batch`` (``obs``, ``act``, ``rew``, ``obs2``, ``done``).
        gamma (float): discount factor.

    Returns:
        ``(loss, info)``: scalar tensor and ``dict(QVals=np.ndarray [B])``.
    """
    q = ac.q(data["obs"], data["act"])
    with torch.no_grad():
        q_pi_targ = ac_targ.q(data["obs2"], ac_targ.pi(data["obs2"]))
        backup = data["rew"] + gamma * (1 - data["done"]) * q_pi_targ
    off_policy.check_batch_shapes(data, q=q, q_pi_targ=q_pi_targ)   # [B, 1] would broadcast to [B, B]
    loss_q = ((q - backup) ** 2).mean()
    return loss_q, dict(QVals=off_policy.diagnostic_array(q))


def compute_loss_pi(ac, data):
    """Policy loss ``-mean Q(s, mu(s))`` on the batch's observations (minimising it ascends Q)."""
    return -ac.q(data["obs"], ac.pi(data["obs"])).mean()


def ddpg(env_fn, actor_critic=core.MLPActorCritic, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=100,
         replay_size=int(1e6), gamma=0.99, polyak=0.995, pi_lr=1e-3, q_lr=1e-3, batch_size=100,
         start_steps=10000, update_after=1000, act_noise=0.1, num_test_episodes=10, max_ep_len=1000,
         logger_kwargs=dict(), save_freq=1, update_every=None):
    """Deep Deterministic Policy Gradient (DDPG), for continuous (Box) action spaces.

    Args:
        env_fn (callable): makes a new copy of the Gymnasium environment (called twice: training and test).
        actor_critic (class): built as ``actor_critic(observation_space, action_space, **ac_kwargs)``; must
            have ``pi(obs [B, obs_dim]) -> act [B, act_dim]`` (deterministic, within the action bounds),
            ``q(obs [B, obs_dim], act [B, act_dim]) -> [B]`` and ``act(obs, deterministic)``, like
            :class:`core.MLPActorCritic`.
        ac_kwargs (dict): keyword arguments for ``actor_critic`` (default networks: ``hidden_sizes=(400,
            300)``, ``activation=nn.ReLU``).
        seed (int): seed for torch, numpy and the environments.
        steps_per_epoch (int): environment steps (state-action pairs) per epoch.
        epochs (int): number of epochs; the run takes ``steps_per_epoch * epochs`` environment steps.
        replay_size (int): capacity of the replay buffer, in transitions.
        gamma (float): discount factor, between 0 and 1.
        polyak (float): target networks move as ``theta_targ <- polyak * theta_targ + (1 - polyak) * theta``
            after every update (between 0 and 1, usually close to 1).
        pi_lr (float): learning rate of the policy's Adam optimizer.
        q_lr (float): learning rate of the Q-function's Adam optimizer.
        batch_size (int): transitions per gradient update.
        start_steps (int): the first ``start_steps`` steps take uniformly random actions (better exploration
            at the start).
        update_after (int): environment steps collected before the first gradient update; from then on there
            is one update per further step, also during the random ``start_steps`` (Spinning Up's PyTorch
            convention). ``update_after=start_steps`` starts learning only when the policy takes over.
        act_noise (float): standard deviation of the Gaussian noise added to actions during training, in the
            action's own units (none at test time).
        num_test_episodes (int): episodes run with the noise-free policy at the end of each epoch.
        max_ep_len (int): episodes are cut after this many steps (treated as a time limit, not a terminal
            state).
        logger_kwargs (dict): keyword arguments for :class:`~spinup_lite.utils.logx.EpochLogger`
            (``output_dir``, ``exp_name``, ``resume``).
        save_freq (int): save the model every ``save_freq`` epochs (and after the last one).
        update_every (int or None): None (default) runs, at the end of each episode, one update for every
            step taken since the last updates (after the first ``update_after``); N runs N updates every N
            such steps.

    Returns:
        the trained actor-critic (``nn.Module``).

    Each epoch logs Epoch, EpRet, TestEpRet (with min and max), EpLen, TestEpLen, TotalEnvInteracts, QVals
    (with min and max), LossPi, LossQ and Time. A checkpoint with the replay buffer is written after every
    epoch (see :func:`spinup_lite.algos.off_policy.train_loop` for what resuming restores).
    """
    checks.check_arguments(ddpg, locals())  # bad values fail here, before anything is made
    off_policy.require_single_process("DDPG")
    logger = EpochLogger(**logger_kwargs)
    logger.save_config(locals())

    torch.manual_seed(seed)
    np.random.seed(seed)
    env, test_env = off_policy.make_envs(env_fn, seed, "DDPG")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    act_limit = env.action_space.high

    # Main networks, and target networks that only change by polyak averaging.
    ac = actor_critic(env.observation_space, env.action_space, **ac_kwargs)
    ac_targ = deepcopy(ac)
    for p in ac_targ.parameters():
        p.requires_grad = False
    # Parameter lists built once, not at every update: walking the modules costs more than the averaging.
    q_params = list(ac.q.parameters())
    all_params, all_targ_params = list(ac.parameters()), list(ac_targ.parameters())
    var_counts = tuple(sum(p.numel() for p in m.parameters()) for m in (ac.pi, ac.q))
    logger.log("\nNumber of parameters: \t pi: %d, \t q: %d\n" % var_counts)

    replay_buffer = off_policy.ReplayBuffer(obs_dim, act_dim, replay_size)

    # Adam, computed by one fused kernel per step (same maths as torch.optim.Adam, faster; see FusedAdam).
    pi_optimizer = off_policy.FusedAdam(ac.pi.parameters(), lr=pi_lr)
    q_optimizer = off_policy.FusedAdam(q_params, lr=q_lr)

    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space, ac_kwargs)

    def update(data, timer):
        # One gradient descent step for Q.
        q_optimizer.zero_grad()
        loss_q, info = compute_loss_q(ac, ac_targ, data, gamma)
        loss_q.backward()
        q_optimizer.step()

        # One gradient ascent step for the policy, with Q frozen (no need for gradients of its weights).
        for p in q_params:
            p.requires_grad = False
        pi_optimizer.zero_grad()
        loss_pi = compute_loss_pi(ac, data)
        loss_pi.backward()
        pi_optimizer.step()
        for p in q_params:
            p.requires_grad = True

        off_policy.polyak_update(all_params, all_targ_params, polyak)
        logger.store(LossQ=loss_q.item(), LossPi=loss_pi.item(), **info)

    def get_action(obs, deterministic):
        action = ac.act(torch.as_tensor(obs, dtype=torch.float32))
        if not deterministic:
            action = action + act_noise * np.random.randn(act_dim)
        return np.clip(action, -act_limit, act_limit)

    off_policy.train_loop(
        env, test_env, logger, replay_buffer, get_action, update,
        checkpoint_items=dict(ac=ac, ac_targ=ac_targ, pi_optimizer=pi_optimizer, q_optimizer=q_optimizer),
        log_keys=dict(QVals=dict(with_min_and_max=True), LossPi=dict(average_only=True),
                      LossQ=dict(average_only=True)),
        steps_per_epoch=steps_per_epoch, epochs=epochs, start_steps=start_steps, update_after=update_after,
        batch_size=batch_size, max_ep_len=max_ep_len, num_test_episodes=num_test_episodes,
        update_every=update_every, save_freq=save_freq)
    return ac
