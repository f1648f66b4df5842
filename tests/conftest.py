"""Test-wide settings: quiet, single-threaded torch so that tests do not fight over the two CI cores."""
import os

import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")
torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _no_launch_wait(monkeypatch):
    """Grids launch at once in tests (the real default waits a few seconds so a user can cancel)."""
    import spinup_lite.user_config as user_config

    monkeypatch.setattr(user_config, "WAIT_BEFORE_LAUNCH", 0)
    monkeypatch.setenv("SPINUP_LITE_WAIT", "0")
