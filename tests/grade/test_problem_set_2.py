"""Problem set 2: the bugged DDPG actor-critic really has the [batch, 1] bug, and the committed data behind the
solution pages is complete (so the book's plots are drawn from six finished runs per exercise)."""
import copy
import json
import os
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
from grade_test_helpers import REPO_ROOT

sys.path.insert(0, os.path.join(REPO_ROOT, "exercises", "problem_set_2"))

import exercise2_1  # noqa: E402
import exercise2_2  # noqa: E402

from spinup_lite.algos.ddpg import core as ddpg_core  # noqa: E402
from spinup_lite.algos.ddpg.ddpg import compute_loss_q  # noqa: E402
from spinup_lite.utils.errors import UserError  # noqa: E402


def test_bugged_actor_critic_is_refused_by_the_shape_check(monkeypatch):
    monkeypatch.delenv("SPINUP_LITE_SHAPE_CHECKS", raising=False)
    env = gym.make("Pendulum-v1")
    bugged = exercise2_2.BuggedActorCritic(env.observation_space, env.action_space, hidden_sizes=(16, 16))
    batch = 4
    data = dict(obs=torch.zeros(batch, 3), act=torch.zeros(batch, 1), rew=torch.zeros(batch),
                obs2=torch.zeros(batch, 3), done=torch.zeros(batch))
    with pytest.raises(UserError, match=r"shape \[4, 1\]"):
        compute_loss_q(bugged, copy.deepcopy(bugged), data, 0.99)


def test_bugged_actor_critic_returns_column_q_values_and_a_different_loss(monkeypatch):
    monkeypatch.setenv("SPINUP_LITE_SHAPE_CHECKS", "0")  # what exercise2_2.run_experiment does for it
    env = gym.make("Pendulum-v1")
    torch.manual_seed(0)
    bugged = exercise2_2.BuggedActorCritic(env.observation_space, env.action_space, hidden_sizes=(16, 16))
    correct = ddpg_core.MLPActorCritic(env.observation_space, env.action_space, hidden_sizes=(16, 16))
    correct.load_state_dict(bugged.state_dict())           # same weights: only the shapes differ
    batch = 8
    rng = np.random.default_rng(0)
    data = dict(obs=torch.as_tensor(rng.normal(size=(batch, 3)), dtype=torch.float32),
                act=torch.as_tensor(rng.uniform(-2, 2, (batch, 1)), dtype=torch.float32),
                rew=torch.as_tensor(rng.normal(size=batch), dtype=torch.float32),
                obs2=torch.as_tensor(rng.normal(size=(batch, 3)), dtype=torch.float32),
                done=torch.as_tensor(rng.uniform(size=batch) < 0.5, dtype=torch.float32))
    assert bugged.q(data["obs"], data["act"]).shape == (batch, 1)
    assert correct.q(data["obs"], data["act"]).shape == (batch,)

    bugged_loss, _ = compute_loss_q(bugged, copy.deepcopy(bugged), data, 0.99)
    correct_loss, _ = compute_loss_q(correct, copy.deepcopy(correct), data, 0.99)
    with torch.no_grad():
        q = correct.q(data["obs"], data["act"])
        q_targ = correct.q(data["obs2"], correct.pi(data["obs2"]))
        # The broadcast the solution page describes: entry (i, j) mixes transition j's reward with i's s'.
        backup = data["rew"][None, :] + 0.99 * (1 - data["done"][None, :]) * q_targ[:, None]
        expected_bugged = ((q[:, None] - backup) ** 2).mean()
    assert torch.allclose(bugged_loss, expected_bugged, atol=1e-5)
    assert not torch.allclose(bugged_loss, correct_loss, atol=1e-3)


@pytest.mark.parametrize("name, groups, epochs", [
    ("ex2_1", ["ex2-1_hopper-v5_v0", "ex2-1_hopper-v5_v80"], exercise2_1.SETTINGS["small"][1]),
    ("ex2_2", ["ex2-2_correct_pendulum-v1", "ex2-2_bugged_pendulum-v1"], exercise2_2.SETTINGS["small"][1]),
])
def test_committed_solution_data_is_complete(name, groups, epochs):
    root = os.path.join(REPO_ROOT, "book", "data", name)
    for group in groups:
        runs = sorted(os.listdir(os.path.join(root, group)))
        assert len(runs) == len(exercise2_1.SEEDS), (group, runs)
        for run in runs:
            folder = os.path.join(root, group, run)
            with open(os.path.join(folder, "config.json")) as f:
                assert json.load(f)["epochs"] == epochs
            with open(os.path.join(folder, "progress.txt")) as f:
                assert len(f.read().strip().splitlines()) == epochs + 1   # header + one row per epoch
