"""The result of grading: one :class:`CheckResult` per check, gathered in a :class:`Report`.

The text report (what a student reads) and the JSON report (what a course platform reads) are both made
from the same :class:`Report` object, so they always agree: same checks, same points, same messages.
"""
import json
from dataclasses import asdict, dataclass, field


@dataclass
class CheckResult:
    """The outcome of one check.

    Attributes:
        name (str): what the check tests, e.g. ``"single-dimension action (dim 1)"``.
        hidden (bool): False for a public check (its inputs are in the student's view), True for a hidden one.
        passed (bool): whether the submission passed.
        points (int): points earned (``max_points`` if passed, else 0).
        max_points (int): points the check is worth.
        message (str): what was expected versus what came back, or why the check could not run.
    """
    name: str
    hidden: bool
    passed: bool
    points: int
    max_points: int
    message: str


@dataclass
class Report:
    """Everything the grader found out about one submission."""
    exercise: str
    title: str
    submission: str
    seed: int
    results: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    skipped_points: int = 0     # points of checks left out (e.g. skip_training): full marks impossible then
    isolation: str = ""         # how the submission was walled off: "bwrap" or "none" (spinup_lite.grade.isolation)

    @property
    def score(self):
        return sum(r.points for r in self.results)

    @property
    def max_score(self):
        return sum(r.max_points for r in self.results)

    @property
    def full_marks(self):
        return bool(self.results) and self.score == self.max_score and self.skipped_points == 0

    def to_dict(self):
        """A JSON-able dict: the same content as :meth:`text`."""
        return dict(exercise=self.exercise, title=self.title, submission=self.submission, seed=self.seed,
                    checks=[asdict(r) for r in self.results], score=self.score, max_score=self.max_score,
                    skipped_points=self.skipped_points, full_marks=self.full_marks, notes=list(self.notes),
                    isolation=self.isolation)

    def to_json(self, path):
        """Write :meth:`to_dict` to ``path`` (UTF-8, indented)."""
        with open(path, "w", encoding="utf-8") as f:
            json.dump(self.to_dict(), f, indent=2, ensure_ascii=False)
            f.write("\n")

    def text(self):
        """The report as a student reads it: one block per check, then the total."""
        lines = ["Exercise %s (%s): %s" % (self.exercise, self.title, self.submission),
                 "Hidden checks use seed %d." % self.seed]
        for r in self.results:
            lines.append("  %s  %d/%d  [%s] %s" % ("PASS" if r.passed else "FAIL", r.points, r.max_points,
                                                   "hidden" if r.hidden else "public", r.name))
            lines.extend("        " + line for line in r.message.splitlines())
        for note in self.notes:
            lines.append("Note: " + note)
        failed = sum(not r.passed for r in self.results)
        lines.append("Score: %d/%d (%d of %d checks failed)" % (self.score, self.max_score, failed,
                                                               len(self.results)))
        if self.skipped_points:
            lines.append("Not final: %d points of skipped checks are not counted." % self.skipped_points)
        return "\n".join(lines)

    def __str__(self):
        return self.text()

    def __repr__(self):
        return "<grade report for exercise %s: %d/%d>" % (self.exercise, self.score, self.max_score)
