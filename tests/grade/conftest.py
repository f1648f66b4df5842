"""Helpers for the grader's tests: write a submission file and grade it with short limits."""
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

