"""A test of the tests: every learning test fails when its algorithm cannot learn.

A learning test (``@pytest.mark.learning``) trains for a short, fixed-seed budget and asserts that the return
rose. Such a test is only worth its CI time if that budget is too small for luck: here each one runs again
with every parameter update switched off (no backward pass, ``Optimizer.step`` of Adam and of the off-policy
``FusedAdam`` does nothing, and TRPO's policy step, which sets the parameters itself, leaves them as they
were; the off-policy algorithms' schedules, ``off_policy.updates_due`` and DQN's ``gradient_steps_due``, call
for no update at all, so that their disabled runs do not spend most of their time computing losses whose
gradients nobody applies), and it must fail with an ``AssertionError``. A learning test that passed anyway
would prove nothing about learning.
"""
from __future__ import annotations

import importlib
import inspect
import sys

import pytest
import torch

from spinup_lite.algos import off_policy
from spinup_lite.algos.dqn import dqn as dqn_module
from spinup_lite.algos.trpo import trpo as trpo_module

# Every learning test of the suite, as (module, function, parameters). A new one must be listed here (the
# last test below fails otherwise).
LEARNING_TESTS = [
    ("tests.algos.test_vpg", "test_vpg_learns_cartpole", {}),
    ("tests.algos.test_trpo", "test_trpo_learns_cartpole", {}),
    ("tests.algos.test_ppo", "test_ppo_learns_cartpole", {}),
    ("tests.algos.test_ppo", "test_ppo_learns_inverted_pendulum", {}),
    ("tests.algos.test_ddpg", "test_ddpg_learns_pendulum", {}),
    ("tests.algos.test_td3", "test_td3_learns_pendulum", {}),
    ("tests.algos.test_sac", "test_sac_learns_pendulum_with_automatic_alpha", {}),
    ("tests.algos.test_dqn", "test_dqn_learns_cartpole", {}),
    ("tests.algos.test_dqn", "test_double_dueling_n_step_dqn_learns_cartpole", {}),
    ("tests.examples.test_pg_math", "test_learns_cartpole", {"program": "simple_pg"}),
    ("tests.examples.test_pg_math", "test_learns_cartpole", {"program": "rtg_pg"}),
]


def no_update(self, closure=None):
    """An optimizer step that changes nothing."""
    return None


@pytest.fixture
def updates_disabled(monkeypatch):
    # No backward pass either: no gradient to apply, and the disabled run costs less than the real one.
    monkeypatch.setattr(torch.Tensor, "backward", lambda self, *args, **kwargs: None)
    monkeypatch.setattr(torch.optim.Adam, "step", no_update)
    monkeypatch.setattr(off_policy.FusedAdam, "step", no_update)
    monkeypatch.setattr(trpo_module, "set_flat_params", lambda params, flat: None)
    # The off-policy schedules call for no update (the patches above would make any update a no-op anyway).
    monkeypatch.setattr(off_policy, "updates_due", lambda episode_over, pending, update_every: 0)
    monkeypatch.setattr(dqn_module, "gradient_steps_due", lambda t, learning_starts, train_every, steps: 0)


def load(module_name, function_name, parameters):
    module = importlib.import_module(module_name)
    function = getattr(module, function_name)
    arguments = {}
    for name, value in parameters.items():
        arguments[name] = getattr(module, value) if isinstance(value, str) else value
    return function, arguments


@pytest.mark.parametrize("module_name, function_name, parameters", LEARNING_TESTS,
                         ids=["%s[%s]" % (f, ",".join(p.values())) if p else f for _, f, p in LEARNING_TESTS])
def test_learning_test_fails_when_nothing_is_learned(module_name, function_name, parameters, tmp_path,
                                                     updates_disabled):
    function, arguments = load(module_name, function_name, parameters)
    if "tmp_path" in inspect.signature(function).parameters:
        arguments["tmp_path"] = tmp_path
    with pytest.raises(AssertionError):
        function(**arguments)


def test_every_learning_test_is_listed():
    """Each function marked ``learning`` in the test modules above (and in any other test module of the
    packages they belong to) appears in LEARNING_TESTS."""
    import pathlib

    listed = {(m, f) for m, f, _ in LEARNING_TESTS}
    found = set()
    tests_root = pathlib.Path(__file__).resolve().parent
    for path in sorted(tests_root.rglob("test_*.py")):
        if path.name == pathlib.Path(__file__).name or "learning" not in path.read_text(encoding="utf-8"):
            continue
        module_name = ".".join(("tests",) + path.relative_to(tests_root).with_suffix("").parts)
        # As pytest imports a test module: its folder on sys.path, for the modules that import a neighbour
        # (test_glossary imports test_page_rules); without it this test failed when run on its own.
        if str(path.parent) not in sys.path:
            sys.path.insert(0, str(path.parent))
        module = importlib.import_module(module_name)
        for name, function in vars(module).items():
            marks = getattr(function, "pytestmark", [])
            if name.startswith("test_") and any(mark.name == "learning" for mark in marks):
                found.add((module_name, name))
    assert found, "no learning tests found"
    assert found == listed, "learning tests not listed in LEARNING_TESTS (or listed but gone): %s" % (
        sorted(found ^ listed))
