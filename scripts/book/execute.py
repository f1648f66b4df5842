"""Execute the chapter notebooks once per language, under pytest and nbval, into the book's jupyter-cache.

    python scripts/book/execute.py                           # every notebook under notebooks/, two at a time
    python scripts/book/execute.py notebooks/en/ppo.ipynb    # one page (its twin: notebooks/zh/ppo.ipynb)
    python scripts/book/execute.py --workers 1 --rerun       # one at a time, also what the cache holds

A shorthand for the pytest command that ``make test`` runs (scripts/test.sh), with the course's options:
nbval in lax mode (outputs are produced, not compared) with this environment's kernel, one test item per
code cell, each notebook in its own folder; pytest-xdist with ``--dist loadfile`` so that a notebook's cells
stay on one worker; the cell timeout of ``_config.yml`` (``execute.timeout``). What each notebook produced
goes into the build's jupyter-cache, and a notebook the cache already holds is not executed again:
scripts/book/nbval_cache.py (loaded by the repository's conftest.py) explains how. Exit status: pytest's,
except that "nothing to execute" (every notebook cached) is success.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from nbval_cache import book_config  # noqa: E402  (the plugin lives beside this script)

NO_TESTS_RAN = 5  # pytest's exit status when every item was deselected


def pytest_command(paths, workers: int, rerun: bool = False, timeout: int = 300) -> list[str]:
    """The pytest command line that executes ``paths`` (notebooks or folders) with nbval."""
    command = [sys.executable, "-m", "pytest", "--nbval-lax", "--nbval-current-env",
               f"--nbval-cell-timeout={timeout}", "-p", "no:cacheprovider", "-q", "--no-header", "-rfE",
               "--durations=10"]
    if workers > 1:
        command += ["-n", str(workers), "--dist", "loadfile", "--no-loadscope-reorder"]
    if rerun:
        command.append("--nbval-rerun")
    return command + [str(path) for path in paths]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("notebooks", nargs="*",
                        help="only these notebooks or folders (default: notebooks/); scripts/test.sh adds "
                             "exercises/, whose tests then run in the same session")
    parser.add_argument("--workers", type=int, default=int(os.environ.get("BOOK_WORKERS", "2")),
                        help="notebooks executed at once (default 2, or $BOOK_WORKERS)")
    parser.add_argument("--rerun", action="store_true", help="execute also the notebooks the cache holds")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error("--workers needs 1 or more")
    paths = [Path(path).resolve() for path in args.notebooks] or [REPO_ROOT / "notebooks"]
    missing = [path for path in paths if not path.exists() or path.is_file() and path.suffix != ".ipynb"]
    if missing or not any(path.is_file() or any(path.rglob("*.ipynb")) for path in paths):
        parser.error(f"no such notebook: {(missing or paths)[0]} (run `make notebooks` to generate them)")
    timeout = int(book_config(REPO_ROOT).get("timeout", 300))
    status = subprocess.call(pytest_command(paths, args.workers, args.rerun, timeout),
                             cwd=REPO_ROOT)
    return 0 if status == NO_TESTS_RAN else status


if __name__ == "__main__":
    sys.exit(main())
