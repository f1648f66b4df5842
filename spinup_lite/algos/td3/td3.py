"""Twin Delayed DDPG (TD3).

TD3 fixes DDPG's tendency to overestimate Q-values with three changes, each visible in this file:

1. clipped double-Q learning: two Q-functions, and the Bellman target uses the smaller of their targets;
2. target policy smoothing: the target action gets clipped Gaussian noise, so Q cannot exploit a sharp peak;
3. delayed policy updates: the policy and the target networks change once every ``policy_delay`` Q updates.

Everything else (buffer, schedule, testing, logging, saving) is shared with DDPG and SAC in
:mod:`spinup_lite.algos.off_policy`.
"""
import itertools
from copy import deepcopy

import numpy as np
import torch

from spinup_lite.algos import off_policy
from spinup_lite.algos.td3 import core
from spinup_lite.utils import checks
from spinup_lite.utils.logx import EpochLogger


def target_policy_action(pi_targ, obs2, target_noise, noise_clip, act_limit):
    """Target policy smoothing: ``clip(mu_targ(s') + clip(eps, -c, c), -limit, limit)``, ``eps ~ N(0, sigma^2)``.

    Args:
        pi_targ (callable): target policy, ``obs [B, obs_dim] -> act [B, act_dim]``.
        obs2 (tensor [B, obs_dim]): next observations.
        target_noise (float): sigma, standard deviation of the noise (action units).
        noise_clip (float): c, the noise is clipped to ``[-c, c]`` before it is added.
        act_limit (tensor [act_dim] or float): the action bounds are ``[-act_limit, act_limit]``.

    Returns:
        tensor [B, act_dim]
    """
    act = pi_targ(obs2)
    epsilon = torch.clamp(target_noise * torch.randn_like(act), -noise_clip, noise_clip)
    return torch.clamp(act + epsilon, -act_limit, act_limit)


def compute_loss_q(ac, ac_targ, data, gamma, target_noise, noise_clip, act_limit):
    """Sum of both Q-functions' mean-squared Bellman errors against the clipped double-Q target.

    Target: ``y = r + gamma * (1 - d) * min(Q1_targ(s', a'), Q2_targ(s', a'))`` with ``a'`` from
    :func:`target_policy_action`, computed without gradients.

    Args:
        ac, ac_targ: actor-critics with ``pi``, ``q1``, ``q2`` (Q-functions return shape [B]).
        data (dict): a batch from ``ReplayBuffer.sample_batch``.
        gamma (float): discount factor.
        target_noise, noise_clip, act_limit: see :func:`target_policy_action`.

    Returns:
        ``(loss, info)``: scalar tensor and ``dict(Q1Vals=np.ndarray [B], Q2Vals=np.ndarray [B])``.
    """
    q1 = ac.q1(data["obs"], data["act"])
    q2 = ac.q2(data["obs"], data["act"])
    with torch.no_grad():
        act2 = target_policy_action(ac_targ.pi, data["obs2"], target_noise, noise_clip, act_limit)
        q_pi_targ = torch.min(ac_targ.q1(data["obs2"], act2), ac_targ.q2(data["obs2"], act2))
        backup = data["rew"] + gamma * (1 - data["done"]) * q_pi_targ
    off_policy.check_batch_shapes(data, q1=q1, q2=q2, q_pi_targ=q_pi_targ)   # [B, 1] would broadcast to [B, B]
    loss_q = ((q1 - backup) ** 2).mean() + ((q2 - backup) ** 2).mean()
    return loss_q, dict(Q1Vals=off_policy.diagnostic_array(q1), Q2Vals=off_policy.diagnostic_array(q2))


def compute_loss_pi(ac, data):
    """Policy loss ``-mean Q1(s, mu(s))`` (TD3 follows the first Q-function only)."""
    return -ac.q1(data["obs"], ac.pi(data["obs"])).mean()


