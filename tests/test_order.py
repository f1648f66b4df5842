"""The order in which pytest runs the suite (tests/conftest.py): the slowest modules first, each module's tests
together and in their own order, so that two xdist workers end at about the same time."""
import pytest

from tests.conftest import read_module_seconds, record_durations, slowest_modules_first


def test_slowest_modules_first_keeps_each_module_together_and_in_order():
    nodeids = ["tests/a.py::test_1", "tests/b.py::test_1", "tests/a.py::test_2", "tests/c.py::test_1",
               "tests/b.py::test_2"]
    seconds = {"tests/b.py": 40.0, "tests/a.py": 3.0}          # c.py is new: unknown, so last
    assert slowest_modules_first(nodeids, seconds) == [
        "tests/b.py::test_1", "tests/b.py::test_2", "tests/a.py::test_1", "tests/a.py::test_2", "tests/c.py::test_1"]
    # Nothing recorded: the modules in the order their first test was collected.
    assert slowest_modules_first(nodeids, {}) == [
        "tests/a.py::test_1", "tests/a.py::test_2", "tests/b.py::test_1", "tests/b.py::test_2", "tests/c.py::test_1"]


def test_the_recorded_seconds_name_modules_of_this_suite(tmp_path):
    import pathlib

    root = pathlib.Path(__file__).resolve().parent.parent
    seconds = read_module_seconds(root / "tests" / "durations.txt")
    assert seconds, "tests/durations.txt is empty (python scripts/record_durations.py LOG > tests/durations.txt)"
    missing = [module for module in seconds if not (root / module).is_file()]
    # A module that was renamed or removed keeps no stale line: regenerate the file (command above).
    assert not missing, missing
    (tmp_path / "bad.txt").write_text("tests/a.py\n")
    try:
        read_module_seconds(tmp_path / "bad.txt")
    except ValueError as err:
        assert "bad.txt line 1" in str(err)
    else:
        raise AssertionError("a line without seconds was accepted")


def test_the_script_sums_setup_call_and_teardown_per_module():
    log = ["============ slowest durations ============",
           "38.30s call     tests/book/test_exports.py::test_pdf_and_epubs_of_a_small_book",
           "1.50s setup    tests/book/test_exports.py::test_pdf_and_epubs_of_a_small_book",
           "2.25s call     tests/algos/test_dqn.py::test_dqn_learns_cartpole[x-y]",
           "0.10s teardown tests/algos/test_dqn.py::test_linear_epsilon_schedule",
           "(12 durations < 0.005s hidden.)"]
    assert record_durations.module_seconds(log) == pytest.approx({"tests/book/test_exports.py": 39.8,
                                                                  "tests/algos/test_dqn.py": 2.35})


def test_the_notebook_phase_starts_the_exercises_then_english_pages_then_chinese_ones_slowest_first():
    from nbval_cache import start_order   # scripts/book is on sys.path: the repository's conftest.py puts it there

    items = {"exercises": (False, "", 0.0, False), "en/short": (True, "en", 5.0, False),
             "en/long": (True, "en", 70.0, False), "en/new": (True, "en", 0.0, False),
             "en/new_trains": (True, "en", 0.0, True), "zh/long": (True, "zh", 60.0, False),
             "zh/short": (True, "zh", 2.0, True)}
    assert sorted(items, key=lambda name: start_order(*items[name])) == [
        "exercises", "en/long", "en/short", "en/new_trains", "en/new", "zh/long", "zh/short"]


def test_the_recorded_notebook_seconds_name_notebooks_of_this_course():
    import pathlib

    root = pathlib.Path(__file__).resolve().parent.parent
    seconds = record_durations.read_seconds(root / "scripts" / "book" / "notebook_durations.txt")
    assert len(seconds) > 40, "regenerate it: python scripts/record_durations.py --notebooks LOG > ..."
    missing = [notebook for notebook in seconds if not (root / notebook).is_file()]
    assert not missing, missing   # a renamed or removed page keeps no stale line


def test_the_script_reads_the_notebook_phase_summary():
    log = ["================================== notebooks ===================================",
           "  73.6 s  notebooks/en/rl_intro3.ipynb  (slowest: Cell 5, 50.2 s)",
           "   0.9 s  notebooks/zh/algorithms.ipynb  (slowest: Cell 0, 0.3 s)",
           " 782.8 s  in all, 56 notebook(s) executed",
           "40.41s call     exercises/test_exercises.py::test_reference_solution_gets_full_marks[1.2]"]
    assert record_durations.notebook_seconds(log) == {"notebooks/en/rl_intro3.ipynb": 73.6,
                                                                 "notebooks/zh/algorithms.ipynb": 0.9}
