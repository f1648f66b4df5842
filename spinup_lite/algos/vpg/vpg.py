"""Vanilla Policy Gradient (VPG) with GAE-lambda advantages, in PyTorch.

Each epoch: collect a batch with the current policy, take **one** gradient step on the policy with the
estimate ``g = mean_t grad log pi(a_t|s_t) * A_t``, then fit the value function to the rewards-to-go.
"""
import torch
from torch.optim import Adam

from spinup_lite.algos import on_policy
from spinup_lite.algos.vpg import core
from spinup_lite.debug import bugs
from spinup_lite.utils import checks, parallel
from spinup_lite.utils.logx import EpochLogger


def vpg(env_fn, actor_critic=core.MLPActorCritic, ac_kwargs=dict(), seed=0, steps_per_epoch=4000,
        epochs=50, gamma=0.99, pi_lr=3e-4, vf_lr=1e-3, train_v_iters=80, lam=0.97, max_ep_len=1000,
        logger_kwargs=dict(), save_freq=10, num_envs=1):
    """Vanilla Policy Gradient (with GAE-lambda for advantage estimation).

    Args:
        env_fn (callable): takes no arguments and returns a new Gymnasium environment, e.g.
            ``lambda: gymnasium.make("CartPole-v1")``.
        actor_critic (type): the class of the actor-critic, built as
            ``actor_critic(env.observation_space, env.action_space, **ac_kwargs)``: an ``nn.Module`` with
            ``act(obs [obs_dim]) -> action`` (numpy, sampled; ``deterministic=True`` gives the mode),
            ``pi(obs [B, obs_dim], act [B, ...]) -> (distribution, logp_a [B])`` and
            ``v(obs [B, obs_dim]) -> values [B]`` (flattened, not ``[B, 1]``). See
            :class:`spinup_lite.algos.vpg.core.MLPActorCritic`.
        ac_kwargs (dict): extra keyword arguments for ``actor_critic`` (e.g.
            ``dict(hidden_sizes=(32, 32), activation=torch.nn.ReLU)``).
        seed (int): seed for torch, numpy and the environment (process ``i`` uses ``seed + 10000 * i``).
        steps_per_epoch (int): environment steps (state-action pairs) per epoch, summed over processes.
        epochs (int): number of epochs, i.e. of policy updates.
        gamma (float): discount factor, between 0 and 1.
        pi_lr (float): learning rate of the policy's Adam optimizer.
        vf_lr (float): learning rate of the value function's Adam optimizer.
        train_v_iters (int): gradient steps on the value function per epoch.
        lam (float): GAE lambda, between 0 and 1 (close to 1).
        max_ep_len (int): longest trajectory, in steps; longer episodes are cut and bootstrapped.
        logger_kwargs (dict): keyword arguments for :class:`~spinup_lite.utils.logx.EpochLogger`
            (``output_dir``, ``exp_name``, ``resume``).
        save_freq (int): save the model every ``save_freq`` epochs (and after the last one). A resume
            checkpoint is written after every epoch regardless.
        num_envs (int): environments each process steps side by side, the policy evaluated once per step
            for all of them; ``steps_per_epoch`` stays the epoch's total (each process's share must be
            divisible by ``num_envs``). Each environment's trajectories get their own advantages and
            bootstrap values. 1 (the default) is Spinning Up's single stream.

    Returns:
        The trained actor-critic (``nn.Module``).

    Logged per epoch: Epoch, EpRet (average, std, max, min), EpLen, VVals (average, std, max, min),
    TotalEnvInteracts, LossPi, LossV, DeltaLossPi, DeltaLossV, Entropy, KL, Time (seconds).
    """
    checks.check_arguments(vpg, locals())  # bad values fail here, before anything is made
    # Join the process group (if any) first: everything below may talk to the other processes.
    parallel.setup_pytorch_for_parallel()

    logger = EpochLogger(**logger_kwargs)
    logger.save_config(locals())

    envs = on_policy.make_envs(env_fn, num_envs)
    env = envs[0]  # all alike: the first stands for them wherever spaces or a description are needed
    seed = on_policy.seed_everything(seed, envs)

    # Build the actor-critic and give every process rank 0's initial weights.
    ac = actor_critic(env.observation_space, env.action_space, **ac_kwargs)
    parallel.sync_params(ac)
    n_params = [sum(p.numel() for p in module.parameters()) for module in (ac.pi, ac.v)]
    logger.log("Number of parameters: pi: %d, v: %d" % tuple(n_params))

    local_steps = on_policy.local_steps_per_epoch(steps_per_epoch, num_envs)
    buf = on_policy.make_buffer(env, local_steps, gamma, lam, num_envs)

    def compute_loss_pi(data):
        """Policy-gradient loss (minus the objective whose gradient is g) and diagnostics."""
        pi, logp = ac.pi(data["obs"], data["act"])
        loss_pi = -(logp * data["adv"]).mean()
        approx_kl = (data["logp"] - logp).mean().item()  # KL(old || new), estimated with old samples
        pi_info = dict(kl=approx_kl, ent=pi.entropy().mean().item())
        return loss_pi, pi_info

    pi_lr = pi_lr * 100 if bugs.on("learning_rate_x100") else pi_lr   # debugging atlas: off by default
    pi_optimizer = Adam(ac.pi.parameters(), lr=pi_lr)
    vf_optimizer = Adam(ac.v.parameters(), lr=vf_lr)

    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space, ac_kwargs)

    def update():
        data = buf.get()

        # One step of (Adam) gradient ascent on the policy.
        pi_optimizer.zero_grad()
        loss_pi, pi_info_old = compute_loss_pi(data)
        loss_pi.backward()
        parallel.avg_grads(ac.pi)
        pi_optimizer.step()

        loss_v_old, loss_v_new = on_policy.fit_value_function(ac, vf_optimizer, data, train_v_iters)

        with torch.no_grad():
            loss_pi_new, pi_info_new = compute_loss_pi(data)
        logger.store(LossPi=loss_pi.item(), LossV=loss_v_old, KL=pi_info_new["kl"],
                     Entropy=pi_info_old["ent"], DeltaLossPi=loss_pi_new.item() - loss_pi.item(),
                     DeltaLossV=loss_v_new - loss_v_old)

    # Resume, if asked to: this comes after everything that draws random numbers, because the checkpoint
    # restores the random streams as they were at the end of the saved epoch.
    ckpt = logger.load_checkpoint(env=envs)
    start_epoch, clock = on_policy.restore_checkpoint(ckpt, ac=ac, pi_optimizer=pi_optimizer,
                                                      vf_optimizer=vf_optimizer)

    for epoch in range(start_epoch, epochs):
        on_policy.collect_epoch(envs, ac, buf, logger, max_ep_len)
        update()

        if epoch % save_freq == 0 or epoch == epochs - 1:
            logger.save_state({"env": env}, None)
        on_policy.log_epoch(logger, epoch, (epoch + 1) * local_steps * parallel.num_procs(), clock.elapsed())
        logger.save_checkpoint(dict(epoch=epoch, elapsed_time=clock.elapsed(), ac=ac.state_dict(),
                                    pi_optimizer=pi_optimizer.state_dict(),
                                    vf_optimizer=vf_optimizer.state_dict()), env=envs)
    parallel.leave_group()
    return ac