def td3(env_fn, actor_critic=core.MLPActorCritic, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=100,
        replay_size=int(1e6), gamma=0.99, polyak=0.995, pi_lr=1e-3, q_lr=1e-3, batch_size=100,
        start_steps=10000, update_after=1000, act_noise=0.1, target_noise=0.2, noise_clip=0.5, policy_delay=2,
        num_test_episodes=10, max_ep_len=1000, logger_kwargs=dict(), save_freq=1, update_every=None):
    """Twin Delayed Deep Deterministic Policy Gradient (TD3), for continuous (Box) action spaces.

    Args:
        env_fn (callable): makes a new copy of the Gymnasium environment (called twice: training and test).
        actor_critic (class): built as ``actor_critic(observation_space, action_space, **ac_kwargs)``; must
            have ``pi(obs [B, obs_dim]) -> act [B, act_dim]`` (deterministic, within the action bounds),
            ``q1`` and ``q2`` (``(obs [B, obs_dim], act [B, act_dim]) -> [B]``) and ``act(obs,
            deterministic)``, like :class:`core.MLPActorCritic`.
        ac_kwargs (dict): keyword arguments for ``actor_critic`` (default networks: ``hidden_sizes=(400,
            300)``, ``activation=nn.ReLU``).
        seed (int): seed for torch, numpy and the environments.
        steps_per_epoch (int): environment steps (state-action pairs) per epoch.
        epochs (int): number of epochs; the run takes ``steps_per_epoch * epochs`` environment steps.
        replay_size (int): capacity of the replay buffer, in transitions.
        gamma (float): discount factor, between 0 and 1.
        polyak (float): target networks move as ``theta_targ <- polyak * theta_targ + (1 - polyak) * theta``
            at every policy update (between 0 and 1, usually close to 1).
        pi_lr (float): learning rate of the policy's Adam optimizer.
        q_lr (float): learning rate of the Adam optimizer shared by both Q-functions.
        batch_size (int): transitions per gradient update.
        start_steps (int): the first ``start_steps`` steps take uniformly random actions (better exploration
            at the start).
        update_after (int): environment steps collected before the first gradient update; from then on there
            is one update per further step, also during the random ``start_steps`` (Spinning Up's PyTorch
            convention). ``update_after=start_steps`` starts learning only when the policy takes over.
        act_noise (float): standard deviation of the Gaussian exploration noise added to actions during
            training, in the action's own units (none at test time).
        target_noise (float): standard deviation of the smoothing noise added to the target policy's action.
        noise_clip (float): the smoothing noise is clipped to ``[-noise_clip, noise_clip]``.
        policy_delay (int): the policy and the target networks are updated once every ``policy_delay``
            Q-function updates.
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

    Each epoch logs Epoch, EpRet, TestEpRet (with min and max), EpLen, TestEpLen, TotalEnvInteracts,
    Q1Vals, Q2Vals (with min and max), LossPi, LossQ and Time. A checkpoint with the replay buffer is written
    after every epoch (see :func:`spinup_lite.algos.off_policy.train_loop` for what resuming restores).
    """
    checks.check_arguments(td3, locals())  # bad values fail here, before anything is made
    off_policy.require_single_process("TD3")
    logger = EpochLogger(**logger_kwargs)
    logger.save_config(locals())

    torch.manual_seed(seed)
    np.random.seed(seed)
    env, test_env = off_policy.make_envs(env_fn, seed, "TD3")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    act_limit = env.action_space.high
    act_limit_t = torch.as_tensor(act_limit, dtype=torch.float32)

    ac = actor_critic(env.observation_space, env.action_space, **ac_kwargs)
    ac_targ = deepcopy(ac)
    for p in ac_targ.parameters():
        p.requires_grad = False
    # One optimizer for both Q-functions: their losses are summed, so one step updates both.
    q_params = list(itertools.chain(ac.q1.parameters(), ac.q2.parameters()))
    # Built once, not at every polyak update: walking the modules costs more than the averaging itself.
    all_params, all_targ_params = list(ac.parameters()), list(ac_targ.parameters())
    var_counts = tuple(sum(p.numel() for p in m.parameters()) for m in (ac.pi, ac.q1, ac.q2))
    logger.log("\nNumber of parameters: \t pi: %d, \t q1: %d, \t q2: %d\n" % var_counts)

    replay_buffer = off_policy.ReplayBuffer(obs_dim, act_dim, replay_size)

    # Adam, computed by one fused kernel per step (same maths as torch.optim.Adam, faster; see FusedAdam).
    pi_optimizer = off_policy.FusedAdam(ac.pi.parameters(), lr=pi_lr)
    q_optimizer = off_policy.FusedAdam(q_params, lr=q_lr)

    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space, ac_kwargs)

    def update(data, timer):
        # One gradient descent step for both Q-functions.
        q_optimizer.zero_grad()
        loss_q, info = compute_loss_q(ac, ac_targ, data, gamma, target_noise, noise_clip, act_limit_t)
        loss_q.backward()
        q_optimizer.step()
        logger.store(LossQ=loss_q.item(), **info)

        # Delayed policy update, then the target networks follow.
        if timer % policy_delay == 0:
            for p in q_params:
                p.requires_grad = False
            pi_optimizer.zero_grad()
            loss_pi = compute_loss_pi(ac, data)
            loss_pi.backward()
            pi_optimizer.step()
            for p in q_params:
                p.requires_grad = True
            off_policy.polyak_update(all_params, all_targ_params, polyak)
            logger.store(LossPi=loss_pi.item())

    def get_action(obs, deterministic):
        action = ac.act(torch.as_tensor(obs, dtype=torch.float32))
        if not deterministic:
            action = action + act_noise * np.random.randn(act_dim)
        return np.clip(action, -act_limit, act_limit)

    off_policy.train_loop(
        env, test_env, logger, replay_buffer, get_action, update,
        checkpoint_items=dict(ac=ac, ac_targ=ac_targ, pi_optimizer=pi_optimizer, q_optimizer=q_optimizer),
        log_keys=dict(Q1Vals=dict(with_min_and_max=True), Q2Vals=dict(with_min_and_max=True),
                      LossPi=dict(average_only=True), LossQ=dict(average_only=True)),
        steps_per_epoch=steps_per_epoch, epochs=epochs, start_steps=start_steps, update_after=update_after,
        batch_size=batch_size, max_ep_len=max_ep_len, num_test_episodes=num_test_episodes,
        update_every=update_every, save_freq=save_freq)
    return ac
