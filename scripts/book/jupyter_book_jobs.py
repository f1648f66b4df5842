"""`jupyter-book` with Sphinx's parallel jobs: the same command line, run on several cores.

    python scripts/book/jupyter_book_jobs.py build . -W -n --keep-going     # as `jupyter-book build ...`

Jupyter Book 1.x builds with one Sphinx process (its ``build_sphinx`` has a ``jobs`` argument, its command
line no option for it), and rendering the course's pages from the jupyter-cache kept one of the machine's two
cores idle for the whole build. This passes ``jobs`` through: ``BOOK_BUILD_JOBS`` (default 2, as many as
``make test`` runs notebooks at once; 1 is the plain ``jupyter-book``). Sphinx then reads the pages and writes
the HTML in that many processes; book/_ext/parallel_reading.py declares the extensions that allow it.

When a parallel build fails, Sphinx can leave a reader process behind that the interpreter would wait for at
exit, forever; so this ends any such process before it exits.
"""
import functools
import multiprocessing
import os
import sys

import jupyter_book.sphinx
from jupyter_book.cli.main import main

JOBS_ENV = "BOOK_BUILD_JOBS"


def jobs_from_environment(environ=os.environ):
    """The number of Sphinx processes ``BOOK_BUILD_JOBS`` asks for (default 2); a one-line error otherwise."""
    value = environ.get(JOBS_ENV, "2")
    if not value.isdigit() or int(value) < 1:
        raise SystemExit("jupyter_book_jobs.py: %s must be a whole number of processes, 1 or more (got %r)"
                         % (JOBS_ENV, value))
    return int(value)


def run(argv):
    """``jupyter-book ARGV`` with ``jobs`` from the environment; returns its exit code."""
    jobs = jobs_from_environment()
    # The command looks build_sphinx up in jupyter_book.sphinx when it runs, so the default set here is used.
    jupyter_book.sphinx.build_sphinx = functools.partial(jupyter_book.sphinx.build_sphinx, jobs=jobs)
    try:
        # Click's own mode: a usage error prints its message and exits 2, success exits 0 (both SystemExit).
        main(argv)
        return 0
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
    except Exception as error:   # jupyter-book raises after printing Sphinx's report of the cause
        print("jupyter_book_jobs.py: the build failed (%s; the cause is above); with %s=1 Sphinx builds in one "
              "process" % (type(error).__name__, JOBS_ENV), file=sys.stderr)
        return 1
    finally:
        for child in multiprocessing.active_children():
            child.kill()


if __name__ == "__main__":
    sys.exit(run(sys.argv[1:]))
