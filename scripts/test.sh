#!/usr/bin/env bash
# Everything CI checks, in order (run through `make test`, which sets up the environment first):
#   1. the package's tests, the bilingual/pairing checks and the autograder tests (pytest, 2 workers)
#   2. every notebook under notebooks/ executed top to bottom in its own folder, once per language, into
#      the build's jupyter-cache (scripts/book/execute.py; any cell error fails)
#   3. the book build, which reads the outputs from that cache (any warning fails)
#   4. a headless-browser check of the built site
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# One OpenMP/torch thread per process: the course's networks are small, pytest and execute.py run two processes
# at once on a 2-core machine, and two threads each made training up to ten times slower (spin-waiting).
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
workers="${PYTEST_WORKERS:-2}"

# Each step's start prints the seconds since the script began, to keep CI's 20-minute budget in view.
step() { printf '\n==== [%4d s] %s\n' "$SECONDS" "$*"; }

step "unit, learning and bilingual tests"
python -m pytest tests -n "$workers" --dist worksteal -p no:cacheprovider --durations=15  # the slowest tests, to keep CI time in view

step "notebooks, executed once per language"
python scripts/book/execute.py --workers "$workers"

step "book build"
scripts/book/build.sh

step "browser check of the built site"
python scripts/book/browser_check.py

step "all checks passed"
