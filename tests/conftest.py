"""Test-wide settings: quiet, single-threaded torch so that tests do not fight over the two CI cores, and the
slowest modules first (see :func:`slowest_modules_first`)."""
import os
from pathlib import Path

import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")
torch.set_num_threads(1)

# Seconds per test module in a quiet run, slowest first: ``python scripts/record_durations.py LOG >
# tests/durations.txt``, where LOG is the output of ``pytest tests --durations=0`` (scripts/test.sh's command).
DURATIONS_FILE = Path(__file__).with_name("durations.txt")


@pytest.fixture(autouse=True)
def _no_launch_wait(monkeypatch):
    """Grids launch at once in tests (the real default waits a few seconds so a user can cancel)."""
    import spinup_lite.user_config as user_config

    monkeypatch.setattr(user_config, "WAIT_BEFORE_LAUNCH", 0)
    monkeypatch.setenv("SPINUP_LITE_WAIT", "0")


def read_module_seconds(path):
    """``{module path: seconds}`` from lines ``SECONDS MODULE`` (``#`` starts a comment); {} without the file."""
    seconds = {}
    if not Path(path).is_file():
        return seconds
    for number, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            value, module = line.split()
            seconds[module] = float(value)
        except ValueError:
            raise ValueError("%s line %d: expected 'SECONDS MODULE', got %r" % (Path(path).name, number, line))
    return seconds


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
