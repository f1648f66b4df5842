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

source scripts/book/prepare.sh
# jupyter-book build, with Sphinx in $BOOK_BUILD_JOBS processes (default 2; 1 is plain jupyter-book).
python scripts/book/jupyter_book_jobs.py build . -W -n --keep-going
echo
echo "The book is in _build/html/; open _build/html/index.html (it forwards to book/index.html)."
