"""Soft Actor-Critic (SAC).

SAC maximises return plus entropy: the Bellman target subtracts ``alpha * log pi(a'|s')`` for an action
``a'`` sampled from the *current* policy, and the policy maximises ``min(Q1, Q2) - alpha * log pi``. Like
TD3 it learns two Q-functions and uses the smaller target; unlike TD3 there is no target policy (the policy
is stochastic, which also smooths the target). ``alpha='auto'`` adjusts alpha during training so that the
policy's entropy stays near ``-act_dim``.

Everything else (buffer, schedule, testing, logging, saving) is shared with DDPG and TD3 in
:mod:`spinup_lite.algos.off_policy`.
"""
import itertools
from copy import deepcopy

import numpy as np
import torch

from spinup_lite.algos import off_policy
from spinup_lite.algos.sac import core
from spinup_lite.utils import checks
from spinup_lite.utils.logx import EpochLogger


def compute_loss_q(ac, ac_targ, data, gamma, alpha):
    """Sum of both Q-functions' mean-squared Bellman errors against the entropy-regularised target.

    Target: ``y = r + gamma * (1 - d) * (min(Q1_targ(s', a'), Q2_targ(s', a')) - alpha * log pi(a'|s'))``
    with ``a' ~ pi(.|s')`` from the current policy, computed without gradients.

    Args:
        ac: actor-critic with ``pi(obs) -> (act [B, act_dim], logp [B])``, ``q1``, ``q2`` (returning [B]).
        ac_targ: target actor-critic (its ``q1`` and ``q2`` are used).
        data (dict): a batch from ``ReplayBuffer.sample_batch``.
        gamma (float): discount factor.
        alpha (float or 0-d tensor): entropy coefficient.

    Returns:
        ``(loss, info)``: scalar tensor and ``dict(Q1Vals=np.ndarray [B], Q2Vals=np.ndarray [B])``.
    """
    q1 = ac.q1(data["obs"], data["act"])
    q2 = ac.q2(data["obs"], data["act"])
    with torch.no_grad():
        act2, logp_act2 = ac.pi(data["obs2"])
        q_pi_targ = torch.min(ac_targ.q1(data["obs2"], act2), ac_targ.q2(data["obs2"], act2))
        backup = data["rew"] + gamma * (1 - data["done"]) * (q_pi_targ - alpha * logp_act2)
    # Every term is one number per transition; [B, 1] anywhere would broadcast to [B, B].
    off_policy.check_batch_shapes(data, q1=q1, q2=q2, q_pi_targ=q_pi_targ, logp_act2=logp_act2)
    loss_q = ((q1 - backup) ** 2).mean() + ((q2 - backup) ** 2).mean()
    return loss_q, dict(Q1Vals=off_policy.diagnostic_array(q1), Q2Vals=off_policy.diagnostic_array(q2))


def compute_loss_pi(ac, data, alpha):
    """Policy loss ``mean(alpha * log pi(a|s) - min(Q1(s, a), Q2(s, a)))`` with ``a ~ pi(.|s)`` reparameterised.

    Returns:
        ``(loss, logp)``: scalar tensor and the log-probabilities [B] of the sampled actions (with their
        graph; the automatic entropy tuning uses them detached).
    """
    act, logp = ac.pi(data["obs"])
    q_pi = torch.min(ac.q1(data["obs"], act), ac.q2(data["obs"], act))
    off_policy.check_batch_shapes(data, logp=logp, q_pi=q_pi)   # [B, 1] against [B] would broadcast to [B, B]
    return (alpha * logp - q_pi).mean(), logp


