"""The small pieces the check definitions are made of: :class:`Check`, :class:`Exercise`, :func:`later`."""
import importlib
from dataclasses import dataclass, field
from typing import Callable


def later(module, name):
    """``spinup_lite.grade.<module>.<name>``, imported when it is first called.

    The exercise modules import torch, which takes seconds. Naming their functions this way lets the grader
    start the sandboxed process before its own process imports torch (the two imports then run side by
    side), and lets a wrong file name or exercise id be reported before anything heavy is imported.
    """
    def call(*args, **kwargs):
        return getattr(importlib.import_module("spinup_lite.grade." + module), name)(*args, **kwargs)
    call.__name__ = call.__qualname__ = "%s.%s" % (module, name)
    return call


class Later:
    """An exercise module whose functions are imported when first called: ``Later("ex1_1").make_case`` is
    ``later("ex1_1", "make_case")``."""

    def __init__(self, module):
        self.module = module

    def __getattr__(self, name):
        return later(self.module, name)


@dataclass
class Check:
    """One graded check.

    Attributes:
        name (str): what it tests, shown in the report.
        points (int): what passing it is worth.
        probe (str): the function in ``spinup_lite.grade.probes.PROBES`` that calls the submission.
        make_case (callable): ``make_case(rng) -> dict`` of inputs (numpy arrays and JSON-able options),
            run in the grader. Public checks ignore ``rng`` and use a fixed seed; hidden ones draw from it.
        evaluate (callable): ``evaluate(case, meta, arrays) -> (passed, message)``, run in the grader on
            what the probe sent back.
        hidden (bool): a hidden check (not shown in the exercise files; fresh random inputs every run).
        time_limit (float): seconds the submission may take for this check.
        training (bool): a long training run (can be left out with ``skip_training``).
    """
    name: str
    points: int
    probe: str
    make_case: Callable
    evaluate: Callable
    hidden: bool = False
    time_limit: float = 30.0
    training: bool = False


@dataclass
class Exercise:
    """An exercise the grader knows: its id (``"1.1"``), title, the names a submission must define, checks."""
    id: str
    title: str
    names: tuple
    checks: list = field(default_factory=list)

    @property
    def module(self):
        """The module with its inputs, reference and evaluation: ``"ex1_1"`` for exercise 1.1."""
        return "ex" + self.id.replace(".", "_")
