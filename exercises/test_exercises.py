"""The course's exercises as a student meets them, graded by the real grader: every reference solution gets
full marks (exercise 1.2 with its real training criterion: 20 epochs of PPO on InvertedPendulum-v5), every
untouched template scores 0 with the "not implemented yet" message on each check.

These run in the same pytest session as the chapter notebooks (scripts/test.sh), so one command reports
both the pages and the exercises:

    python -m pytest --nbval-lax notebooks exercises
"""
import os

import pytest

from spinup_lite.grade import grade_file

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAX_SCORE = {"1.1": 10, "1.2": 13, "1.3": 16, "3.1": 9}


def path_of(folder, exercise):
    problem_set = exercise.split(".")[0]
    return os.path.join(REPO_ROOT, folder, "problem_set_" + problem_set, "exercise%s.py" % exercise.replace(".", "_"))


@pytest.mark.parametrize("exercise", sorted(MAX_SCORE))
def test_reference_solution_gets_full_marks(exercise):
    report = grade_file(path_of("solutions", exercise), seed=0)
    assert report.full_marks, report.text()
    assert report.score == report.max_score == MAX_SCORE[exercise], report.text()
    if exercise in ("1.1", "3.1"):  # public checks a student sees, and hidden ones that catch a hard-coded answer
        assert any(r.hidden for r in report.results) and any(not r.hidden for r in report.results)


@pytest.mark.parametrize("exercise", sorted(MAX_SCORE))
def test_untouched_template_gets_zero_with_not_implemented_message(exercise):
    # 1.2's training check needs a policy to train; the template has none, so its quick checks say it all.
    report = grade_file(path_of("exercises", exercise), seed=0, skip_training=exercise == "1.2")
    assert report.score == 0
    assert report.results and all("not implemented yet" in r.message for r in report.results), report.text()
