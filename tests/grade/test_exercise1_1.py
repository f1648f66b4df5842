"""Exercise 1.1 through the whole grader: the usual wrong answers. (The reference solution at full marks and
the template at zero: exercises/test_exercises.py, run with the notebooks.)"""
import os

from grade_test_helpers import REPO_ROOT, by_name

from spinup_lite.grade import grade_file


def test_forgetting_the_log_std_term_is_named(submit):
    report = submit("1.1", """
        import math, torch
        def gaussian_likelihood(x, mu, log_std):
            return (-0.5 * (((x - mu) / torch.exp(log_std)) ** 2 + math.log(2 * math.pi))).sum(-1)
        """)
    first = by_name(report)["random batch (batch 32, dim 4)"]
    assert not first.passed and first.points == 0
    assert "leave out the log-std term" in first.message
    assert "batch element" in first.message and "expected" in first.message


def test_missing_constant_is_named(submit):
    report = submit("1.1", """
        import torch
        def gaussian_likelihood(x, mu, log_std):
            return (-0.5 * ((x - mu) / torch.exp(log_std)) ** 2 - log_std).sum(-1)
        """)
    assert report.score == 0
    assert "constant -0.5*log(2*pi)" in report.results[0].message


def test_summing_over_the_wrong_axis_reports_the_shape(submit):
    report = submit("1.1", """
        import math, torch
        def gaussian_likelihood(x, mu, log_std):
            return (-0.5 * (((x - mu) / torch.exp(log_std)) ** 2 + 2 * log_std + math.log(2 * math.pi))).sum(0)
        """)
    first = report.results[0]
    assert "expected shape [32], got shape [4]" in first.message
    assert "batch axis" in first.message
    # A batch of one has the same shape either way only if dim == 1; here dim is 5, so it fails too.
    assert not by_name(report)["batch of one"].passed


def test_numpy_round_trip_loses_the_gradient(submit):
    report = submit("1.1", """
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


def test_hard_coded_public_answer_fails_the_hidden_checks(submit):
    from spinup_lite.grade import ex1_1, public_checks

    expected, _, _ = ex1_1.reference(public_checks.PUBLIC["1.1"][0].make_case(None))
    report = submit("1.1", """
        import torch
        ANSWER = %r
        def gaussian_likelihood(x, mu, log_std):
            return torch.tensor(ANSWER, dtype=torch.float32)
        """ % (expected.tolist(),))
    results = by_name(report)
    assert results["random batch (batch 32, dim 4)"].passed
    assert all(not r.passed for r in report.results if r.hidden)


def test_returning_a_numpy_array_is_a_type_error_message(submit):
    report = submit("1.1", """
        import numpy as np
        def gaussian_likelihood(x, mu, log_std):
            return np.zeros(x.shape[0])
        """)
    assert report.score == 0
    assert "expected a torch.Tensor of shape [32], got a numpy.ndarray" in report.results[0].message
