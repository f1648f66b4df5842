# The course's commands. Each one sets up what it needs first (a virtual environment in .venv with
# requirements.txt and the package installed in editable mode, plus a few Debian packages).
#
#   make setup           create .venv and install everything (re-runs only when requirements change)
#   make test            everything CI checks: tests, notebooks, book build, browser check
#   make book            fetch MathJax, execute every chapter, build the site into _build/html/
#   make lab             open the chapters as notebooks in JupyterLab (notebooks/en, notebooks/zh)
#   make notebooks       regenerate notebooks/en/*.ipynb and notebooks/zh/*.ipynb from book/ (no outputs)
#   make browser-check   open the built site in headless Chromium and check it (run `make book` first)
#   make pdf             the course as PDF, one file per language: _build/export/spinup-lite-{en,zh}.pdf
#   make epub            the course as EPUB, one file per language: _build/export/spinup-lite-{en,zh}.epub
#
# The cells run once per language (nbval under pytest: scripts/book/nbval_cache.py keeps their outputs in the
# build's jupyter-cache), and again only
# when a page or the code it depends on changes; the pages' training runs are kept in data/book/ and
# reused while spinup_lite's code is unchanged (spinup_lite.book.train_once).

VENV ?= .venv

PYTHON ?= python3

# Use the project's virtual environment, whether or not it is activated (it may not exist yet when make
# starts: `setup` creates it).
export PATH := $(abspath $(VENV))/bin:$(PATH)

.PHONY: setup test book lab notebooks browser-check book-clean pdf epub

setup: $(VENV)/.setup-done

$(VENV)/.setup-done: requirements.txt pyproject.toml scripts/system_deps.sh
	scripts/system_deps.sh
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -r requirements.txt
	$(VENV)/bin/python -m pip install --quiet --no-deps -e .
	touch $@

test: setup
	scripts/test.sh

book: setup
	scripts/book/build.sh

# Each notebook runs with its own folder (notebooks/en or notebooks/zh) as the working directory, which is
# also how a page knows its language. MUJOCO_GL=egl lets MuJoCo render offscreen for the agent videos.
lab: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} jupyter lab --notebook-dir=notebooks

notebooks:
	python scripts/book/make_notebooks.py

browser-check:
	python scripts/book/browser_check.py

# Offline copies (no TeX needed: the PDF is the one-page HTML book printed by the browser check's Chromium).
# `make book` afterwards links them from the landing page (copied into _build/html/downloads/); without them the page says to run this.
pdf: setup
	scripts/book/export.sh pdf

epub: setup
	scripts/book/export.sh epub

# Remove the built site and the pages' kept training runs (MathJax in book/_vendor/ is kept).
book-clean:
	rm -rf _build data/book
