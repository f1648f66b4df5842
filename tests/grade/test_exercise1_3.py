"""Exercise 1.3 through the grader: plausible wrong targets and losses. (The reference solution at full marks
and the template at zero: exercises/test_exercises.py, run with the notebooks.)"""
import os

from grade_test_helpers import REPO_ROOT, by_name, edited_source

from spinup_lite.grade import grade_file

SOLUTION = os.path.join(REPO_ROOT, "solutions/problem_set_1/exercise1_3.py")
TARGET_CHECK = "compute_target: clipped double-Q target with target policy smoothing"
LOSS_Q_CHECK = "compute_loss_q: value, and gradients reach q1 and q2 only"


def solution_with(old, new):
    """The solution's source with one line changed, i.e. a plausible wrong answer."""
    return edited_source(SOLUTION, old, new)


def test_q_values_of_shape_batch_by_one_are_caught(submit_checks):
    report = submit_checks("1.3", solution_with(
        'q1 = ac.q1(data["obs"], data["act"])                                       # [B]',
        'q1 = ac.q1(data["obs"], data["act"]).unsqueeze(-1)'))
    failed = by_name(report)[LOSS_Q_CHECK]
    assert not failed.passed
    assert "[batch, 1] broadcast against the [batch] target" in failed.message
    # On a batch of one the outer "matrix" is 1 x 1, so that hidden check cannot see the bug.
    assert by_name(report)["compute_loss_q: batch of one"].passed


def test_target_with_batch_by_one_q_values_reports_the_broadcast_shape(submit_checks):
    report = submit_checks("1.3", solution_with(
        "ac_targ.q2(data[\"obs2\"], act_next))  # [B]",
        "ac_targ.q2(data[\"obs2\"], act_next)).unsqueeze(-1)"))
    failed = by_name(report)[TARGET_CHECK]
    assert "expected shape [32], got shape [32, 32]" in failed.message
    assert "broadcast" in failed.message


def test_missing_noise_clip_is_named(submit_checks):
    report = submit_checks("1.3", solution_with(
        "smoothing = torch.clamp(target_noise * epsilon, -noise_clip, noise_clip)",
        "smoothing = target_noise * epsilon"))
    results = by_name(report)
    failed = results["compute_target: large noise is clipped to [-noise_clip, noise_clip]"]
    assert not failed.passed and "leave out the clipping of the noise" in failed.message
    assert results["compute_loss_pi: value, and gradients reach pi"].passed


def test_using_max_instead_of_min_is_named(submit_checks):
    report = submit_checks("1.3", solution_with("q_next = torch.min(", "q_next = torch.max("))
    assert "maximum of the two target Q-values" in by_name(report)[TARGET_CHECK].message


def test_missing_done_mask_is_named(submit_checks):
    report = submit_checks("1.3", solution_with('gamma * (1 - data["done"]) * q_next', "gamma * q_next"))
    failed = by_name(report)["compute_target: terminal transitions (done = 1) do not bootstrap"]
    assert "(1 - done) mask" in failed.message


def test_target_with_gradient_is_caught(submit_checks):
    report = submit_checks("1.3", solution_with("    with torch.no_grad():\n        mu_next", "    if True:\n        mu_next"))
    results = by_name(report)
    assert results[TARGET_CHECK].passed
    assert "requires_grad=True" in results["compute_target: the target carries no gradient"].message


def test_policy_loss_without_minus_sign_is_named(submit_checks):
    report = submit_checks("1.3", solution_with('return -ac.q1(data["obs"], ac.pi(data["obs"])).mean()',
                                         'return ac.q1(data["obs"], ac.pi(data["obs"])).mean()'))
    assert "forget the minus sign" in by_name(report)["compute_loss_pi: value, and gradients reach pi"].message
