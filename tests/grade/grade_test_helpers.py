"""Plain helpers shared by the grader's tests (fixtures live in conftest.py)."""
import os

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def edited_source(path, old, new):
    """The source of the file at ``path`` with one piece ``old`` replaced by ``new``: a plausible wrong answer
    made from a reference solution (``old`` must be there, so a changed solution cannot make a test vacuous)."""
    with open(path) as f:
        source = f.read()
    assert old in source, old
    return source.replace(old, new)


def by_name(report):
    """The report's results as a dict: check name -> CheckResult."""
    return {r.name: r for r in report.results}


# A correct exercise 1.1 answer that the sandbox tests wrap with misbehaviour of all kinds.
CORRECT_BODY = """
import math, torch
def gaussian_likelihood(x, mu, log_std):
    return (-0.5 * (((x - mu) / torch.exp(log_std)) ** 2 + 2 * log_std + math.log(2 * math.pi))).sum(-1)
"""
