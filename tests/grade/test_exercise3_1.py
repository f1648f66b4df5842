"""Exercise 3.1 through the grader: plausible wrong Double DQN targets, each caught and, where it is a known
slip, named. (The reference solution at full marks and the template at zero: exercises/test_exercises.py.)"""
import os

from grade_test_helpers import REPO_ROOT, by_name, edited_source

SOLUTION = os.path.join(REPO_ROOT, "solutions/problem_set_3/exercise3_1.py")
VALUES_CHECK = "double_dqn_target: random batch (batch 32, 4 actions)"


def solution_with(old, new):
    """The solution's source with one piece changed, i.e. a plausible wrong answer."""
    return edited_source(SOLUTION, old, new)


def test_plain_dqn_target_is_named(submit_checks):
    report = submit_checks("3.1", solution_with("q_next_online.argmax(dim=-1, keepdim=True)",
                                         "q_next_target.argmax(dim=-1, keepdim=True)"))
    failed = by_name(report)[VALUES_CHECK]
    assert not failed.passed and "plain DQN target" in failed.message


def test_swapped_networks_are_named(submit_checks):
    report = submit_checks("3.1", solution_with(
        "best_action = q_next_online.argmax(dim=-1, keepdim=True)            # [B, 1], chosen by the online net\n"
        "        value_of_best = q_next_target.gather(",
        "best_action = q_next_target.argmax(dim=-1, keepdim=True)\n"
        "        value_of_best = q_next_online.gather("))
    assert "swap the roles" in by_name(report)[VALUES_CHECK].message


def test_missing_done_mask_is_named(submit_checks):
    report = submit_checks("3.1", solution_with("gamma * (1 - done) * value_of_best", "gamma * value_of_best"))
    failed = by_name(report)["double_dqn_target: terminal transitions (done = 1) do not bootstrap"]
    assert not failed.passed and "(1 - done) mask" in failed.message


def test_target_of_shape_batch_by_one_gets_a_hint(submit_checks):
    report = submit_checks("3.1", solution_with(".squeeze(-1)", ""))
    failed = by_name(report)[VALUES_CHECK]
    assert "expected shape [32], got shape [32, 32]" in failed.message and "broadcast" in failed.message


def test_target_with_a_graph_loses_the_gradient_check_only(submit_checks):
    report = submit_checks("3.1", solution_with("    with torch.no_grad():\n", "    if True:\n"))
    results = by_name(report)
    assert results[VALUES_CHECK].passed
    failed = results["double_dqn_target: the target carries no gradient"]
    assert not failed.passed and "torch.no_grad()" in failed.message


def test_in_place_change_of_the_rewards_is_caught(submit_checks):
    report = submit_checks("3.1", solution_with("return rew + gamma * (1 - done) * value_of_best",
                                         "return rew.add_(gamma * (1 - done) * value_of_best)"))
    results = by_name(report)
    assert results[VALUES_CHECK].passed
    failed = results["double_dqn_target: the inputs are not changed in place"]
    assert not failed.passed and "'rew'" in failed.message
