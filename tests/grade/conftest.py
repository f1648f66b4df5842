"""Helpers for the grader's tests: write a submission file and grade it with short limits."""
import json
import os
import sys
import tempfile
import textwrap

import pytest


@pytest.fixture
def submit(tmp_path):
    """``submit(exercise, source, **grade_kwargs) -> Report``: grade ``source`` written to a fresh file."""
    from spinup_lite.grade import grade_file

    counter = [0]

    def _submit(exercise, source, **kwargs):
        counter[0] += 1
        path = tmp_path / ("exercise%s_attempt%d.py" % (exercise.replace(".", "_"), counter[0]))
        path.write_text(textwrap.dedent(source))
        kwargs.setdefault("seed", 1234)
        return grade_file(str(path), **kwargs)

    return _submit


@pytest.fixture
def submit_checks(submit, monkeypatch):
    """``submit``, with the checks run in this process instead of in the sandbox's child process.

    For the tests of what the checks say about plausible wrong answers, where the child is not what the test
    is about. The grading is otherwise the real one: the job folder, the cases written to files, the runner's
    own ``load_and_report`` and ``run_check`` (each check in its work folder, its inputs read from the cases
    files and its outputs written as the child writes them), and the sandbox's reading of the results into
    the report. Left out is the child itself, a fresh interpreter that imports torch (about 2 s of CPU per
    grading), with its fork per check, limits and guards; those have tests of their own (test_sandbox.py,
    test_isolation.py). So this is not for submissions that misbehave: nothing here limits or undoes what
    they do."""
    from spinup_lite.grade import runner, sandbox

    def run_child_here(isolation, job_dir, indices, time_limits, startup_time_limit, log_path, cases_folder,
                       make_cases):
        if not cases_folder.ready:
            cases_folder.write(make_cases())
        with open(os.path.join(job_dir, "job.json")) as f:
            job = json.load(f)
        guard = runner.WriteGuard([job_dir], job["package_root"])   # never installed: it records nothing
        start = os.getcwd()
        submission_path = runner.submission_path_of(job)
        try:
            namespace = runner.load_and_report(job_dir, job, guard)
            for index in indices if namespace is not None else ():
                runner.run_check(job_dir, job, index, namespace, guard, submission_path)
        finally:
            os.chdir(start)   # run_check works in the check's folder
        return 0, None, False

    # What run_check and load_submission change in this process, put back after the test.
    monkeypatch.setenv("TMPDIR", os.environ.get("TMPDIR", tempfile.gettempdir()))
    monkeypatch.setattr(tempfile, "tempdir", tempfile.tempdir)
    monkeypatch.setitem(sys.modules, "submission", None)
    monkeypatch.setattr(sandbox, "_run_child", run_child_here)
    monkeypatch.setenv("SPINUP_LITE_GRADE_ISOLATION", "none")   # nothing to isolate: no bubblewrap probe
    return submit
