"""Seconds per test module, from the output of ``pytest --durations=0``, for tests/durations.txt.

    python -m pytest tests -n 2 --dist worksteal -p no:cacheprovider --durations=0 > LOG
    python scripts/record_durations.py LOG > tests/durations.txt

Each line of pytest's table (``12.34s call     tests/x.py::test_y``) adds its setup, call and teardown time to
its module. tests/conftest.py runs the modules slowest first, so that the two workers end together; measure
on a quiet machine, where the numbers are those of CI.
"""
import re
import sys
from collections import defaultdict

# Only modules under tests/: a whole `make test` log also holds the notebook phase's table (exercises/...).
LINE = re.compile(r"^(\d+(?:\.\d+)?)s\s+(?:setup|call|teardown)\s+(tests/\S+?\.py)(?:::|\s|$)")


def module_seconds(lines):
    """``{module path: seconds}`` summed over the duration lines among ``lines``."""
    seconds = defaultdict(float)
    for line in lines:
        match = LINE.match(line.strip())
        if match:
            seconds[match.group(2)] += float(match.group(1))
    return dict(seconds)


def main(argv):
    if len(argv) != 1:
        print("usage: python scripts/record_durations.py PYTEST_LOG > tests/durations.txt", file=sys.stderr)
        return 2
    with open(argv[0], encoding="utf-8", errors="replace") as f:
        seconds = module_seconds(f)
    if not seconds:
        print("record_durations.py: no '--durations=0' lines in %s" % argv[0], file=sys.stderr)
        return 2
    print("# Seconds per test module (setup + call + teardown), slowest first: tests/conftest.py runs them in this")
    print("# order. Made by: python scripts/record_durations.py LOG > tests/durations.txt (see that script).")
    for module, value in sorted(seconds.items(), key=lambda pair: (-pair[1], pair[0])):
        print("%8.1f %s" % (value, module))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
