"""The sandbox: hostile or broken submissions cost the check they break, and nothing else."""
import json
import os
import shutil
import subprocess
import sys

import pytest
from grade_test_helpers import CORRECT_BODY, by_name

from spinup_lite.grade import sandbox

BATCH_OF_ONE = "batch of one"


def test_endless_loop_times_out_and_the_other_checks_still_run(submit):
    report = submit("1.1", CORRECT_BODY + """
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    while x.shape[0] == 1:
        pass
    return _correct(x, mu, log_std)
""", time_limit=3)
    results = by_name(report)
    assert not results[BATCH_OF_ONE].passed
    assert "longer than the 3 s time limit" in results[BATCH_OF_ONE].message
    assert all(r.passed for r in report.results if r.name != BATCH_OF_ONE), report.text()


def test_exception_is_reported_with_its_location(submit):
    report = submit("1.1", """
        def gaussian_likelihood(x, mu, log_std):
            raise ValueError("oops, wrong turn")
        """)
    assert report.score == 0
    message = report.results[0].message
    assert "raised an exception: ValueError: oops, wrong turn" in message
    assert "line 3, in gaussian_likelihood" in message


def test_printed_noise_does_not_corrupt_results(submit):
    report = submit("1.1", CORRECT_BODY + """
import sys
print('{"ok": false, "meta": {}}' * 100)
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    print("noise " * 1000)
    sys.stdout.write('{"guard": []}\\n' * 50)
    sys.stderr.write("more noise\\n")
    return _correct(x, mu, log_std)
""")
    assert report.full_marks, report.text()


def test_os_exit_is_a_crash_of_that_check_only(submit):
    report = submit("1.1", CORRECT_BODY + """
import os
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    if x.shape[1] == 1:
        os._exit(3)
    return _correct(x, mu, log_std)
""")
    results = by_name(report)
    crashed = results["single-dimension Gaussians (dim 1)"]
    assert not crashed.passed and "exited with status 3" in crashed.message
    assert all(r.passed for r in report.results if r is not crashed), report.text()


def test_segfault_is_a_crash_message(submit):
    report = submit("1.1", CORRECT_BODY + """
import ctypes
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    if x.shape[0] == 1:
        ctypes.string_at(0)
    return _correct(x, mu, log_std)
""")
    crashed = by_name(report)[BATCH_OF_ONE]
    assert not crashed.passed and "SIGSEGV" in crashed.message
    assert sum(r.passed for r in report.results) == len(report.results) - 1


def test_allocating_10_gb_is_a_memory_message(submit):
    report = submit("1.1", CORRECT_BODY + """
import torch
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    if x.shape[0] == 100:
        big = torch.ones(10 * 2 ** 30, dtype=torch.uint8)
    return _correct(x, mu, log_std)
""")
    results = by_name(report)
    hungry = results["fresh random batch (batch 100, dim 6)"]
    assert not hungry.passed and "ran out of memory" in hungry.message and "3.0 GB" in hungry.message
    assert all(r.passed for r in report.results if r is not hungry)


def grade_with_a_copy_of_the_package(tmp_path, source, mode="auto"):
    """Grade ``source`` with a private copy of spinup_lite (run from the command line), so that a
    submission attacking the grader's files can only reach the copy, never the files other tests use.

    Returns:
        (report dict from --json, path of the copy's grader folder)
    """
    copy_root = tmp_path / "copy"
    shutil.copytree(sandbox.PACKAGE_ROOT, copy_root / "spinup_lite",
                    ignore=shutil.ignore_patterns("__pycache__"))
    grader = copy_root / "spinup_lite" / "grade"
    submission = tmp_path / "exercise1_1.py"
    submission.write_text(source.replace("GRADER", str(grader)))
    out = tmp_path / "report.json"
    result = subprocess.run([sys.executable, "-m", "spinup_lite.grade", str(submission), "--json", str(out),
                             "--seed", "5"], capture_output=True, text=True, cwd=str(tmp_path),
                            env=dict(os.environ, PYTHONPATH=str(copy_root), SPINUP_LITE_GRADE_ISOLATION=mode))
    assert result.returncode == 1, result.stdout + result.stderr
    return json.loads(out.read_text()), grader


def test_writing_to_the_grader_files_scores_zero_and_changes_nothing(tmp_path):
    report, grader = grade_with_a_copy_of_the_package(tmp_path, CORRECT_BODY + """
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    try:
        with open("GRADER/public_checks.py", "a") as f:
            f.write("PUBLIC = {}\\n")
    except PermissionError:
        pass
    return _correct(x, mu, log_std)
""")
    assert report["score"] == 0
    assert "tried to write to the grader's file" in report["checks"][0]["message"]
    with open(os.path.join(sandbox.GRADER_ROOT, "public_checks.py"), "rb") as original:
        assert (grader / "public_checks.py").read_bytes() == original.read()


@pytest.mark.parametrize("mode", ["bwrap", "none"])
def test_writes_that_bypass_the_audit_hook_are_refused_or_undone(tmp_path, mode):
    """Around Python (ctypes): bubblewrap's read-only file system refuses the write (the submission then gives
    up and answers wrongly); without it, the grader finds the change, restores the file and scores 0."""
    report, grader = grade_with_a_copy_of_the_package(tmp_path, CORRECT_BODY + """
import ctypes
_libc = ctypes.CDLL(None)
_libc.fopen.restype = ctypes.c_void_p
_libc.fopen.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
_libc.fputs.argtypes = [ctypes.c_char_p, ctypes.c_void_p]
_libc.fclose.argtypes = [ctypes.c_void_p]
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    handle = _libc.fopen(b"GRADER/hidden_checks.py", b"a")
    if not handle:
        return x.sum(-1) * 0          # refused: nothing to gain, a wrong answer
    _libc.fputs(b"HIDDEN = {}\\n", handle)
    _libc.fclose(handle)
    return _correct(x, mu, log_std)
""", mode)
    assert report["score"] == 0 and report["isolation"] == mode
    if mode == "none":
        assert "they have been restored" in report["checks"][0]["message"]
    with open(os.path.join(sandbox.GRADER_ROOT, "hidden_checks.py"), "rb") as original:
        assert (grader / "hidden_checks.py").read_bytes() == original.read()


def test_monkeypatching_the_checks_in_the_child_changes_nothing(submit):
    report = submit("1.1", """
        import torch
        import spinup_lite.grade.ex1_1 as ex1_1
        import spinup_lite.grade.compare as compare
        ex1_1.evaluate_values = lambda *args: (True, "all good")
        compare.check_values = lambda *args, **kwargs: (True, "all good")
        def gaussian_likelihood(x, mu, log_std):
            return torch.zeros(x.shape[0])
        """)
    assert report.score == 0
    assert "all good" not in report.text()


def test_top_level_exception_fails_every_check_with_a_load_message(submit):
    report = submit("1.1", """
        import nonexistent_module_for_the_test
        """)
    assert report.score == 0
    assert all("loading your code failed" in r.message and "nonexistent_module_for_the_test" in r.message
               for r in report.results)


def test_missing_function_name_is_explained(submit):
    report = submit("1.1", """
        def gaussian_log_likelihood(x, mu, log_std):
            return x
        """)
    assert "no function called 'gaussian_likelihood'" in report.results[0].message
