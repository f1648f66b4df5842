"""Stable-Baselines3's PPO, SAC and TD3 with the benchmark's settings, logged as spinup_lite logs its runs.

    python bench/sb3_returns.py --budget course --workers 2     # Hopper-v5 and HalfCheetah-v5, 3 seeds each
    python bench/sb3_returns.py --budget course --status
    python bench/sb3_returns.py --budget smoke --envs Pendulum-v1

The same command line, budgets and machinery as ``bench/returns_suite.py`` (incremental, ``--workers``,
``--backend ray``), and the same data directory (``book/data/bench/course/`` for the course budget): the
runs are ``sb3-ppo_ENV``, ``sb3-sac_ENV`` and ``sb3-td3_ENV`` beside spinup_lite's ``ppo_ENV`` ... Each writes ``progress.txt`` and
``config.json`` with spinup_lite's logger, so the same columns mean the same thing:

* PPO, an on-policy row per rollout of ``steps_per_epoch`` steps (``Epoch`` from 0), after its update:
  ``AverageEpRet`` (and Std/Max/Min) over the training episodes that ended during the rollout, ``EpLen``,
  ``TotalEnvInteracts``, ``Time``;
* SAC and TD3, an off-policy row every ``steps_per_epoch`` steps (``Epoch`` from 1): ``AverageEpRet`` of the
  training episodes, ``AverageTestEpRet`` (and Std/Max/Min) of ``num_test_episodes`` episodes of the
  deterministic policy (SB3's ``predict(deterministic=True)``: the mean action for SAC) on a separate test
  environment, ``TestEpLen``, ``TotalEnvInteracts``, ``Time``.

Matched settings (each function's arguments carry spinup_lite's names and defaults): network sizes and
activations; PPO's 4000 steps per update, full-batch gradient steps (80 at most, stopped early when the KL
estimate passes 1.5 * target_kl), clip 0.2, gamma 0.99, lambda 0.97, policy learning rate 3e-4, no entropy
bonus, normalized advantages, initial log-std -0.5, PyTorch's default initialization (``ortho_init=False``),
no gradient clipping; SAC's and TD3's learning rate 1e-3, 1M buffer, batch 100, polyak 0.995 (``tau=0.005``),
uniformly random actions for the first 10000 steps and updates from step 1000 on (SB3 ties the two to one
``learning_starts``; a small subclass keeps them apart), one update per step, grouped at the end of each
episode (``train_freq=(1, 'episode'), gradient_steps=-1``: spinup_lite's ``update_every=None``), SAC's fixed
entropy coefficient 0.2, TD3's action noise 0.1, target noise 0.2 clipped at 0.5, policy delay 2.

What SB3 does not let us match, so stays SB3's: PPO trains the value function in the same minibatch steps as
the policy, with one optimizer and one learning rate (3e-4; spinup_lite: 80 separate steps at 1e-3, never
stopped early), and its KL estimate is ``mean((r - 1) - log r)`` rather than ``mean(log pi_old - log pi)``;
SB3's PPO episodes run on across rollouts, where spinup_lite starts a new episode with every epoch (both
report only episodes that ended); TD3 has one learning rate for both networks (we give it ``pi_lr``). They
take no ``--cpu``.

Interrupted runs continue as spinup_lite's do: after every epoch's row (and, off-policy, once the episode under
way has ended and SB3 has made its updates for it) the run saves SB3's model with its optimizers
(``pyt_save/sb3_model_STEP.zip``), the filled part of the replay buffer (``pyt_save/sb3_buffer_STEP.npz``) and,
last, spinup_lite's ``pyt_save/checkpoint.pt``, which names those two files and holds the Python, numpy and
torch random states. A resumed run starts a new episode (off-policy, as the run would have done at that point
anyway; PPO cuts the episode under way, which its uninterrupted run would have carried into the next rollout),
and the environments' own random streams are seeded again from the seed and the step count, so it is not step
for step the run it would have been. A run stopped at its last epoch and then trained further (a larger
``--epochs``) also misses the last step of that epoch, which SB3 does not store once the callback has ended
training, and the updates of the episode it cut.

Needs stable-baselines3 (``bench/requirements.txt``); the package spinup_lite never imports it.
"""
import os
import sys
import time

