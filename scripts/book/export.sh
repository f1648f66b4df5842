#!/usr/bin/env bash
# The course as offline files: `make pdf` and `make epub` (one file per language, in _build/export/).
#   scripts/book/export.sh pdf        -> _build/export/spinup-lite-en.pdf, spinup-lite-zh.pdf
#   scripts/book/export.sh epub       -> _build/export/spinup-lite-en.epub, spinup-lite-zh.epub
# The chapters run first exactly as for the site (scripts/book/prepare.sh: a no-op when the jupyter-cache
# holds them already); scripts/book/export.py then builds and prints (its docstring says how).
set -euo pipefail
cd "$(dirname "$0")/../.."
source scripts/book/prepare.sh
python scripts/book/export.py "$@"
