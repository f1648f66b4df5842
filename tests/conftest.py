"""Test-wide settings: quiet, single-threaded torch so that tests do not fight over the two CI cores, and the
slowest modules first (see :func:`slowest_modules_first`)."""
import importlib.util
import os
from pathlib import Path

import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")
torch.set_num_threads(1)

# Seconds per test module in a quiet run, slowest first: ``python scripts/record_durations.py LOG >
# tests/durations.txt``, where LOG is the output of ``pytest tests --durations=0`` (scripts/test.sh's command).
DURATIONS_FILE = Path(__file__).with_name("durations.txt")
# The reader of that file lives beside the script that writes it (a script, so imported from its path).
_spec = importlib.util.spec_from_file_location("record_durations",
                                               Path(__file__).resolve().parents[1] / "scripts" / "record_durations.py")
record_durations = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(record_durations)
read_module_seconds = record_durations.read_seconds   # {module path: seconds}; {} without the file


@pytest.fixture(autouse=True)
def _no_launch_wait(monkeypatch):
    """Grids launch at once in tests (the real default waits a few seconds so a user can cancel)."""
    import spinup_lite.user_config as user_config

    monkeypatch.setattr(user_config, "WAIT_BEFORE_LAUNCH", 0)
    monkeypatch.setenv("SPINUP_LITE_WAIT", "0")


def slowest_modules_first(nodeids, module_seconds):
    """``nodeids`` reordered: modules by their recorded seconds, slowest first (unknown ones last, in collection
    order); each module's tests stay together and in their order, so module-scoped fixtures are made once.

    Why: ``--dist worksteal`` hands each worker one half of this list and lets an idle worker take the tail of
    the other's queue. With the long modules at the head, the tail is made of short tests, and the two workers
    finish within seconds of each other instead of one waiting while the other runs a 30-second test."""
    first_seen = {}
    for nodeid in nodeids:
        first_seen.setdefault(nodeid.split("::")[0], len(first_seen))
    return sorted(nodeids, key=lambda nodeid: (-module_seconds.get(nodeid.split("::")[0], -1.0),
                                               first_seen[nodeid.split("::")[0]]))


def pytest_collection_modifyitems(config, items):
    module_seconds = read_module_seconds(DURATIONS_FILE)
    if not module_seconds:
        return
    position = {item.nodeid: index for index, item in enumerate(items)}
    order = slowest_modules_first([item.nodeid for item in items], module_seconds)
    items[:] = [items[position[nodeid]] for nodeid in order]