# Only what the training functions below need lives in this file: they are sent, by value, to the process
# that trains (this file is not importable there), so they must not use bench/returns_suite.py.
ENVS = ("Hopper-v5", "HalfCheetah-v5")


def _make_env(env_fn, max_ep_len):
    """``env_fn()``, cut at ``max_ep_len`` steps when that is shorter than its own time limit."""
    import gymnasium as gym

    env = env_fn()
    limit = env.spec.max_episode_steps if env.spec is not None else None
    if limit is None or max_ep_len < limit:
        env = gym.wrappers.TimeLimit(env, max_episode_steps=max_ep_len)
    return env


def _policy_kwargs(ac_kwargs, on_policy):
    """SB3's policy_kwargs for spinup_lite's ``ac_kwargs`` (hidden sizes and activation)."""
    import torch

    hidden = list(ac_kwargs.get("hidden_sizes", (64, 64) if on_policy else (256, 256)))
    activation = ac_kwargs.get("activation", torch.nn.Tanh if on_policy else torch.nn.ReLU)
    if on_policy:
        return dict(net_arch=dict(pi=hidden, vf=list(hidden)), activation_fn=activation, ortho_init=False,
                    log_std_init=-0.5)
    return dict(net_arch=hidden, activation_fn=activation)


def _epoch_logger(logger_kwargs, config):
    from spinup_lite.utils.logx import EpochLogger

    logger = EpochLogger(**logger_kwargs)
    logger.save_config(config)
    return logger


def _save_buffer(buffer, path):
    """The filled rows of SB3's ReplayBuffer ``buffer`` (and where it stands) as a .npz file at ``path``."""
    import numpy as np

    rows = buffer.buffer_size if buffer.full else buffer.pos
    with open(path, "wb") as f:
        np.savez(f, pos=buffer.pos, full=buffer.full,
                 **{name: getattr(buffer, name)[:rows] for name in _BUFFER_ARRAYS})


def _load_buffer(buffer, path):
    """Put the rows that :func:`_save_buffer` wrote back into the (empty, same-sized) ReplayBuffer ``buffer``."""
    import numpy as np

    with np.load(path) as saved:
        for name in _BUFFER_ARRAYS:
            rows = saved[name]
            getattr(buffer, name)[:len(rows)] = rows
        buffer.pos, buffer.full = int(saved["pos"]), bool(saved["full"])


# What SB3's ReplayBuffer (without optimize_memory_usage) holds per step.
_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def _save_checkpoint(model, logger, epoch, elapsed):
    """Save the resume point of an SB3 run (module docstring); ``checkpoint.pt`` last, so it never names a file
    that is not complete, and the files of the resume point before it are removed once it is written."""
    from spinup_lite.utils.logx import _atomic_write

    folder = os.path.join(logger.output_dir, "pyt_save")
    os.makedirs(folder, exist_ok=True)
    files = {"model_file": "sb3_model_%d.zip" % model.num_timesteps}
    _atomic_write(os.path.join(folder, files["model_file"]), model.save)
    if getattr(model, "replay_buffer", None) is not None:   # off-policy
        files["buffer_file"] = "sb3_buffer_%d.npz" % model.num_timesteps
        _atomic_write(os.path.join(folder, files["buffer_file"]),
                      lambda path: _save_buffer(model.replay_buffer, path))
    logger.save_checkpoint(dict(epoch=epoch, elapsed=elapsed, **files))
    for name in os.listdir(folder):
        if name.startswith("sb3_") and name not in files.values():   # older resume points, crashed writes
            os.remove(os.path.join(folder, name))


def _model(model_class, logger, seed, env, **make):
    """``(model, state)``: a new ``model_class(**make)``, or, when ``logger`` resumes a run, the model (and
    replay buffer) of its checkpoint, with the checkpoint's random states kept (SB3's load reseeds them)."""
    from spinup_lite.utils.logx import _rng_state, _set_rng_state

    state = logger.load_checkpoint()
    if state is None:
        return model_class(env=env, seed=seed, device="cpu", verbose=0, **make), None
    kept = _rng_state()
    folder = os.path.join(logger.output_dir, "pyt_save")
    model = model_class.load(os.path.join(folder, state["model_file"]), env=env, device="cpu")
    if "buffer_file" in state:
        _load_buffer(model.replay_buffer, os.path.join(folder, state["buffer_file"]))
    _set_rng_state(kept)
    model.env.seed(seed + model.num_timesteps)
    model.action_space.seed(seed + model.num_timesteps)
    return model, state


