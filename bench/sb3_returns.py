"""Stable-Baselines3's PPO, SAC and TD3 with the benchmark's settings, logged as spinup_lite logs its runs.

    python bench/sb3_returns.py --budget course --workers 2     # Hopper-v5 and HalfCheetah-v5, 3 seeds each
    python bench/sb3_returns.py --budget course --status
    python bench/sb3_returns.py --budget smoke --envs Pendulum-v1 --algos sb3_ppo sb3_sac sb3_td3
    python bench/sb3_returns.py --budget course --algos sb3_ppo_zoo sb3_sac_zoo sb3_td3_zoo   # the RL Zoo's

Two settings of each algorithm: ``sb3_ppo``, ``sb3_sac``, ``sb3_td3`` with spinup_lite's settings (below), and
``sb3_ppo_zoo``, ``sb3_sac_zoo``, ``sb3_td3_zoo`` with the RL Zoo's tuned ones (``ZOO_PPO``, ``ZOO_SAC``,
``ZOO_TD3`` near the end of the file, with the commits they come from), for Hopper-v5 and HalfCheetah-v5 only.
The PPO rows also keep SB3's own diagnostics of each update, under SB3's names (``train/approx_kl``,
``train/clip_fraction``, ``train/value_loss``, ``train/explained_variance``, ``train/n_updates``, ...).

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
import pickle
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


def _save_buffer(buffer, f):
    """The filled rows of SB3's ReplayBuffer ``buffer`` (and where it stands) as .npz data into the binary
    file ``f``."""
    import numpy as np

    rows = buffer.buffer_size if buffer.full else buffer.pos
    np.savez(f, pos=buffer.pos, full=buffer.full, **{name: getattr(buffer, name)[:rows] for name in _BUFFER_ARRAYS})


def _load_buffer(buffer, path):
    """Put the rows that :func:`_save_buffer` wrote back into the (empty, same-sized) ReplayBuffer ``buffer``."""
    import numpy as np

    with np.load(path) as saved:
        for name in _BUFFER_ARRAYS:
            rows = saved[name]
            getattr(buffer, name)[:len(rows)] = rows
        buffer.pos, buffer.full = int(saved["pos"]), bool(saved["full"])


# What SB3's PPO records about each update (its logger's names), kept in the progress file's PPO rows.
SB3_PPO_DIAGNOSTICS = ("train/approx_kl", "train/clip_fraction", "train/value_loss", "train/policy_gradient_loss",
                       "train/entropy_loss", "train/explained_variance", "train/std", "train/n_updates")

# What SB3's ReplayBuffer (without optimize_memory_usage) holds per step.
_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def _save_checkpoint(model, logger, epoch, elapsed):
    """Save the resume point of an SB3 run (module docstring); ``checkpoint.pt`` last, so it never names a file
    that is not complete, and the files of the resume point before it are removed once it is written."""
    from spinup_lite.utils.logx import _atomic_write

    folder = os.path.join(logger.output_dir, "pyt_save")
    os.makedirs(folder, exist_ok=True)
    files = {"model_file": "sb3_model_%d.zip" % model.num_timesteps}
    # _atomic_write hands over the open tmp file; SB3's save takes a binary file as well as a path.
    _atomic_write(os.path.join(folder, files["model_file"]), model.save, binary=True)
    if getattr(model, "replay_buffer", None) is not None:   # off-policy
        files["buffer_file"] = "sb3_buffer_%d.npz" % model.num_timesteps
        _atomic_write(os.path.join(folder, files["buffer_file"]), lambda f: _save_buffer(model.replay_buffer, f),
                      binary=True)
    if model.get_vec_normalize_env() is not None:   # the Zoo's PPO: the running observation/return statistics
        files["normalize_file"] = "sb3_vecnormalize_%d.pkl" % model.num_timesteps
        # VecNormalize.save pickles the object into a path it opens; the same pickle, into the open file.
        _atomic_write(os.path.join(folder, files["normalize_file"]),
                      lambda f: pickle.dump(model.get_vec_normalize_env(), f), binary=True)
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
    if "normalize_file" in state:
        from stable_baselines3.common.vec_env import VecNormalize

        env = VecNormalize.load(os.path.join(folder, state["normalize_file"]), env.venv)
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

        # On-policy: the row of an epoch is written once the update of its last rollout is done, at the next
        # rollout's start. The matched PPO's rollout is one epoch; the Zoo's (512 steps) is shorter, so its row
        # comes after the first rollout that reaches the epoch's end (epoch k at 512 * ceil(4000 k / 512) steps).
        def _on_rollout_end(self):
            self.rollout_done = on_policy and self.num_timesteps >= (self.epoch + 1) * steps_per_epoch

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
            # SB3's own diagnostics of the update just made, under its own names (``train/n_updates`` counts
            # the gradient epochs of the whole run, the one an early stop cut included).
            recorded = self.model.logger.name_to_value
            for key in SB3_PPO_DIAGNOSTICS:
                logger.log_tabular(key, recorded.get(key, float("nan")))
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


# ----------------------------------------------------------------------------------------------------------
# SB3 as its users run it: the RL Zoo's tuned settings
# ----------------------------------------------------------------------------------------------------------
# The RL Zoo's (DLR-RM/rl-baselines3-zoo) settings for the two tasks, written out from its hyperparams files;
# the v4 entries (v3 where the file has no v4 one) are applied to v5, and only the run's length is ours (the
# course budget instead of the Zoo's n_timesteps of 1M). Whatever an entry does not set is SB3's default.
#
# hyperparams/ppo.yml at commit 208b6fdf3a9aa24de44b2e068c6e5f6a07d97fcc, entries Hopper-v4 and
# HalfCheetah-v4 (both "normalize: true", "n_envs: 1"; policy_kwargs: log_std_init=-2, ortho_init=False,
# activation_fn=nn.ReLU, net_arch=dict(pi=[256, 256], vf=[256, 256])):
ZOO_PPO_FIELDS = ("n_steps", "batch_size", "gamma", "learning_rate", "ent_coef", "clip_range", "n_epochs",
                  "gae_lambda", "max_grad_norm", "vf_coef")
ZOO_PPO = {   # in the order of ZOO_PPO_FIELDS
    "Hopper-v5": (512, 32, 0.999, 9.80828e-05, 0.00229519, 0.2, 5, 0.99, 0.7, 0.835671),
    "HalfCheetah-v5": (512, 64, 0.98, 2.0633e-05, 0.000401762, 0.1, 20, 0.92, 0.8, 0.58096),
}
# hyperparams/sac.yml at commit c94924e5b31bce36920f29d3eb18b975231bdec4: HalfCheetah-v3 and Hopper-v3 are
# "&mujoco-defaults": n_timesteps 1e6, policy MlpPolicy, learning_starts 10000, nothing else. So SB3's
# defaults: learning_rate 3e-4, buffer 1M, batch 256, tau 0.005, gamma 0.99, one gradient step per step,
# ent_coef "auto" (learned, target entropy -act_dim), net_arch [256, 256]; random actions until
# learning_starts, as SB3 does it.
ZOO_SAC = dict(learning_starts=10000)
# hyperparams/td3.yml at commit d29756c456caadbbebc15c35893674abb2453e0d, HalfCheetah-v4 "&mujoco-defaults"
# (Hopper-v4 is "<<: *mujoco-defaults"): learning_starts 10000, noise_type normal, noise_std 0.1, train_freq 1,
# gradient_steps 1, learning_rate 1e-3, batch_size 256, net_arch [400, 300]. (That commit's file is quoted here
# from a public copy of those lines that names the commit; the versions of td3.yml this project could read
# directly are older and have no MuJoCo entries.) SB3's defaults for the rest: buffer 1M, tau 0.005, gamma
# 0.99, policy_delay 2, target_policy_noise 0.2, target_noise_clip 0.5.
ZOO_TD3 = dict(learning_starts=10000, noise_std=0.1, train_freq=1, gradient_steps=1, learning_rate=1e-3,
               batch_size=256, net_arch=[400, 300])
# Not mapped: the Zoo's n_timesteps (1M; the course budget is 500k on-policy, 100k off-policy) and its
# evaluation (the metric here is this benchmark's: training episodes for PPO, 10 deterministic test episodes
# every 10,000 steps off-policy). VecNormalize uses SB3's defaults (observations and rewards, clip 10) with the
# entry's gamma for its return estimate.


# The tasks the settings above are for: ZOO_SAC and ZOO_TD3 are the Zoo's MuJoCo defaults, not settings for
# any task (the Zoo tunes Pendulum, say, differently).
ZOO_TASKS = tuple(ZOO_PPO)


def _zoo_task(env_fn):
    """The Gymnasium id of the task ``env_fn`` makes; a one-line error for one the Zoo settings here are not for."""
    from spinup_lite.utils.errors import UserError

    env_id = env_fn().spec.id
    if env_id not in ZOO_TASKS:
        raise UserError("the RL Zoo settings here cover %s, not %s" % (", ".join(ZOO_TASKS), env_id))
    return env_id


def _zoo_entry(table, env_fn):
    """The row of ``table`` for the task ``env_fn`` makes (a one-line error for a task it lacks)."""
    return table[_zoo_task(env_fn)]


def sb3_ppo_zoo(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=4000, epochs=50, max_ep_len=1000,
                logger_kwargs=dict()):
    """SB3's PPO with the RL Zoo's tuned settings for the task (``ZOO_PPO``), VecNormalize included, for
    ``steps_per_epoch * epochs`` steps; one progress row per ``steps_per_epoch`` steps (after the first
    512-step rollout that reaches it), with SB3's diagnostics. ``ac_kwargs`` is ignored: the Zoo's network is
    used (the suite passes the matched network to every on-policy run)."""
    config = dict(locals(), algo="stable_baselines3.PPO, RL Zoo settings")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    entry = _zoo_entry(ZOO_PPO, env_fn)
    (n_steps, batch_size, gamma, learning_rate, ent_coef, clip_range, n_epochs, gae_lambda, max_grad_norm,
     vf_coef) = entry
    logger = _epoch_logger(logger_kwargs, dict(config, zoo=dict(zip(ZOO_PPO_FIELDS, entry))))
    # Monitor inside VecNormalize: the logged returns are the task's own, not the normalised ones.
    env = VecNormalize(DummyVecEnv([lambda: Monitor(_make_env(env_fn, max_ep_len))]), gamma=gamma)
    # A rollout never spans two epochs (each epoch gets its row); only the smoke budget's 200-step epochs
    # shorten it.
    n_steps = min(n_steps, steps_per_epoch)
    model, state = _model(PPO, logger, seed, env, policy="MlpPolicy", n_steps=n_steps, batch_size=batch_size,
                          gamma=gamma, learning_rate=learning_rate, ent_coef=ent_coef, clip_range=clip_range,
                          n_epochs=n_epochs, gae_lambda=gae_lambda, max_grad_norm=max_grad_norm, vf_coef=vf_coef,
                          policy_kwargs=dict(log_std_init=-2, ortho_init=False, activation_fn=torch.nn.ReLU,
                                             net_arch=dict(pi=[256, 256], vf=[256, 256])))
    _learn(model, steps_per_epoch * epochs, _rows_callback(logger, True, steps_per_epoch, epochs, state))


def sb3_sac_zoo(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=100, num_test_episodes=10,
                max_ep_len=1000, logger_kwargs=dict(), **ignored):
    """SB3's SAC with the RL Zoo's settings for MuJoCo (``ZOO_SAC``: its defaults but learning_starts);
    ``ac_kwargs`` and the matched settings the suite passes (``ignored``) are not used."""
    config = dict(locals(), algo="stable_baselines3.SAC, RL Zoo settings", zoo=ZOO_SAC)
    logger = _epoch_logger(logger_kwargs, config)
    _zoo_off_policy("SAC", env_fn, seed, steps_per_epoch, epochs, num_test_episodes, max_ep_len, logger,
                    **ZOO_SAC)


def sb3_td3_zoo(env_fn, ac_kwargs=dict(), seed=0, steps_per_epoch=5000, epochs=100, num_test_episodes=10,
                max_ep_len=1000, logger_kwargs=dict(), **ignored):
    """SB3's TD3 with the RL Zoo's settings for MuJoCo (``ZOO_TD3``); ``ac_kwargs`` and the matched settings
    the suite passes (``ignored``) are not used."""
    config = dict(locals(), algo="stable_baselines3.TD3, RL Zoo settings", zoo=ZOO_TD3)
    logger = _epoch_logger(logger_kwargs, config)
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    act_dim = env_fn().action_space.shape[0]
    settings = {key: value for key, value in ZOO_TD3.items() if key not in ("noise_std", "net_arch")}
    _zoo_off_policy("TD3", env_fn, seed, steps_per_epoch, epochs, num_test_episodes, max_ep_len, logger,
                    action_noise=NormalActionNoise(np.zeros(act_dim), ZOO_TD3["noise_std"] * np.ones(act_dim)),
                    policy_kwargs=dict(net_arch=ZOO_TD3["net_arch"]), **settings)


def _zoo_off_policy(algorithm, env_fn, seed, steps_per_epoch, epochs, num_test_episodes, max_ep_len, logger,
                    **algorithm_kwargs):
    """Train SB3's ``algorithm`` with ``algorithm_kwargs`` and SB3's defaults for everything else."""
    import stable_baselines3

    _zoo_task(env_fn)

    env, test_env = _make_env(env_fn, max_ep_len), _make_env(env_fn, max_ep_len)
    model, state = _model(getattr(stable_baselines3, algorithm), logger, seed, env, policy="MlpPolicy",
                          **algorithm_kwargs)
    callback = _rows_callback(logger, False, steps_per_epoch, epochs, state, test_env, num_test_episodes, seed)
    _learn(model, steps_per_epoch * epochs, callback)


if __name__ == "__main__":
    import returns_suite   # bench/ is sys.path[0] when this file runs as a script

    ALGORITHMS = {"sb3_ppo": (returns_suite.ON_POLICY, sb3_ppo), "sb3_sac": (returns_suite.OFF_POLICY, sb3_sac),
                  "sb3_td3": (returns_suite.OFF_POLICY, sb3_td3),
                  "sb3_ppo_zoo": (returns_suite.ON_POLICY, sb3_ppo_zoo),
                  "sb3_sac_zoo": (returns_suite.OFF_POLICY, sb3_sac_zoo),
                  "sb3_td3_zoo": (returns_suite.OFF_POLICY, sb3_td3_zoo),
                  "sb3_dqn": (returns_suite.DISCRETE, sb3_dqn)}
    sys.exit(returns_suite.main(algorithms=ALGORITHMS, default_envs=ENVS + returns_suite.DISCRETE_ENVS,
                                prog="python bench/sb3_returns.py",
                                description=__doc__.split("\n\n")[0]))
