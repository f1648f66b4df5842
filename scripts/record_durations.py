"""Seconds per test module or per notebook, from a test log, for the files that order the next runs.

    python -m pytest tests -n 2 --dist worksteal -p no:cacheprovider --durations=0 > LOG
    python scripts/record_durations.py LOG > tests/durations.txt

    make test > LOG      # or any log of the notebook phase (scripts/book/execute.py) that executed every page
    python scripts/record_durations.py --notebooks LOG > scripts/book/notebook_durations.txt

Each line of pytest's table (``12.34s call     tests/x.py::test_y``) adds its setup, call and teardown time to
its module; tests/conftest.py runs the modules slowest first, so that the two workers end together. With
``--notebooks``, each line of the notebook phase's summary (``  73.6 s  notebooks/en/page.ipynb  (slowest: ...``)
gives one notebook's seconds; scripts/book/nbval_cache.py starts the slowest pages first, for the same reason.
Measure on a quiet machine, where the numbers are those of CI.
"""
import re
import sys
from collections import defaultdict
from pathlib import Path

# Only modules under tests/: a whole `make test` log also holds the notebook phase's table (exercises/...).
LINE = re.compile(r"^(\d+(?:\.\d+)?)s\s+(?:setup|call|teardown)\s+(tests/\S+?\.py)(?:::|\s|$)")
NOTEBOOK_LINE = re.compile(r"^(\d+(?:\.\d+)?) s\s+(notebooks/\S+\.ipynb)(?:\s|$)")
HEADERS = {
    False: ("# Seconds per test module (setup + call + teardown), slowest first: tests/conftest.py runs them in this",
            "# order. Made by: python scripts/record_durations.py LOG > tests/durations.txt (see that script)."),
    True: ("# Seconds per notebook, slowest first: scripts/book/nbval_cache.py starts the pages in this order (English",
           "# first). Made by: python scripts/record_durations.py --notebooks LOG > scripts/book/notebook_durations.txt"),
}


def module_seconds(lines):
    """``{module path: seconds}`` summed over the duration lines among ``lines``."""
    seconds = defaultdict(float)
    for line in lines:
        match = LINE.match(line.strip())
        if match:
            seconds[match.group(2)] += float(match.group(1))
    return dict(seconds)


def notebook_seconds(lines):
    """``{notebook path: seconds}`` from the notebook phase's summary lines among ``lines`` (the last wins)."""
    seconds = {}
    for line in lines:
        match = NOTEBOOK_LINE.match(line.strip())
        if match:
            seconds[match.group(2)] = float(match.group(1))
    return seconds


def read_seconds(path):
    """``{path: seconds}`` from a file this script wrote (lines ``SECONDS PATH``; ``#`` starts a comment); {}
    without the file. tests/conftest.py and scripts/book/nbval_cache.py read theirs with it."""
    seconds = {}
    if not Path(path).is_file():
        return seconds
    for number, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            value, name = line.split()
            seconds[name] = float(value)
        except ValueError:
            raise ValueError("%s line %d: expected 'SECONDS PATH', got %r" % (Path(path).name, number, line))
    return seconds


def main(argv):
    notebooks = argv[:1] == ["--notebooks"]
    argv = argv[1:] if notebooks else argv
    if len(argv) != 1:
        print("usage: python scripts/record_durations.py [--notebooks] LOG > FILE (see the docstring)",
              file=sys.stderr)
        return 2
    with open(argv[0], encoding="utf-8", errors="replace") as f:
        seconds = (notebook_seconds if notebooks else module_seconds)(f)
    if not seconds:
        print("record_durations.py: no %s lines in %s" % ("notebook summary" if notebooks else "'--durations=0'",
                                                        argv[0]), file=sys.stderr)
        return 2
    print("\n".join(HEADERS[notebooks]))
    for path, value in sorted(seconds.items(), key=lambda pair: (-pair[1], pair[0])):
        print("%8.1f %s" % (value, path))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
