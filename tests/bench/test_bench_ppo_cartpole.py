"""Tests of bench/bench_ppo_cartpole.py: the solve criterion both libraries are timed by, and its settings."""
import ast
import os.path as osp

import gymnasium as gym
import numpy as np
import pytest

from bench_scripts import load_bench_script

REPO = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))


def _load():
    return load_bench_script("bench_ppo_cartpole")


class _FixedLength(gym.Env):
    """Episodes of ``length`` steps, reward 1 per step."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, length):
        self.length, self.t = length, 0

    def reset(self, seed=None, options=None):
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(1, np.float32), 1.0, self.t >= self.length, False, {}


def test_episode_clock_stops_once_the_last_20_episodes_average_475():
    bench = _load()
    record = dict(steps=0, episodes=[], start=0.0, cpu_start=0.0)
    short, long = bench.EpisodeClock(_FixedLength(100), record), bench.EpisodeClock(_FixedLength(500), record)
    # Two environments sharing one record, as a vectorised run's do. 19 long episodes and a short one: the
    # mean of the last 20 is (19 * 500 + 100) / 20 = 480 >= 475, reached at the end of the 20th episode.
    for env, episodes in ((short, 1), (long, 18)):
        for _ in range(episodes):
            env.reset()
            for _ in range(env.env.length):
                env.step(0)
    assert len(record["episodes"]) == 19 and record["steps"] == 100 + 18 * 500
    long.reset()
    with pytest.raises(bench.Solved):
        for _ in range(500):
            long.step(0)
    wall, cpu, steps, episode_return = record["episodes"][-1]
    assert steps == 100 + 19 * 500 and episode_return == 500.0


def test_recommended_settings_are_the_ppo_pages():
    """The benchmark times the settings book/en/ppo.md recommends, and the page trains with."""
    bench = _load()
    with open(osp.join(REPO, "book", "en", "ppo.md"), encoding="utf-8") as f:
        line = next(line for line in f if line.startswith("recommended = dict("))
    call = ast.parse(line.split("=", 1)[1].strip(), mode="eval").body
    assert {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords} == bench.RECOMMENDED
