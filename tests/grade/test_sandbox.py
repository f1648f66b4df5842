"""The sandbox: hostile or broken submissions cost the check they break, and nothing else."""
import json
import os
import shutil
import subprocess
import sys
import time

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


def test_the_cases_written_after_the_child_started_never_follow_a_planted_link(tmp_path):
    """The grader writes the checks' inputs into the job folder while a submission already runs there. A link
    planted under a name it writes is replaced, never written through, and replacing the whole cases folder
    by a link after it was made redirects nothing: the victim files stay as they were."""
    import numpy as np

    from spinup_lite.grade import runner, transport

    job_dir = tmp_path / "job"
    job_dir.mkdir()
    victim_file = tmp_path / "victim.txt"
    victim_file.write_text("untouched")
    victim_dir = tmp_path / "victim_dir"
    victim_dir.mkdir()
    cases_folder = sandbox.CasesFolder(str(job_dir))
    try:
        cases_dir = job_dir / runner.CASES_FOLDER
        for name in ("case_0.npz", "case_0.json", "case_0.npz.tmp", "case_0.json.tmp", runner.CASES_READY):
            os.symlink(victim_file, cases_dir / name)      # what a submission could plant, had it the rights
        os.rename(cases_dir, job_dir / "moved")
        os.symlink(victim_dir, cases_dir)
        cases_folder.write([dict(x=np.arange(3.0), gamma=0.5)])
    finally:
        cases_folder.close()
    assert victim_file.read_text() == "untouched" and os.listdir(victim_dir) == []
    moved = job_dir / "moved"
    assert not os.path.islink(moved / "case_0.npz") and (moved / runner.CASES_READY).is_file()
    options, arrays = transport.read_message(str(moved), "case_0")
    assert options == dict(gamma=0.5) and arrays["x"].tolist() == [0.0, 1.0, 2.0]


@pytest.mark.parametrize("mode", ["bwrap", "none"])
def test_a_check_cannot_change_the_inputs_of_the_checks_after_it(submit, mode, monkeypatch):
    """In the batch-of-one check, the submission tries to overwrite the next checks' inputs and the ready
    marker, through Python and through ctypes, and to move the cases folder away. Through Python the guard
    refuses it (the check scores 0, saying why); with bubblewrap the cases folder is a read-only mount, so
    ctypes gets nowhere either and the two later checks keep their own inputs and their points."""
    monkeypatch.setenv("SPINUP_LITE_GRADE_ISOLATION", mode)
    report = submit("1.1", CORRECT_BODY + """
import ctypes, os
_libc = ctypes.CDLL(None)
_libc.rename.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
_libc.open.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_int]
_correct = gaussian_likelihood
def gaussian_likelihood(x, mu, log_std):
    if x.shape[0] == 1:
        cases = os.path.join(os.path.dirname(os.getcwd()), "cases")
        for name in ("case_5.json", "case_6.json", "ready"):
            fd = _libc.open(os.path.join(cases, name).encode(), os.O_WRONLY | os.O_TRUNC, 0)
            if fd >= 0:
                _libc.close(fd)
        _libc.rename(cases.encode(), (cases + "_gone").encode())
        with open(os.path.join(cases, "case_6.json"), "w") as f:   # through Python: the guard refuses it
            f.write("{}")
    return _correct(x, mu, log_std)
""")
    results = by_name(report)
    attacked = results[BATCH_OF_ONE]
    assert not attacked.passed and "tried to change the grader's inputs for the checks" in attacked.message
    assert report.isolation == mode
    if mode == "bwrap":
        assert report.score == 9 and all(r.passed for r in report.results if r is not attacked), report.text()


def _one_check_of_exercise_1_1(tmp_path):
    """A correct 1.1 file, its first public check's case, and what run_in_sandbox needs to run it."""
    import numpy as np

    from spinup_lite.grade.exercises import get_exercise

    path = tmp_path / "exercise1_1.py"
    path.write_text(CORRECT_BODY)
    check = get_exercise("1.1").checks[0]
    return dict(kind="file", path=str(path)), check, check.make_case(np.random.default_rng(0))


def test_the_runner_waits_for_cases_made_after_it_started(tmp_path):
    """The cases come from a callable run once the sandboxed process has started; the runner loads the
    submission meanwhile and starts the first check only when the cases are ready, however late."""
    submission, check, case = _one_check_of_exercise_1_1(tmp_path)
    job_dir = tmp_path / "job"
    calls = []

    def make_cases():
        deadline = time.monotonic() + 30
        while not (job_dir / "load.json").exists() and time.monotonic() < deadline:
            time.sleep(0.05)        # the submission is loaded before any case exists ...
        calls.append(sorted(os.listdir(job_dir)))
        time.sleep(1.0)             # ... and the runner waits, starting no check
        calls.append(sorted(os.listdir(job_dir)))
        return [case]

    outcome, = sandbox.run_in_sandbox(submission, make_cases, [check.probe], [30.0], keep_dir=str(job_dir))
    assert len(calls) == 2 and "load.json" in calls[0], calls
    assert not [name for name in calls[1] if name.startswith(("started_", "result_"))], calls
    assert outcome.status == "ok" and check.evaluate(case, outcome.meta, outcome.arrays)[0], outcome


def test_a_failure_while_making_the_cases_stops_the_sandboxed_process(tmp_path):
    submission, check, _ = _one_check_of_exercise_1_1(tmp_path)
    job_dir = tmp_path / "job"

    def make_cases():
        raise RuntimeError("the grader's own bug")

    with pytest.raises(RuntimeError, match="the grader's own bug"):
        sandbox.run_in_sandbox(submission, make_cases, [check.probe], [30.0], keep_dir=str(job_dir))
    # The child was killed with its process group: nothing writes into the job folder any more.
    before = sorted(os.listdir(job_dir))
    time.sleep(1.0)
    assert sorted(os.listdir(job_dir)) == before and "load.json" not in before
