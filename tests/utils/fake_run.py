"""Test helper: small but real run folders, written with the real EpochLogger, for test_policy and plot.

The tests import this module as ``fake_run`` (they put this folder on ``sys.path``), so the saved
``model_info.json`` names the actor-critic ``fake_run.FakeActorCritic``; a subprocess that loads such a
run needs this folder on its ``PYTHONPATH`` too.
"""
import os
import os.path as osp

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from torch import nn

from spinup_lite.utils.logx import EpochLogger

HERE = osp.dirname(osp.abspath(__file__))


class FakeActorCritic(nn.Module):
    """A linear policy with the constructor and ``act`` method every spinup_lite actor-critic has.

    Discrete actions: logits = W obs; ``deterministic=True`` takes the argmax, otherwise samples.
    Box actions: mean = tanh(W obs) scaled to the bounds; ``deterministic=True`` returns the mean,
    otherwise adds Gaussian noise (std 0.3 of the half-range) and clips.

    ``FakeActorCritic.deterministic_calls`` records the ``deterministic`` flag of every ``act`` call, so a
    test can check what a loaded policy was asked for.
    """

    deterministic_calls = []

    def __init__(self, observation_space, action_space, hidden_sizes=(4,)):
        super().__init__()
        obs_dim = int(np.prod(observation_space.shape))
        self.discrete = isinstance(action_space, spaces.Discrete)
        act_dim = int(action_space.n) if self.discrete else int(np.prod(action_space.shape))
        # hidden_sizes only checks that ac_kwargs travel through model_info.json; the policy is linear.
        self.hidden_sizes = tuple(hidden_sizes)
        self.linear = nn.Linear(obs_dim, act_dim)
        if not self.discrete:
            self.register_buffer("low", torch.as_tensor(action_space.low, dtype=torch.float32))
            self.register_buffer("high", torch.as_tensor(action_space.high, dtype=torch.float32))

    def act(self, obs, deterministic=False):
        FakeActorCritic.deterministic_calls.append(deterministic)
        with torch.no_grad():
            out = self.linear(obs)
            if self.discrete:
                if deterministic:
                    return out.argmax(-1).numpy()
                return torch.distributions.Categorical(logits=out).sample().numpy()
            half_range = (self.high - self.low) / 2
            mean = self.low + half_range * (torch.tanh(out) + 1)
            if deterministic:
                return mean.numpy()
            noisy = mean + 0.3 * half_range * torch.randn_like(mean)
            return torch.maximum(torch.minimum(noisy, self.high), self.low).numpy()


class NoWindowEnv(gym.Env):
    """A 10-step environment that claims a 'human' render mode but fails to open its window on reset,
    like an env whose viewer library (pygame, glfw) is missing. Registered as ``FakeNoWindow-v0``."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, render_mode=None):
        self.render_mode = render_mode
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self.steps = 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        if self.render_mode == "human":
            raise RuntimeError("cannot open a window: no viewer library")
        self.steps = 0
        return np.zeros(4, dtype=np.float32), {}

    def step(self, action):
        self.steps += 1
        return np.zeros(4, dtype=np.float32), 1.0, self.steps >= 10, False, {}

    def render(self):
        if self.render_mode == "rgb_array":
            return np.full((8, 8, 3), 25 * self.steps, dtype=np.uint8)
        return None


if "FakeNoWindow-v0" not in gym.registry:
    gym.register("FakeNoWindow-v0", entry_point=__name__ + ":NoWindowEnv")


def write_policy_run(run_dir, env_id="CartPole-v1", snapshots=(), hidden_sizes=(4,), save_env=True, seed=0,
                     **make_kwargs):
    """Write a run folder holding a FakeActorCritic for ``env_id``, as a training function would.

    Args:
        run_dir: folder to create.
        env_id (str): Gymnasium id; the env goes to env.json unless ``save_env`` is False.
        snapshots (iterable of int): extra ``model{N}.pt`` snapshots to write besides ``model.pt``.
        make_kwargs: passed to ``gym.make`` (they end up in env.json).

    Returns:
        the FakeActorCritic whose weights were saved.
    """
    torch.manual_seed(seed)
    env = gym.make(env_id, **make_kwargs)
    logger = EpochLogger(output_dir=str(run_dir), exp_name="fake")
    logger.save_config(dict(env_id=env_id, seed=seed))
    ac = FakeActorCritic(env.observation_space, env.action_space, hidden_sizes=hidden_sizes)
    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space, dict(hidden_sizes=hidden_sizes))
    for itr in snapshots:
        logger.save_state({"env": env} if save_env else {}, itr)
    logger.save_state({"env": env} if save_env else {})
    logger.log_tabular("Epoch", 0)
    logger.log_tabular("TotalEnvInteracts", 100)
    logger.log_tabular("AverageEpRet", 1.0)
    logger.dump_tabular()
    env.close()
    return ac


def write_progress_run(run_dir, columns, exp_name=None):
    """Write a run folder with only config.json and progress.txt, through the real EpochLogger.

    Args:
        run_dir: folder to create.
        columns (dict): column name -> sequence of per-epoch values (all the same length; nan allowed).
        exp_name (str or None): goes to config.json (None: config.json has no exp_name).
    """
    logger = EpochLogger(output_dir=str(run_dir), exp_name=exp_name)
    logger.save_config(dict(note="fake run for plot tests"))
    n_rows = len(next(iter(columns.values())))
    for row in range(n_rows):
        for name, vals in columns.items():
            logger.log_tabular(name, float(vals[row]))
        logger.dump_tabular()
    # Logger keeps its file open until exit; close it so the test reads a complete file on any platform.
    logger.output_file.close()


def bench_tree(root, n_epochs=6, steps_per_epoch=1000):
    """A data folder with 2 groups x 2 seeds of on-policy-looking runs, with known curves.

    Layout (the Spinning Up shape)::

        root/bench_algo1/bench_algo1_s0/   exp_name bench_algo1, AverageEpRet = 10*epoch + 0
        root/bench_algo1/bench_algo1_s10/                        AverageEpRet = 10*epoch + 4
        root/bench_algo2/bench_algo2_s0/   exp_name bench_algo2, AverageEpRet = -epoch + 0
        root/bench_algo2/bench_algo2_s10/                        AverageEpRet = -epoch + 2
        root/other/other_s0/               exp_name other,       AverageEpRet = 1

    Returns:
        dict group -> list of (x, y) arrays per seed, in path order.
    """
    epochs = np.arange(n_epochs)
    x = (epochs + 1) * steps_per_epoch
    curves = {
        "bench_algo1": [10.0 * epochs + 0, 10.0 * epochs + 4],
        "bench_algo2": [-1.0 * epochs + 0, -1.0 * epochs + 2],
    }
    for group, ys in curves.items():
        for seed, y in zip((0, 10), ys):
            write_progress_run(osp.join(root, group, "%s_s%d" % (group, seed)),
                               dict(Epoch=epochs, AverageEpRet=y, LossPi=-y / 10, TotalEnvInteracts=x),
                               exp_name=group)
    write_progress_run(osp.join(root, "other", "other_s0"),
                       dict(Epoch=epochs, AverageEpRet=np.ones(n_epochs), TotalEnvInteracts=x), exp_name="other")
    return {group: [(x.astype(float), np.asarray(y, float)) for y in ys] for group, ys in curves.items()}


def subprocess_env():
    """Environment variables for a child Python that must import this module (``fake_run``)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (HERE, env.get("PYTHONPATH")) if p)
    return env