def sac(env_fn, actor_critic=core.MLPActorCritic, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=100,
        replay_size=int(1e6), gamma=0.99, polyak=0.995, lr=1e-3, alpha=0.2, batch_size=100, start_steps=10000,
        update_after=1000, num_test_episodes=10, max_ep_len=1000, logger_kwargs=dict(), save_freq=1,
        update_every=None):
    """Soft Actor-Critic (SAC), for continuous (Box) action spaces.

    Args:
        env_fn (callable): makes a new copy of the Gymnasium environment (called twice: training and test).
        actor_critic (class): built as ``actor_critic(observation_space, action_space, **ac_kwargs)``; must
            have ``pi(obs [B, obs_dim]) -> (act [B, act_dim], logp [B])`` (a reparameterised sample within
            the action bounds and its log-probability), ``q1`` and ``q2`` (``(obs, act) -> [B]``) and
            ``act(obs, deterministic)``, like :class:`core.MLPActorCritic`.
        ac_kwargs (dict): keyword arguments for ``actor_critic`` (default networks: ``hidden_sizes=(400,
            300)``, ``activation=nn.ReLU``).
        seed (int): seed for torch, numpy and the environments.
        steps_per_epoch (int): environment steps (state-action pairs) per epoch.
        epochs (int): number of epochs; the run takes ``steps_per_epoch * epochs`` environment steps.
        replay_size (int): capacity of the replay buffer, in transitions.
        gamma (float): discount factor, between 0 and 1.
        polyak (float): target networks move as ``theta_targ <- polyak * theta_targ + (1 - polyak) * theta``
            after every update (between 0 and 1, usually close to 1).
        lr (float): learning rate of the Adam optimizers (policy, both Q-functions, and alpha if learned).
        alpha (float or 'auto'): entropy coefficient, the weight of the entropy bonus against the reward
            (larger: more exploration). ``'auto'`` learns it, starting from 1, so that the policy's entropy
            approaches the target ``-act_dim``; it is then logged as Alpha.
        batch_size (int): transitions per gradient update.
        start_steps (int): the first ``start_steps`` steps take uniformly random actions (better exploration
            at the start).
        update_after (int): environment steps collected before the first gradient update; from then on there
            is one update per further step, also during the random ``start_steps`` (Spinning Up's PyTorch
            convention). ``update_after=start_steps`` starts learning only when the policy takes over.
        num_test_episodes (int): episodes run with the deterministic policy at the end of each epoch: the
            squashed, scaled mean ``limit * tanh(mu(s))``, not a sample.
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
    Q1Vals, Q2Vals, LogPi (with min and max), LossPi, LossQ, Alpha (with ``alpha='auto'``) and Time.
    A checkpoint with the replay buffer is written after every epoch (see
    :func:`spinup_lite.algos.off_policy.train_loop` for what resuming restores).
    """
    checks.check_arguments(sac, locals())  # bad values fail here, before anything is made
    off_policy.require_single_process("SAC")
    auto_alpha = isinstance(alpha, str) and alpha == "auto"
    logger = EpochLogger(**logger_kwargs)
    logger.save_config(locals())

    torch.manual_seed(seed)
    np.random.seed(seed)
    env, test_env = off_policy.make_envs(env_fn, seed, "SAC")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]

    ac = actor_critic(env.observation_space, env.action_space, **ac_kwargs)
    ac_targ = deepcopy(ac)
    for p in ac_targ.parameters():
        p.requires_grad = False
    # One optimizer for both Q-functions: their losses are summed, so one step updates both.
    q_params = list(itertools.chain(ac.q1.parameters(), ac.q2.parameters()))
    # Only the target Q-functions are ever used (SAC has no target policy: a' is sampled from the current
    # policy), so polyak averaging skips ac_targ.pi; the lists are built once rather than at every update.
    q_targ_params = list(itertools.chain(ac_targ.q1.parameters(), ac_targ.q2.parameters()))
    var_counts = tuple(sum(p.numel() for p in m.parameters()) for m in (ac.pi, ac.q1, ac.q2))
    logger.log("\nNumber of parameters: \t pi: %d, \t q1: %d, \t q2: %d\n" % var_counts)

    replay_buffer = off_policy.ReplayBuffer(obs_dim, act_dim, replay_size)

    # Adam, computed by one fused kernel per step (same maths as torch.optim.Adam, faster; see FusedAdam).
    pi_optimizer = off_policy.FusedAdam(ac.pi.parameters(), lr=lr)
    q_optimizer = off_policy.FusedAdam(q_params, lr=lr)
    checkpoint_items = dict(ac=ac, ac_targ=ac_targ, pi_optimizer=pi_optimizer, q_optimizer=q_optimizer)
    log_keys = dict(Q1Vals=dict(with_min_and_max=True), Q2Vals=dict(with_min_and_max=True),
                    LogPi=dict(with_min_and_max=True), LossPi=dict(average_only=True),
                    LossQ=dict(average_only=True))

    if auto_alpha:
        # Learn log(alpha) rather than alpha, so alpha stays positive without constraints.
        target_entropy = -float(act_dim)
        log_alpha = torch.zeros((), requires_grad=True)
        alpha_optimizer = off_policy.FusedAdam([log_alpha], lr=lr)
        checkpoint_items.update(log_alpha=log_alpha, alpha_optimizer=alpha_optimizer)
        log_keys["Alpha"] = dict(average_only=True)

    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space, ac_kwargs)

    def update(data, timer):
        current_alpha = log_alpha.detach().exp() if auto_alpha else alpha

        # One gradient descent step for both Q-functions.
        q_optimizer.zero_grad()
        loss_q, info = compute_loss_q(ac, ac_targ, data, gamma, current_alpha)
        loss_q.backward()
        q_optimizer.step()

        # One gradient descent step for the policy, with the Q-functions frozen.
        for p in q_params:
            p.requires_grad = False
        pi_optimizer.zero_grad()
        loss_pi, logp_pi = compute_loss_pi(ac, data, current_alpha)
        loss_pi.backward()
        pi_optimizer.step()
        for p in q_params:
            p.requires_grad = True

        if auto_alpha:
            # Raise alpha when the entropy -log pi is below the target, lower it when above.
            alpha_optimizer.zero_grad()
            loss_alpha = -(log_alpha * (logp_pi.detach() + target_entropy)).mean()
            loss_alpha.backward()
            alpha_optimizer.step()
            logger.store(Alpha=current_alpha.item())

        off_policy.polyak_update(q_params, q_targ_params, polyak)
        logger.store(LossQ=loss_q.item(), LossPi=loss_pi.item(), LogPi=off_policy.diagnostic_array(logp_pi),
                     **info)

    def get_action(obs, deterministic):
        return ac.act(torch.as_tensor(obs, dtype=torch.float32), deterministic)

    off_policy.train_loop(
        env, test_env, logger, replay_buffer, get_action, update, checkpoint_items, log_keys,
        steps_per_epoch=steps_per_epoch, epochs=epochs, start_steps=start_steps, update_after=update_after,
        batch_size=batch_size, max_ep_len=max_ep_len, num_test_episodes=num_test_episodes,
        update_every=update_every, save_freq=save_freq)
    return ac
