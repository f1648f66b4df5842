"""The two small data types the check definitions are made of: :class:`Check` and :class:`Exercise`."""
from dataclasses import dataclass, field
from typing import Callable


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
