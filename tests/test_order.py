"""The order in which pytest runs the suite (tests/conftest.py): the slowest modules first, each module's tests
together and in their own order, so that two xdist workers end at about the same time."""
import pytest

from tests.conftest import read_module_seconds, slowest_modules_first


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
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).resolve().parent.parent / "scripts" / "record_durations.py"
    spec = importlib.util.spec_from_file_location("record_durations", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    log = ["============ slowest durations ============",
           "38.30s call     tests/book/test_exports.py::test_pdf_and_epubs_of_a_small_book",
           "1.50s setup    tests/book/test_exports.py::test_pdf_and_epubs_of_a_small_book",
           "2.25s call     tests/algos/test_dqn.py::test_dqn_learns_cartpole[x-y]",
           "0.10s teardown tests/algos/test_dqn.py::test_linear_epsilon_schedule",
           "(12 durations < 0.005s hidden.)"]
    assert script.module_seconds(log) == pytest.approx({"tests/book/test_exports.py": 39.8,
                                                        "tests/algos/test_dqn.py": 2.35})
