"""spinup_lite's PPO with Stable-Baselines3's value-function regime: a benchmark variant, not a course algorithm.

    python bench/ppo_value_regime.py --budget course --envs Hopper-v5 --seeds 0 --data_dir book/data/bench/diagnosis

Why it exists: at the benchmark's matched settings SB3's PPO plateaus far below ours on Hopper-v5. SB3 cannot
be made to fit its value function as spinup_lite does, so this variant does it SB3's way inside our PPO:

* spinup_lite's ``ppo``: up to ``train_pi_iters`` policy steps at ``pi_lr``, stopped early when the KL
  estimate passes ``1.5 * target_kl``; then, always, ``train_v_iters`` (80) value steps at ``vf_lr`` (1e-3)
  with their own Adam.
* here (SB3's regime): one Adam over both networks at ``pi_lr``; each step minimises
  ``loss_pi + vf_coef * loss_v`` (SB3's ``vf_coef`` 0.5), so the value function gets exactly as many steps
  as the policy and stops with it.

Everything else is spinup_lite's PPO (same buffer, GAE, rollout, KL estimate ``mean(logp_old - logp)``,
logged columns), so a run of this beside ``ppo`` and ``sb3_ppo`` tells whether the value regime is what
separates them. It lives here, not in ``spinup_lite.algos.ppo``, because no course page needs it; one process
only (no ``--cpu``). Same command line and machinery as ``bench/returns_suite.py`` (the run folders are
``ppo-sb3-value_ENV``).
"""
import sys

ENVS = ("Hopper-v5", "HalfCheetah-v5")


def ppo_sb3_value(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=4000, epochs=50, gamma=0.99, clip_ratio=0.2,
                  pi_lr=3e-4, train_pi_iters=80, lam=0.97, max_ep_len=1000, target_kl=0.01, vf_coef=0.5,
                  logger_kwargs=dict(), save_freq=10):
    """PPO-Clip whose value steps are the policy's steps (module docstring). Arguments as
    :func:`spinup_lite.ppo`, less ``vf_lr`` and ``train_v_iters``, plus ``vf_coef`` (weight of the value
    loss in the one loss both networks minimise). Returns the trained actor-critic."""
    config = dict(locals(), algo="ppo with SB3's value regime (bench/ppo_value_regime.py)")   # before imports
    import torch

    from spinup_lite.algos import on_policy
    from spinup_lite.algos.ppo import core
    from spinup_lite.utils.logx import EpochLogger

    logger = EpochLogger(**logger_kwargs)
    logger.save_config(config)
    env = env_fn()
    on_policy.seed_everything(seed, env)
    ac = core.MLPActorCritic(env.observation_space, env.action_space, **ac_kwargs)
    buf = on_policy.make_buffer(env, steps_per_epoch, gamma, lam)
    optimizer = torch.optim.Adam(ac.parameters(), lr=pi_lr)   # SB3: one optimizer, the policy's rate
    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space, ac_kwargs)

    def policy_loss(data):
        """Minus the clipped surrogate objective, the KL estimate and the clipped fraction (as ``ppo``)."""
        pi, logp = ac.pi(data["obs"], data["act"])
        ratio = torch.exp(logp - data["logp"])
        clipped = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio)
        loss = -torch.min(ratio * data["adv"], clipped * data["adv"]).mean()
        clip_frac = ((ratio > 1 + clip_ratio) | (ratio < 1 - clip_ratio)).float().mean().item()
        return loss, (data["logp"] - logp).mean().item(), pi.entropy().mean().item(), clip_frac

    def update():
        data = buf.get()
        with torch.no_grad():
            loss_pi_old, _, entropy, _ = policy_loss(data)
            loss_v_old = on_policy.value_loss(ac, data).item()
        steps_taken = 0
        for _ in range(train_pi_iters):
            loss_pi, kl, _, _ = policy_loss(data)
            if kl > 1.5 * target_kl:   # checked before the step, as ppo and SB3 do: the value stops too
                break
            optimizer.zero_grad()
            (loss_pi + vf_coef * on_policy.value_loss(ac, data)).backward()
            optimizer.step()
            steps_taken += 1
        with torch.no_grad():
            loss_pi_new, kl, _, clip_frac = policy_loss(data)
            loss_v_new = on_policy.value_loss(ac, data).item()
        logger.store(LossPi=loss_pi_old.item(), LossV=loss_v_old, KL=kl, Entropy=entropy, ClipFrac=clip_frac,
                     StopIter=steps_taken, DeltaLossPi=loss_pi_new.item() - loss_pi_old.item(),
                     DeltaLossV=loss_v_new - loss_v_old)

    ckpt = logger.load_checkpoint(env=env)
    start_epoch, clock = on_policy.restore_checkpoint(ckpt, ac=ac, optimizer=optimizer)
    for epoch in range(start_epoch, epochs):
        on_policy.collect_epoch(env, ac, buf, logger, max_ep_len)
        update()
        if epoch % save_freq == 0 or epoch == epochs - 1:
            logger.save_state({"env": env}, None)
        on_policy.log_epoch(logger, epoch, (epoch + 1) * steps_per_epoch, clock.elapsed(),
                            extra_keys=("ClipFrac", "StopIter"))
        logger.save_checkpoint(dict(epoch=epoch, elapsed_time=clock.elapsed(), ac=ac.state_dict(),
                                    optimizer=optimizer.state_dict()), env=env)
    return ac


if __name__ == "__main__":
    import returns_suite   # bench/ is sys.path[0] when this file runs as a script

    sys.exit(returns_suite.main(algorithms={"ppo_sb3_value": (returns_suite.ON_POLICY, ppo_sb3_value)},
                                default_envs=ENVS, prog="python bench/ppo_value_regime.py",
                                description=__doc__.split("\n\n")[0]))
