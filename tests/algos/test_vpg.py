"""VPG: learning on CartPole-v1."""
import csv
import os

import gymnasium as gym
import pytest
import torch

from spinup_lite import vpg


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


@pytest.mark.learning
def test_vpg_learns_cartpole(tmp_path):
    # One policy-gradient step per epoch: a larger learning rate than the default 3e-4 learns in budget.
    vpg(cartpole, seed=0, steps_per_epoch=2000, epochs=12, pi_lr=1e-2,
        logger_kwargs=dict(output_dir=str(tmp_path)))
    returns = [float(r["AverageEpRet"]) for r in read_progress(str(tmp_path))]
    assert returns[0] < 40  # a random policy balances the pole for about 20 steps
    assert returns[-1] >= 150, returns
