"""The report: the JSON matches the text, the command line's exit codes, and check() from a notebook."""
import json
import os
import re
import subprocess
import sys

import pytest
from grade_test_helpers import REPO_ROOT

from spinup_lite.grade import check

CHECK_LINE = re.compile(r"^  (PASS|FAIL)  (\d+)/(\d+)  \[(public|hidden)\] (.*)$")
SCORE_LINE = re.compile(r"^Score: (\d+)/(\d+) ")


def parse_text_report(text):
    """Read the checks (status, points, visibility, name, message) and the total back out of a text report."""
    checks, total = [], None
    for line in text.splitlines():
        match = CHECK_LINE.match(line)
        if match:
            status, points, max_points, visibility, name = match.groups()
            checks.append(dict(name=name, hidden=visibility == "hidden", passed=status == "PASS",
                               points=int(points), max_points=int(max_points), message=[]))
        elif line.startswith("        ") and checks:
            checks[-1]["message"].append(line[8:])
        elif SCORE_LINE.match(line):
            total = tuple(int(n) for n in SCORE_LINE.match(line).groups())
    for c in checks:
        c["message"] = "\n".join(c["message"])
    return checks, total


def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=REPO_ROOT)
    return subprocess.run([sys.executable, "-m", "spinup_lite.grade", *args], capture_output=True, text=True,
                          cwd=REPO_ROOT, env=env)


def test_json_matches_text_report_for_a_partly_wrong_answer(tmp_path):
    submission = tmp_path / "exercise1_1.py"
    # Right on a batch of one and in one dimension only by accident? No: this one drops the constant, so it
    # fails everywhere except where the grader cannot tell; the point here is a mix of messages.
    submission.write_text("import torch\n"
                          "def gaussian_likelihood(x, mu, log_std):\n"
                          "    if x.shape[0] == 1:\n"
                          "        raise RuntimeError('no batch of one, please')\n"
                          "    return torch.distributions.Normal(mu, log_std.exp()).log_prob(x).sum(-1)\n")
    out = tmp_path / "report.json"
    result = run_cli(str(submission), "--json", str(out), "--seed", "7")
    assert result.returncode == 1, result.stderr
    report = json.loads(out.read_text())
    checks, total = parse_text_report(result.stdout)
    assert checks == report["checks"]
    assert total == (report["score"], report["max_score"])
    assert report["seed"] == 7 and "seed 7" in result.stdout
    assert [c["passed"] for c in checks].count(False) == 1


def test_full_marks_exit_zero_and_usage_errors_exit_two(tmp_path):
    result = run_cli("solutions/problem_set_1/exercise1_1.py")
    assert result.returncode == 0, result.stdout + result.stderr
    missing = run_cli(str(tmp_path / "nope.py"))
    assert missing.returncode == 2
    assert missing.stderr.count("\n") == 1 and "no such file" in missing.stderr and "Traceback" not in missing.stderr
    unknown = tmp_path / "homework.py"
    unknown.write_text("x = 1\n")
    result = run_cli(str(unknown))
    assert result.returncode == 2 and "cannot tell which exercise" in result.stderr
    ungraded = run_cli("exercises/problem_set_2/exercise2_2.py")
    assert ungraded.returncode == 2 and "no automatic checks" in ungraded.stderr


def test_check_from_a_notebook_sends_the_function_with_cloudpickle(capsys):
    import math

    import torch

    def gaussian_likelihood(x, mu, log_std):     # defined here, like a notebook cell: pickled by value
        z = (x - mu) * torch.exp(-log_std)
        return (-0.5 * (z ** 2 + 2 * log_std + math.log(2 * math.pi))).sum(-1)

    report = check("1.1", gaussian_likelihood, seed=3)
    printed = capsys.readouterr().out
    assert report.full_marks
    assert printed.strip() == report.text()
    assert "Score: 10/10" in printed


def test_check_from_a_notebook_reports_a_wrong_function():
    def gaussian_likelihood(x, mu, log_std):
        raise NotImplementedError("gaussian_likelihood not implemented yet: fill in the body")

    report = check("1.1", gaussian_likelihood, seed=3, quiet=True)
    assert report.score == 0
    assert "not implemented yet" in report.results[0].message


@pytest.mark.parametrize("make, words", [
    (lambda tmp: tmp / "nope_exercise1_1.py", "no such file"),
    (lambda tmp: tmp, "is a folder"),
    (lambda tmp: _write(tmp / "answer.py", 'EXERCISE = "9.9"\n'), "no automatically graded exercise '9.9'"),
    (lambda tmp: _write(tmp / "exercise1_3.py", ""), "is empty; copy the template exercises/problem_set_1/exercise1_3.py"),
    (lambda tmp: _write(tmp / "exercise1_1.py", "\n   \n"), "is empty"),
])
def test_a_usage_error_is_one_line_found_before_any_heavy_import(tmp_path, make, words):
    """A wrong file name, a folder, an unknown exercise, an empty file: exit 2, one line on stderr, nothing on
    stdout, and numpy/torch never imported (that is what makes the answer instant; the time itself is measured
    by bench/bench_grade_latency.py, not here)."""
    path = str(make(tmp_path))
    result = run_cli(path)
    assert result.returncode == 2 and result.stdout == "", result.stdout + result.stderr
    assert result.stderr.count("\n") == 1 and words in result.stderr and "Traceback" not in result.stderr, result.stderr
    assert result.stderr.startswith("spinup_lite.grade: error: ")
    traced = subprocess.run([sys.executable, "-X", "importtime", "-m", "spinup_lite.grade", path], capture_output=True,
                            text=True, cwd=REPO_ROOT, env=dict(os.environ, PYTHONPATH=REPO_ROOT))
    imported = {line.rsplit("|", 1)[-1].strip() for line in traced.stderr.splitlines() if line.startswith("import time:")}
    assert traced.returncode == 2 and "spinup_lite.grade.exercises" in imported, traced.stderr[-2000:]
    assert not imported & {"numpy", "torch", "cloudpickle", "spinup_lite.grade.sandbox"}, sorted(imported)


def _write(path, text):
    path.write_text(text)
    return path
