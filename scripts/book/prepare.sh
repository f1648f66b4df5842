#!/usr/bin/env bash
# What every build of the book needs first (sourced by build.sh and export.sh): MathJax in book/_vendor, a
# runtime folder for SDL, one thread per kernel, and every chapter executed into the jupyter-cache (a no-op
# for the pages the cache already holds).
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
