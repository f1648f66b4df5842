"""Exercise 1.1 through the whole grader: the usual wrong answers. (The reference solution at full marks and
the template at zero: exercises/test_exercises.py, run with the notebooks.)"""
import math
import os

from grade_test_helpers import REPO_ROOT, by_name

from spinup_lite.grade import grade_file


def test_forgetting_the_log_std_term_is_named(submit_checks):
    report = submit_checks("1.1", """
        import math, torch
        def gaussian_likelihood(x, mu, log_std):
            return (-0.5 * (((x - mu) / torch.exp(log_std)) ** 2 + math.log(2 * math.pi))).sum(-1)
        """)
    first = by_name(report)["random batch (batch 32, dim 4)"]
    assert not first.passed and first.points == 0
    assert "leave out the log-std term" in first.message
    assert "batch element" in first.message and "expected" in first.message


def test_missing_constant_is_named(submit_checks):
    report = submit_checks("1.1", """
        import torch
        def gaussian_likelihood(x, mu, log_std):
            return (-0.5 * ((x - mu) / torch.exp(log_std)) ** 2 - log_std).sum(-1)
        """)
    assert report.score == 0
    assert "constant -0.5*log(2*pi)" in report.results[0].message


def test_summing_over_the_wrong_axis_reports_the_shape(submit_checks):
    report = submit_checks("1.1", """
        import math, torch
        def gaussian_likelihood(x, mu, log_std):
            return (-0.5 * (((x - mu) / torch.exp(log_std)) ** 2 + 2 * log_std + math.log(2 * math.pi))).sum(0)
        """)
    first = report.results[0]
    assert "expected shape [32], got shape [4]" in first.message
    assert "batch axis" in first.message
    # A batch of one has the same shape either way only if dim == 1; here dim is 5, so it fails too.
    assert not by_name(report)["batch of one"].passed


def test_numpy_round_trip_loses_the_gradient(submit_checks):
    report = submit_checks("1.1", """
        import math, torch
        def gaussian_likelihood(x, mu, log_std):
            x, mu, log_std = (t.detach().numpy() for t in (x, mu, log_std))
            import numpy as np
            out = (-0.5 * (((x - mu) / np.exp(log_std)) ** 2 + 2 * log_std + math.log(2 * math.pi))).sum(-1)
            return torch.as_tensor(out)
        """)
    results = by_name(report)
    assert results["random batch (batch 32, dim 4)"].passed
    assert not results["gradients flow back to mu and log_std"].passed
    assert "no gradient reached mu" in results["gradients flow back to mu and log_std"].message


def test_hard_coded_public_answer_fails_the_hidden_checks(submit_checks):
    from spinup_lite.grade import ex1_1, public_checks

    expected, _, _ = ex1_1.reference(public_checks.PUBLIC["1.1"][0].make_case(None))
    report = submit_checks("1.1", """
        import torch
        ANSWER = %r
        def gaussian_likelihood(x, mu, log_std):
            return torch.tensor(ANSWER, dtype=torch.float32)
        """ % (expected.tolist(),))
    results = by_name(report)
    assert results["random batch (batch 32, dim 4)"].passed
    assert all(not r.passed for r in report.results if r.hidden)


def test_returning_a_numpy_array_is_a_type_error_message(submit_checks):
    report = submit_checks("1.1", """
        import numpy as np
        def gaussian_likelihood(x, mu, log_std):
            return np.zeros(x.shape[0])
        """)
    assert report.score == 0
    assert "expected a torch.Tensor of shape [32], got a numpy.ndarray" in report.results[0].message


# The original course's reference answer, written in PyTorch for this test: it divides by exp(log_std) + 1e-8,
# a stabilising epsilon, instead of exp(log_std) (issue 29: it used to get 9/10).
ORIGINAL_COURSE_EPS = """
    import math, torch
    EPS = 1e-8
    def gaussian_likelihood(x, mu, log_std):
        pre_sum = -0.5 * (((x - mu) / (torch.exp(log_std) + EPS)) ** 2 + 2 * log_std + math.log(2 * math.pi))
        return pre_sum.sum(dim=-1)
    """
# Really unstable: the standard deviation goes through exp(16 * log_std), which underflows to 0 in float32 for
# log_std below about -6.5 (the result is then -inf or nan) and overflows for log_std above about 5.5.
UNSTABLE = """
    import math, torch
    def gaussian_likelihood(x, mu, log_std):
        std = torch.exp(16 * log_std) ** (1 / 16)
        return (-0.5 * ((x - mu) / std) ** 2 - torch.log(std) - 0.5 * math.log(2 * math.pi)).sum(-1)
    """
EXTREME = "very small and very large standard deviations"


def _eps_answer(case, eps, in_log_term=False):
    """What an answer that adds ``eps`` to the standard deviation returns on ``case`` (float32, like torch)."""
    import torch

    x, mu, log_std = (torch.as_tensor(case[k]) for k in ("x", "mu", "log_std"))
    std = torch.exp(log_std) + eps
    log_term = torch.log(std) if in_log_term else log_std
    return (-0.5 * ((x - mu) / std) ** 2 - log_term - 0.5 * math.log(2 * math.pi)).sum(-1).numpy()


