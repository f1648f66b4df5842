"""The exercises the grader knows, and how it tells which exercise a file is."""
import os
import re

from spinup_lite.grade.base import Exercise
from spinup_lite.grade.hidden_checks import HIDDEN
from spinup_lite.grade.public_checks import PUBLIC
from spinup_lite.utils.errors import UserError

EXERCISES = {
    "1.1": Exercise("1.1", "Gaussian log-likelihood", ("gaussian_likelihood",)),
    "1.2": Exercise("1.2", "a diagonal Gaussian policy for PPO", ("ExerciseActorCritic",)),
    "1.3": Exercise("1.3", "TD3's target and losses", ("compute_target", "compute_loss_q", "compute_loss_pi")),
    "3.1": Exercise("3.1", "the Double DQN target", ("double_dqn_target",)),
}
for _id, _exercise in EXERCISES.items():
    _exercise.checks = PUBLIC[_id] + HIDDEN[_id]

UNGRADED = {
    "2.1": "exercise 2.1 is an experiment with no automatic checks: run exercises/problem_set_2/exercise2_1.py "
           "and compare the plots with the solution page",
    "2.2": "exercise 2.2 is an experiment with no automatic checks: run exercises/problem_set_2/exercise2_2.py "
           "and compare the plots with the solution page",
}

_MARKER = re.compile(r"""^EXERCISE\s*=\s*["'](\d+\.\d+)["']""", re.MULTILINE)
_FILE_NAME = re.compile(r"exercise(\d+)_(\d+)")


def get_exercise(exercise_id):
    """The :class:`Exercise` with this id, or a :class:`UserError` naming the ones that exist."""
    exercise_id = str(exercise_id).strip()
    if exercise_id in UNGRADED:
        raise UserError(UNGRADED[exercise_id])
    if exercise_id not in EXERCISES:
        raise UserError("there is no automatically graded exercise %r; choose one of %s"
                        % (exercise_id, ", ".join(sorted(EXERCISES))))
    return EXERCISES[exercise_id]


def identify(path):
    """The id of an exercise the grader knows in ``path``: its ``EXERCISE = "1.1"`` line, else its name
    (``exercise1_1*.py``). Only the file's text is read (nothing heavy is imported), so a usage error is
    reported at once.

    Raises:
        UserError: the file does not exist, is empty, says nothing about which exercise it is, or names an
            exercise the grader does not know.
    """
    if os.path.isdir(path):
        raise UserError("%s is a folder; give the path of your exercise file, e.g. "
                        "exercises/problem_set_1/exercise1_1.py" % path)
    if not os.path.isfile(path):
        raise UserError("no such file: %s; give the path of your exercise file, e.g. "
                        "exercises/problem_set_1/exercise1_1.py" % path)
    with open(path, encoding="utf-8", errors="replace") as f:
        text = f.read()
    marker = _MARKER.search(text)
    name = _FILE_NAME.search(os.path.basename(path))
    if marker:
        exercise_id = marker.group(1)
    elif name:
        exercise_id = "%s.%s" % name.groups()
    else:
        raise UserError("cannot tell which exercise %s is: name it like exercise1_1.py or add a line "
                        'EXERCISE = "1.1" to it' % path)
    exercise = get_exercise(exercise_id)
    if not text.strip():
        raise UserError("%s is empty; copy the template exercises/problem_set_%s/exercise%s.py, fill it in and "
                        "grade that copy" % (path, exercise.id.split(".")[0], exercise.id.replace(".", "_")))
    return exercise.id
