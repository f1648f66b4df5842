"""The autograder for the course's exercises.

From a terminal::

    python -m spinup_lite.grade exercises/problem_set_1/exercise1_1.py [--json report.json]

From a notebook::

    from spinup_lite.grade import check
    check("1.1", gaussian_likelihood)

Both run every check of the exercise on the submission in a separate, limited process, isolated from the rest
of the machine where bubblewrap is available (see :mod:`spinup_lite.grade.isolation` and
:mod:`spinup_lite.grade.sandbox`), compare what came back with the reference here, in the grader's process,
and report per check: pass or fail, points, and what was expected versus what came back.
"""
import os
import sys


def _protect_imports():
    """Started as ``python -m spinup_lite.grade``: import nothing from the folder the grader was started in.

    ``python -m`` puts the current folder first on ``sys.path``, so a ``numpy.py`` (or ``json.py``) left there
    would be imported instead of the real one, by the grader itself. This runs while ``spinup_lite.grade`` is
    imported by ``-m`` (``sys.argv[0]`` is then ``"-m"``), before the grader imports anything but ``os`` and
    ``sys`` (already loaded by Python itself): it drops that folder from the path and moves any other folder
    that is not the standard library's or site-packages' (``PYTHONPATH``) behind those. ``spinup_lite`` itself
    is already imported by then. The console script ``spinup-lite-grade`` has no such folder on its path.
    """
    start = os.path.realpath(os.getcwd())
    prefixes = {os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix)}

    def standard(path):
        real = os.path.realpath(path)
        return any(real == p or real.startswith(p + os.sep) for p in prefixes)

    kept = [p for p in sys.path if p and os.path.realpath(p) != start]
    sys.path[:] = [p for p in kept if standard(p)] + [p for p in kept if not standard(p)]


if sys.argv[:1] == ["-m"]:
    _protect_imports()

import importlib  # noqa: E402 -- after _protect_imports on purpose
import secrets  # noqa: E402
import threading  # noqa: E402

# Only light modules here: a usage error (a wrong file name, an unknown exercise, an empty file) is found and
# reported before numpy, the sandbox's modules or torch are imported (see grade() and base.later).
from spinup_lite.grade.exercises import EXERCISES, get_exercise, identify  # noqa: E402
from spinup_lite.grade.report import CheckResult, Report  # noqa: E402

__all__ = ["check", "grade", "grade_file", "Report", "CheckResult", "EXERCISES"]

DEFAULT_MEMORY_LIMIT_GB = 3.0


def grade(exercise_id, submission, *, seed=None, skip_training=False, time_limit=None,
          memory_limit_gb=DEFAULT_MEMORY_LIMIT_GB, startup_time_limit=120.0, label=None):
    """Grade a submission and return the :class:`Report`.

    Args:
        exercise_id (str): ``"1.1"``, ``"1.2"`` or ``"1.3"``.
        submission (dict): ``{"kind": "file", "path": ...}`` or ``{"kind": "objects", "objects": {...}}``.
        seed (int or None): seed of the hidden checks' inputs; None draws a fresh one (printed in the report).
        skip_training (bool): leave out long training checks (exercise 1.2); the report says so.
        time_limit (float or None): override every check's time limit, in seconds.
        memory_limit_gb (float): address-space limit of the sandbox process.
        startup_time_limit (float): seconds allowed to import torch and load the submission.
        label (str or None): how the submission is named in the report.
    """
    exercise = get_exercise(exercise_id)
    import numpy as np

    from spinup_lite.grade import isolation as isolation_module
    from spinup_lite.grade.sandbox import PACKAGE_ROOT, run_in_sandbox

    # The cases and the reference answers need torch in this process too (the exercise's module imports it):
    # import it on the other core while this thread checks the sandbox and starts the sandboxed process, which
    # imports its own; the cases are made once that process runs (run_in_sandbox), not before it starts.
    # (What this thread needs is imported above, so the two threads never import the same module at once.)
    threading.Thread(target=importlib.import_module, args=("spinup_lite.grade." + exercise.module,),
                     daemon=True).start()

    seed = secrets.randbelow(2 ** 31) if seed is None else int(seed)
    rng = np.random.default_rng(seed)
    report = Report(exercise.id, exercise.title, label or submission.get("path", "<notebook objects>"), seed)
    checks = []
    for check in exercise.checks:
        if check.training and skip_training:
            report.notes.append("the training check %r (%d points) was skipped" % (check.name, check.points))
            report.skipped_points += check.points
        else:
            checks.append(check)
    cases = []

    def make_cases():
        cases.extend(check.make_case(rng) for check in checks)
        return cases

    isolation = isolation_module.choose(PACKAGE_ROOT)
    report.isolation = isolation.mechanism
    if isolation.notice():
        print(isolation.notice(), file=sys.stderr)
    outcomes = run_in_sandbox(submission, make_cases, [c.probe for c in checks],
                              [time_limit or c.time_limit for c in checks], memory_limit_gb=memory_limit_gb,
                              startup_time_limit=startup_time_limit, isolation=isolation)
    for check, case, outcome in zip(checks, cases, outcomes):
        if outcome.status == "ok":
            try:
                passed, message = check.evaluate(case, outcome.meta, outcome.arrays)
            except Exception as exc:  # a malformed reply must not stop the grader
                passed, message = False, "the grader could not read what your code returned (%s: %s)" % (
                    type(exc).__name__, exc)
        else:
            passed, message = False, outcome.message
        report.results.append(CheckResult(check.name, check.hidden, bool(passed),
                                          check.points if passed else 0, check.points, message))
    return report


def grade_file(path, **kwargs):
    """Grade an exercise file; which exercise it is comes from its name or its ``EXERCISE = "..."`` line."""
    return grade(identify(path), dict(kind="file", path=os.path.abspath(path)), label=path, **kwargs)


def check(exercise_id, *objects, seed=None, skip_training=False, time_limit=None, quiet=False, **named):
    """Grade objects defined in a notebook (or any Python session), print the report and return it.

    The objects are sent to the sandbox with cloudpickle. Pass them in the order the exercise names them, or
    by name::

        check("1.1", gaussian_likelihood)
        check("1.2", ExerciseActorCritic, skip_training=True)
        check("1.3", compute_target, compute_loss_q, compute_loss_pi)

    Returns:
        Report
    """
    exercise = get_exercise(exercise_id)
    if len(objects) > len(exercise.names):
        from spinup_lite.utils.errors import UserError
        raise UserError("exercise %s takes %d objects (%s), got %d" % (exercise.id, len(exercise.names),
                                                                       ", ".join(exercise.names), len(objects)))
    namespace = dict(zip(exercise.names, objects))
    namespace.update(named)
    report = grade(exercise.id, dict(kind="objects", objects=namespace), seed=seed, skip_training=skip_training,
                   time_limit=time_limit, label="objects from this session: " + ", ".join(sorted(namespace)))
    if not quiet:
        print(report.text())
    return report
