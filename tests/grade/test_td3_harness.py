"""Exercise 1.3's training side: spinup_lite.td3 really runs the student's target and losses."""
import importlib.util
import os

import gymnasium as gym
from grade_test_helpers import REPO_ROOT

from spinup_lite.grade.td3_harness import train_td3_with
from spinup_lite.utils.plot import read_progress


def load_solution():
    path = os.path.join(REPO_ROOT, "solutions/problem_set_1/exercise1_3.py")
    spec = importlib.util.spec_from_file_location("exercise1_3_solution", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_training_calls_the_submitted_functions_and_restores_td3_afterwards(tmp_path):
    solution = load_solution()
    calls = {"target": 0, "loss_q": 0, "loss_pi": 0}

    def counted(name, fn):
        def wrapper(*args):
            calls[name] += 1
            return fn(*args)
        return wrapper

    losses = (counted("target", solution.compute_target), counted("loss_q", solution.compute_loss_q),
              counted("loss_pi", solution.compute_loss_pi))
    import spinup_lite.algos.td3.td3 as td3_module
    originals = (td3_module.compute_loss_q, td3_module.compute_loss_pi)

    train_td3_with(losses, lambda: gym.make("Pendulum-v1"), ac_kwargs=dict(hidden_sizes=(16, 16)), seed=0,
                   steps_per_epoch=300, epochs=2, start_steps=200, update_after=200, max_ep_len=100,
                   num_test_episodes=1,
                   logger_kwargs=dict(output_dir=str(tmp_path), exp_name="harness"))

    # Episodes of 100 steps, updates at the end of each episode once past the 200 warm-up steps: 400 updates,
    # every one through the submitted target and Q-loss, every second one (policy_delay=2) through the policy loss.
    assert calls == {"target": 400, "loss_q": 400, "loss_pi": 200}
    progress = read_progress(os.path.join(str(tmp_path), "progress.txt"))
    assert len(progress["Epoch"]) == 2 and "AverageQ1Vals" in progress
    assert (td3_module.compute_loss_q, td3_module.compute_loss_pi) == originals, "td3 must be restored"