def _extreme_cases(count):
    import numpy as np

    from spinup_lite.grade.hidden_checks import HIDDEN

    check = next(c for c in HIDDEN["1.1"] if c.name == EXTREME)
    return check, [check.make_case(np.random.default_rng(seed)) for seed in range(count)]


def test_a_stabilising_epsilon_of_the_original_course_gets_full_marks(submit_checks):
    report = submit_checks("1.1", ORIGINAL_COURSE_EPS, seed=0)
    assert report.full_marks and report.score == 10, report.text()
    assert "what adding up to 1e-07 to the standard deviations changes" in by_name(report)[EXTREME].message


def test_the_epsilon_tolerance_admits_small_epsilons_on_every_draw_and_names_large_ones():
    """In the grader's process, on 200 draws of the extreme check's inputs: an epsilon up to 1e-7 (in the squared
    term alone, or in the log term too) always passes; 1e-5 always fails, and the report names the epsilon as
    the cause. Without the allowance, 1e-8 would fail some draws: the allowance is what makes it pass."""
    import numpy as np

    from spinup_lite.grade import compare, ex1_1

    check, cases = _extreme_cases(200)
    meta = {"result": dict(type="torch.Tensor", shape=[40], dtype="torch.float32")}
    plain_failures = 0
    for case in cases:
        expected = ex1_1.reference(case)[0]
        for eps, in_log_term in ((1e-8, False), (1e-8, True), (1e-7, False), (1e-7, True)):
            got = _eps_answer(case, eps, in_log_term).astype(np.float64)
            passed, message = check.evaluate(case, meta, dict(result=got))
            assert passed, (eps, in_log_term, message)
        plain_failures += not compare.close(_eps_answer(case, 1e-8), expected, ex1_1.ATOL, ex1_1.RTOL)
        passed, message = check.evaluate(case, meta, dict(result=_eps_answer(case, 1e-5).astype(np.float64)))
        assert not passed and "add an epsilon of 1e-05 to the standard deviation" in message, message
    assert plain_failures > 0, "1e-8 never needed the allowance: the test no longer shows why it exists"


def test_a_really_unstable_answer_still_fails_the_extreme_check(submit_checks):
    report = submit_checks("1.1", UNSTABLE, seed=0)
    results = by_name(report)
    assert not results[EXTREME].passed and "non-finite value" in results[EXTREME].message, report.text()
    assert all(r.passed for r in report.results if r.name != EXTREME), report.text()


def test_the_exercise_page_says_which_answers_pass_as_the_grader_decides():
    """Both languages' exercise 1.1 section states the grader's epsilon allowance and the unstable example."""
    from spinup_lite.grade import ex1_1

    assert ex1_1.STD_EPS == 1e-7, "update the sentence on book/*/exercises.md that says 10^{-7}"
    assert "std = torch.exp(16 * log_std) ** (1 / 16)" in UNSTABLE
    for language in ("en", "zh"):
        with open(os.path.join(REPO_ROOT, "book", language, "exercises.md"), encoding="utf-8") as f:
            page = f.read()
        section = page.split("exercise-1-1)=")[1].split("exercise-1-2)=")[0]
        for words in ("$10^{-7}$", "`exp(log_std) + 1e-8`", "`exp(16 * log_std) ** (1 / 16)`", "$-6.5$",
                      "add an epsilon of 1e-05 to the standard deviation"):
            assert words in section, (language, words)


def test_the_closed_form_reference_is_torchs_normal_with_autograd():
    """The grader's numpy reference (values and both gradients) equals torch.distributions.Normal in float64
    with autograd, on every check's inputs, for log_std of shape [batch, dim] and [dim]."""
    import numpy as np
    import torch

    from spinup_lite.grade import ex1_1
    from spinup_lite.grade.exercises import get_exercise

    for seed in range(5):
        for check in get_exercise("1.1").checks:
            case = check.make_case(np.random.default_rng(seed))
            x = torch.as_tensor(case["x"], dtype=torch.float64)
            mu = torch.tensor(case["mu"], dtype=torch.float64, requires_grad=True)
            log_std = torch.tensor(case["log_std"], dtype=torch.float64, requires_grad=True)
            logp = torch.distributions.Normal(mu, torch.exp(log_std)).log_prob(x).sum(dim=-1)
            grads = torch.autograd.grad(logp.sum(), [mu, log_std])
            ours = ex1_1.reference(case)
            for theirs, mine in zip([logp.detach()] + list(grads), ours):
                assert mine.shape == tuple(theirs.shape)
                np.testing.assert_allclose(mine, theirs.numpy(), rtol=1e-12, atol=1e-12)


def test_grading_exercise_1_1_imports_no_torch_in_the_graders_process(tmp_path):
    """Only the sandboxed process imports torch for exercise 1.1 (that is much of why a grade comes back fast)."""
    import subprocess
    import sys

    probe = ("import sys; from spinup_lite.grade import grade_file; "
             "report = grade_file(sys.argv[1], seed=0); "
             "assert report.full_marks, report.text(); "
             "assert 'torch' not in sys.modules, 'the grader imported torch'")
    result = subprocess.run([sys.executable, "-c", probe, os.path.join(REPO_ROOT, "solutions", "problem_set_1",
                                                                       "exercise1_1.py")],
                            capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=REPO_ROOT))
    assert result.returncode == 0, result.stdout + result.stderr
