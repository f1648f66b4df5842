#!/usr/bin/env bash
# Everything CI checks, in order (run through `make test`, which sets up the environment first):
#   1. the package's tests, the bilingual/pairing checks and the autograder tests (pytest, 2 workers)
#   2. every notebook under notebooks/, executed top to bottom in its own folder once per language by nbval
#      under pytest (one test item per code cell; any cell error fails), its outputs kept in the build's
#      jupyter-cache (scripts/book/nbval_cache.py), each kernel forked from a server with torch imported
#      (scripts/book/forked_kernel.py); in the same session, every exercise's reference solution
#      graded at full marks and every template at zero (exercises/test_exercises.py)
#   3. the book build, which reads the outputs from that cache and executes nothing (any warning fails)
#   4. the Chinese EPUB of the whole course from the same cache, then opened and checked (every chapter title,
#      Chinese text, all maths as MathML); the PDFs and the English EPUB are covered by a small book in step 1
#   5. a headless-browser check of the built site
# At the end (or at the first failure) one line gives every phase's time, so a regression shows in each log.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# One OpenMP/torch thread per process: the course's networks are small, pytest runs two processes at once on
# a 2-core machine, and two threads each made training up to ten times slower (spin-waiting).
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
workers="${PYTEST_WORKERS:-2}"

phases=()
phase_name=""
phase_start=$SECONDS
# Each phase's start prints the seconds since the script began, to keep CI's 20-minute budget in view.
step() {
    [[ -n "$phase_name" ]] && phases+=("$phase_name $((SECONDS - phase_start)) s")
    phase_name="$1"
    phase_start=$SECONDS
    printf '\n==== [%4d s] %s\n' "$SECONDS" "$2"
}
summary() {
    local status=$? failed="" joined
    [[ $status -ne 0 ]] && failed=" (failed)"
    [[ -n "$phase_name" ]] && phases+=("$phase_name $((SECONDS - phase_start)) s$failed")
    joined=$(printf ' | %s' "${phases[@]}")
    printf '\n==== phases: %s | total %d s\n' "${joined:3}" "$SECONDS"
}
trap summary EXIT

step pytest "unit, learning and bilingual tests"
python -m pytest tests -n "$workers" --dist worksteal -p no:cacheprovider --durations=20

step notebooks "notebooks (nbval, once per language) and the exercises' reference solutions and templates"
python scripts/book/execute.py --workers "$workers" notebooks exercises

step build "book build"
scripts/book/build.sh

step export "the Chinese EPUB of the whole course, opened and checked (the other three files: a small book in pytest)"
python scripts/book/export.py epub --language zh
python -m pytest tests/book/test_exports.py -k whole_course -p no:cacheprovider -q

step browser "browser check of the built site"
python scripts/book/browser_check.py

step done "all checks passed"
phase_name=""
