"""PPO: early stopping on KL, and learning on CartPole-v1 (discrete) and InvertedPendulum-v5 (continuous)."""
import csv
import os

import gymnasium as gym
import pytest
import torch

from spinup_lite import ppo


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


def test_early_stopping_on_kl(tmp_path):
    common = dict(steps_per_epoch=400, epochs=2, train_pi_iters=20, train_v_iters=2)
    # A tiny target: the first step already moves the policy further than 1.5 * target_kl.
    ppo(cartpole, target_kl=1e-7, logger_kwargs=dict(output_dir=str(tmp_path / "tiny")), **common)
    for row in read_progress(str(tmp_path / "tiny")):
        assert float(row["StopIter"]) <= 2
    # A huge target never stops early: every one of the train_pi_iters steps is taken.
    ppo(cartpole, target_kl=1e6, logger_kwargs=dict(output_dir=str(tmp_path / "huge")), **common)
    for row in read_progress(str(tmp_path / "huge")):
        assert float(row["StopIter"]) == 20
        assert 0 <= float(row["ClipFrac"]) <= 1


def test_minibatches_take_the_expected_gradient_steps(tmp_path):
    # 400 steps in minibatches of 64: 7 per pass (the last one of 16), 3 passes = 21 steps when the KL
    # target never stops them; the value function takes as many, whatever train_v_iters says.
    steps = []
    original = torch.optim.Adam.step

    def counting_step(self, *args, **kwargs):
        steps.append(self.param_groups[0]["lr"])
        return original(self, *args, **kwargs)

    torch.optim.Adam.step = counting_step
    try:
        ppo(cartpole, steps_per_epoch=400, epochs=2, minibatch_size=64, update_epochs=3, target_kl=1e6,
            train_pi_iters=80, train_v_iters=80, pi_lr=3e-4, vf_lr=1e-3,
            logger_kwargs=dict(output_dir=str(tmp_path)))
    finally:
        torch.optim.Adam.step = original
    assert [float(row["StopIter"]) for row in read_progress(str(tmp_path))] == [21.0, 21.0]
    assert steps.count(3e-4) == 2 * 21 and steps.count(1e-3) == 2 * 21


@pytest.mark.learning
def test_ppo_learns_cartpole(tmp_path):
    # With 8 environments side by side (250 steps each per epoch): the vectorised rollout learns too. The
    # default, one-environment path gives the rows of the code before num_envs existed
    # (test_on_policy.test_default_rows_equal_the_code_before_num_envs), whose learning this test checked.
    ppo(cartpole, seed=0, steps_per_epoch=2000, epochs=10, num_envs=8, logger_kwargs=dict(output_dir=str(tmp_path)))
    returns = [float(r["AverageEpRet"]) for r in read_progress(str(tmp_path))]
    assert returns[0] < 40  # a random policy balances the pole for about 20 steps
    assert returns[-1] >= 150, returns


@pytest.mark.learning
def test_ppo_learns_inverted_pendulum(tmp_path):
    # Tuned for a short budget: a larger policy step (pi_lr, target_kl) and a shorter horizon (gamma).
    ppo(lambda: gym.make("InvertedPendulum-v5"), seed=0, steps_per_epoch=2000, epochs=10, pi_lr=3e-3,
        target_kl=0.05, gamma=0.95, logger_kwargs=dict(output_dir=str(tmp_path)))
    returns = [float(r["AverageEpRet"]) for r in read_progress(str(tmp_path))]
    assert returns[0] < 30  # a random policy keeps the pole up for about 10 steps
    # The return jumps between epochs on this task (1000 is the most there is); take the better of the last two.
    assert max(returns[-2:]) >= 250, returns