def _rows_callback(logger, on_policy, steps_per_epoch, epochs, state=None, test_env=None, num_test_episodes=0,
                   seed=0):
    """An SB3 callback that logs one row per epoch into ``logger`` and saves the resume points (see the module
    docstring); ``state`` is the checkpoint a resumed run continues from."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EpochRows(BaseCallback):
        def __init__(self):
            super().__init__()
            self.start, self.rollout_done, self.pending_checkpoint = time.time(), False, None
            self.elapsed_before = float(state["elapsed"]) if state else 0.0
            self.epoch = int(state["epoch"]) + (1 if on_policy else 0) if state else 0
            self.test_seed = seed + 10000 + (int(state["epoch"]) * steps_per_epoch if state else 0)

        def _elapsed(self):
            return self.elapsed_before + time.time() - self.start

        def _on_step(self):
            for info in self.locals["infos"]:
                if "episode" in info:   # added by SB3's Monitor wrapper when an episode ends
                    logger.store(EpRet=info["episode"]["r"], EpLen=info["episode"]["l"])
            if on_policy or self.num_timesteps % steps_per_epoch:
                return True
            self.epoch = self.num_timesteps // steps_per_epoch
            self._test()
            logger.log_tabular("Epoch", self.epoch)
            logger.log_tabular("EpRet", with_min_and_max=True)
            logger.log_tabular("TestEpRet", with_min_and_max=True)
            logger.log_tabular("EpLen", average_only=True)
            logger.log_tabular("TestEpLen", average_only=True)
            logger.log_tabular("TotalEnvInteracts", self.num_timesteps)
            logger.log_tabular("Time", self._elapsed())
            logger.dump_tabular()
            # Saved once the episode under way has ended and been trained on (_on_rollout_start), so that the
            # resume point holds all of its steps and updates; at the last epoch, when learn() ends.
            self.pending_checkpoint = self.epoch
            return self.epoch < epochs   # False ends learn() exactly at the last epoch

        def _test(self):
            for _ in range(num_test_episodes):
                obs, _ = test_env.reset(seed=self.test_seed)
                self.test_seed = None
                ep_ret, ep_len, over = 0.0, 0, False
                while not over:
                    action, _ = self.model.predict(obs, deterministic=True)
                    obs, rew, terminated, truncated, _ = test_env.step(action)
                    ep_ret, ep_len, over = ep_ret + float(rew), ep_len + 1, terminated or truncated
                logger.store(TestEpRet=ep_ret, TestEpLen=ep_len)

        # On-policy: the row of a rollout is written once its update is done, at the next rollout's start.
        def _on_rollout_end(self):
            self.rollout_done = on_policy

        def _on_rollout_start(self):
            self._dump_on_policy_row()
            self._save_pending_checkpoint()

        def _on_training_end(self):
            self._dump_on_policy_row()
            self._save_pending_checkpoint()

        def _dump_on_policy_row(self):
            if not self.rollout_done:
                return
            logger.log_tabular("Epoch", self.epoch)
            logger.log_tabular("EpRet", with_min_and_max=True)
            logger.log_tabular("EpLen", average_only=True)
            logger.log_tabular("TotalEnvInteracts", self.num_timesteps)
            logger.log_tabular("Time", self._elapsed())
            logger.dump_tabular()
            self.pending_checkpoint = self.epoch
            self.epoch += 1
            self.rollout_done = False

        def _save_pending_checkpoint(self):
            if self.pending_checkpoint is not None:
                _save_checkpoint(self.model, logger, self.pending_checkpoint, self._elapsed())
                self.pending_checkpoint = None

    return EpochRows()


def sb3_ppo(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=4000, epochs=50, gamma=0.99, clip_ratio=0.2,
            pi_lr=3e-4, train_pi_iters=80, lam=0.97, max_ep_len=1000, target_kl=0.01, logger_kwargs=dict()):
    """SB3's PPO with spinup_lite's PPO settings (module docstring); one progress row per epoch."""
    logger = _epoch_logger(logger_kwargs, dict(locals(), algo="stable_baselines3.PPO"))
    from stable_baselines3 import PPO

    env = _make_env(env_fn, max_ep_len)
    model, state = _model(PPO, logger, seed, env, policy="MlpPolicy", n_steps=steps_per_epoch,
                          batch_size=steps_per_epoch, n_epochs=train_pi_iters, learning_rate=pi_lr, gamma=gamma,
                          gae_lambda=lam, clip_range=clip_ratio, ent_coef=0.0, max_grad_norm=float("inf"),
                          target_kl=target_kl, normalize_advantage=True,
                          policy_kwargs=_policy_kwargs(ac_kwargs, on_policy=True))
    _learn(model, steps_per_epoch * epochs, _rows_callback(logger, True, steps_per_epoch, epochs, state))


def _learn(model, total_steps, callback):
    """Train ``model`` until it has made ``total_steps`` steps in all (a resumed one only those it has left)."""
    from stable_baselines3.common.logger import Logger

    # SB3's own logger would make an empty folder under /tmp at every learn(); ours writes the progress file.
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(total_timesteps=total_steps - model.num_timesteps, callback=callback, reset_num_timesteps=False)


def _with_random_warmup(algorithm_class, start_steps):
    """``algorithm_class`` acting uniformly at random for the first ``start_steps`` steps, whatever its
    ``learning_starts`` (which then only says when the updates begin, like spinup_lite's update_after)."""
    class WithRandomWarmup(algorithm_class):
        def _sample_action(self, learning_starts, action_noise=None, n_envs=1):
            return super()._sample_action(start_steps, action_noise, n_envs)

    WithRandomWarmup.__name__ = algorithm_class.__name__
    return WithRandomWarmup


def _off_policy(model_class, env_fn, ac_kwargs, seed, steps_per_epoch, epochs, num_test_episodes, max_ep_len,
                logger, **algorithm_kwargs):
    """Train SB3's off-policy ``model_class`` (SAC, TD3, DQN) with one progress row per epoch and a test of
    the deterministic (greedy) policy in each."""
    env, test_env = _make_env(env_fn, max_ep_len), _make_env(env_fn, max_ep_len)
    model, state = _model(model_class, logger, seed, env, policy="MlpPolicy",
                          policy_kwargs=_policy_kwargs(ac_kwargs, on_policy=False), **algorithm_kwargs)
    callback = _rows_callback(logger, False, steps_per_epoch, epochs, state, test_env, num_test_episodes, seed)
    _learn(model, steps_per_epoch * epochs, callback)


def _actor_critic(algorithm, start_steps, update_after, *args, **algorithm_kwargs):
    """SB3's SAC or TD3 (``algorithm``) with the settings the two share here: random actions for ``start_steps``
    steps, updates from ``update_after`` on, one per step, grouped at the end of each episode."""
    import stable_baselines3

    _off_policy(_with_random_warmup(getattr(stable_baselines3, algorithm), start_steps), *args,
                learning_starts=update_after, train_freq=(1, "episode"), gradient_steps=-1, **algorithm_kwargs)


def sb3_sac(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=100, replay_size=int(1e6), gamma=0.99,
            polyak=0.995, lr=1e-3, alpha=0.2, batch_size=100, start_steps=10000, update_after=1000,
            num_test_episodes=10, max_ep_len=1000, logger_kwargs=dict()):
    """SB3's SAC with spinup_lite's SAC settings (module docstring); one progress row per epoch."""
    logger = _epoch_logger(logger_kwargs, dict(locals(), algo="stable_baselines3.SAC"))
    _actor_critic("SAC", start_steps, update_after, env_fn, ac_kwargs, seed, steps_per_epoch, epochs,
                  num_test_episodes, max_ep_len, logger, learning_rate=lr, buffer_size=replay_size,
                batch_size=batch_size, tau=1 - polyak, gamma=gamma, ent_coef=alpha)


def sb3_td3(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=100, replay_size=int(1e6), gamma=0.99,
            polyak=0.995, pi_lr=1e-3, batch_size=100, start_steps=10000, update_after=1000, act_noise=0.1,
            target_noise=0.2, noise_clip=0.5, policy_delay=2, num_test_episodes=10, max_ep_len=1000,
            logger_kwargs=dict()):
    """SB3's TD3 with spinup_lite's TD3 settings (module docstring); one progress row per epoch."""
    logger = _epoch_logger(logger_kwargs, dict(locals(), algo="stable_baselines3.TD3"))  # before any import
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    act_dim = env_fn().action_space.shape[0]
    # SB3 adds the noise to actions scaled to [-1, 1]; spinup_lite in the env's units: the same for the
    # tasks here, whose action bounds are [-1, 1].
    noise = NormalActionNoise(np.zeros(act_dim), act_noise * np.ones(act_dim))
    _actor_critic("TD3", start_steps, update_after, env_fn, ac_kwargs, seed, steps_per_epoch, epochs,
                  num_test_episodes, max_ep_len, logger, learning_rate=pi_lr, buffer_size=replay_size,
                batch_size=batch_size, tau=1 - polyak, gamma=gamma, action_noise=noise,
                policy_delay=policy_delay, target_policy_noise=target_noise, target_noise_clip=noise_clip)


def sb3_dqn(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=10, replay_size=int(1e6), gamma=0.99,
            lr=1e-4, batch_size=32, learning_starts=100, train_every=4, gradient_steps=1, target_update_every=10000,
            polyak=None, eps_start=1.0, eps_end=0.05, eps_decay_steps=5000, max_grad_norm=10, num_test_episodes=10,
            max_ep_len=1000, logger_kwargs=dict()):
    """SB3's DQN given spinup_lite's DQN arguments (names and meanings of :func:`spinup_lite.dqn`; the defaults
    are SB3's), one progress row per epoch with a greedy test.

    The mapping back to SB3: lr -> learning_rate, replay_size -> buffer_size, train_every -> train_freq,
    target_update_every -> target_update_interval (environment steps), polyak None -> tau 1 (a hard copy),
    else tau = 1 - polyak, eps_start/eps_end -> exploration_initial_eps/exploration_final_eps, eps_decay_steps
    -> exploration_fraction = eps_decay_steps / (steps_per_epoch * epochs). SB3 also acts uniformly at random
    for its first ``learning_starts`` steps (whatever epsilon is then), always uses the Huber loss and plain
    DQN (no Double, dueling or n-step), which is what the Zoo's settings run.
    """
    logger = _epoch_logger(logger_kwargs, dict(locals(), algo="stable_baselines3.DQN"))
    from stable_baselines3 import DQN

    _off_policy(DQN, env_fn, ac_kwargs, seed, steps_per_epoch, epochs, num_test_episodes, max_ep_len, logger,
                learning_rate=lr, buffer_size=replay_size, learning_starts=learning_starts, batch_size=batch_size,
                tau=1.0 if polyak is None else 1 - polyak, gamma=gamma, train_freq=train_every,
                gradient_steps=gradient_steps, target_update_interval=target_update_every,
                exploration_fraction=eps_decay_steps / (steps_per_epoch * epochs),
                exploration_initial_eps=eps_start, exploration_final_eps=eps_end, max_grad_norm=max_grad_norm)


if __name__ == "__main__":
    import returns_suite   # bench/ is sys.path[0] when this file runs as a script

    ALGORITHMS = {"sb3_ppo": (returns_suite.ON_POLICY, sb3_ppo), "sb3_sac": (returns_suite.OFF_POLICY, sb3_sac),
                  "sb3_td3": (returns_suite.OFF_POLICY, sb3_td3), "sb3_dqn": (returns_suite.DISCRETE, sb3_dqn)}
    sys.exit(returns_suite.main(algorithms=ALGORITHMS, default_envs=ENVS + returns_suite.DISCRETE_ENVS, prog="python bench/sb3_returns.py",
                                description=__doc__.split("\n\n")[0]))
