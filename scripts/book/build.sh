#!/usr/bin/env bash
# Build the course website: fetch MathJax, execute every chapter, render HTML into _build/html/.
#
# Fails on any Sphinx warning (-W), any unresolved reference (-n) and any error in a code cell. The cells
# run once per language, in scripts/book/execute.py, two notebooks at a time; the build then reads every
# page's outputs from the jupyter-cache that script fills (it executes only what the cache lacks). A page's
# training run is reused from data/book/ when the same code made it before (spinup_lite.book.train_once).
#
# Usage: scripts/book/build.sh   (with the virtual environment active, or via `make book`)
set -euo pipefail
cd "$(dirname "$0")/../.."

scripts/book/fetch_mathjax.sh

# pygame (which Gymnasium uses to draw CartPole) asks SDL for a runtime folder; headless machines often
# have none, and SDL's complaint would end up in the page as cell output.
if [[ -z "${XDG_RUNTIME_DIR:-}" || ! -d "${XDG_RUNTIME_DIR}" ]]; then
    export XDG_RUNTIME_DIR="$PWD/_build/xdg-runtime"
    mkdir -p "$XDG_RUNTIME_DIR"
    chmod 700 "$XDG_RUNTIME_DIR"
fi

# One OpenMP/torch thread per kernel: the pages' networks are small, and more threads than free cores
# made training several times slower.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
python scripts/book/execute.py
jupyter-book build . -W -n --keep-going
echo
echo "The book is in _build/html/; open _build/html/index.html (it forwards to book/index.html)."
