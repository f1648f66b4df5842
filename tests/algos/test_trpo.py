"""TRPO / NPG: the conjugate-gradient solver, the line search, and learning on CartPole."""
import csv
import os

import gymnasium as gym
import numpy as np
import pytest
import torch

from spinup_lite import trpo
from spinup_lite.algos.trpo import core
from spinup_lite.algos.trpo.trpo import conjugate_gradient
from spinup_lite.utils.errors import UserError


@pytest.fixture(autouse=True)
def one_thread():
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def read_progress(run_dir):
    with open(os.path.join(run_dir, "progress.txt")) as f:
        return list(csv.DictReader(f, delimiter="\t"))


def cartpole():
    return gym.make("CartPole-v1")


def test_conjugate_gradient_solves_spd_system():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(6, 6))
    a = torch.tensor(m @ m.T + 0.5 * np.eye(6), dtype=torch.float64)  # symmetric positive definite
    b = torch.tensor(rng.normal(size=6), dtype=torch.float64)
    x = conjugate_gradient(lambda v: a @ v, b, iters=6)  # n iterations are exact for n unknowns
    np.testing.assert_allclose(x.numpy(), np.linalg.solve(a.numpy(), b.numpy()), rtol=1e-4, atol=1e-6)
    # Fewer iterations still make progress towards the solution.
    x2 = conjugate_gradient(lambda v: a @ v, b, iters=2)
    assert torch.linalg.norm(a @ x2 - b) < torch.linalg.norm(b)


def test_unknown_algo_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="'trpo' or 'npg'"):
        trpo(cartpole, algo="ppo", logger_kwargs=dict(output_dir=str(tmp_path)))


def test_steps_respect_the_kl_limit(tmp_path):
    delta = 0.01
    trpo(cartpole, steps_per_epoch=500, epochs=3, delta=delta, train_v_iters=5,
         logger_kwargs=dict(output_dir=str(tmp_path / "trpo")))
    for row in read_progress(str(tmp_path / "trpo")):
        assert 0 < float(row["KL"]) <= delta
        assert float(row["DeltaLossPi"]) <= 0  # the accepted step improved the surrogate
        assert 0 <= float(row["BacktrackIters"]) < 10

    # NPG takes the full step, whose KL is about delta by the quadratic model of the KL.
    trpo(cartpole, steps_per_epoch=500, epochs=3, delta=delta, train_v_iters=5, algo="npg",
         logger_kwargs=dict(output_dir=str(tmp_path / "npg")))
    rows = read_progress(str(tmp_path / "npg"))
    assert "BacktrackIters" not in rows[0]
    for row in rows:
        assert 0.2 * delta < float(row["KL"]) < 2 * delta


def test_failed_line_search_keeps_old_policy(tmp_path):
    # A KL limit no step can meet: every try is rejected and the policy must stay as it was built.
    ac = trpo(cartpole, steps_per_epoch=300, epochs=1, delta=1e-12, backtrack_iters=4, train_v_iters=5,
              logger_kwargs=dict(output_dir=str(tmp_path)))
    row = read_progress(str(tmp_path))[0]
    assert float(row["BacktrackIters"]) == 4
    assert float(row["KL"]) == 0.0
    torch.manual_seed(0)  # the same seed the run used, so the same initial weights
    env = cartpole()
    fresh = core.MLPActorCritic(env.observation_space, env.action_space)
    for p_trained, p_fresh in zip(ac.pi.parameters(), fresh.pi.parameters()):
        torch.testing.assert_close(p_trained, p_fresh, rtol=0, atol=0)
    # The value function is still trained.
    assert any(not torch.equal(a, b) for a, b in zip(ac.v.parameters(), fresh.v.parameters()))


@pytest.mark.learning
def test_trpo_learns_cartpole(tmp_path):
    trpo(cartpole, seed=0, steps_per_epoch=2000, epochs=9, logger_kwargs=dict(output_dir=str(tmp_path)))
    returns = [float(r["AverageEpRet"]) for r in read_progress(str(tmp_path))]
    assert returns[0] < 40  # a random policy balances the pole for about 20 steps
    assert returns[-1] >= 150, returns
