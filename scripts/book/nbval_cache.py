"""A pytest plugin: nbval executes the chapter notebooks, and what it executes is what the book shows.

    python -m pytest --nbval-lax -n 2 --dist loadfile notebooks exercises   # the notebook phase of `make test`
    python -m pytest --nbval-lax notebooks/en/ppo.ipynb              # one page
    python scripts/book/execute.py [NOTEBOOK ...]                    # the same, with the course's options

nbval turns each code cell of a notebook into a pytest item and runs them in order in one kernel started in
the notebook's folder, as Jupyter does for a reader (that is also how a page knows its language); in lax
mode it compares no outputs, so a cell passes when it runs without an error, and a failing cell shows up in
pytest's report as ``notebooks/en/ppo.ipynb::Cell 7`` with its traceback. This plugin adds three things:

1. **The outputs go to the build.** nbval keeps what each cell printed and drew (``IPyNbCell.test_outputs``).
   When every cell of a notebook has passed, the notebook with those outputs goes into the jupyter-cache that
   the book build reads (``execute.cache`` in ``_config.yml``, with ``execute_notebooks: cache``). The build
   finds every page there and executes nothing, so each page runs once per language.
2. **Nothing runs twice.** jupyter-cache keys a notebook on its code cells and its kernelspec (the zh pages
   name theirs ``Python 3 (zh)``, so the twins get separate entries). A notebook the cache already holds is
   deselected: a second run with unchanged code executes nothing. The outputs also depend on code outside
   the notebooks (the package, the exercises, the committed data: ``INPUTS``); when a hash of those files
   changes, the cache is emptied first, so a page never shows the outputs of older code. ``--nbval-rerun``
   executes every notebook anyway.
3. **A page stops at its first error**, as Jupyter's "Run all" does: the cells after a failing one are
   skipped instead of failing one after another on names the broken cell never defined.
4. **Kernels start warm.** With ``--nbval-current-env`` (execute.py), each kernel is forked from a server that
   has imported torch, numpy, gymnasium and ipykernel (forked_kernel.py), one server per process that runs
   notebooks, for the same start a fresh kernel gets (the notebook phase of a fresh-clone `make test`: 482 s
   before, 441 s after, on the 2-core machine).

With pytest-xdist, ``--dist loadfile`` keeps each notebook's cells on one worker, in order (and
``--no-loadscope-reorder`` keeps the order this plugin sets, :func:`start_order`): other test files first (the
exercises, graded while the other worker starts on the pages), then English notebooks before Chinese ones, so
that a training run (``spinup_lite.book.train_once``) is made by the English page while its twin waits for it
least, and in each language the slowest pages first (notebook_durations.txt), so that the workers end together.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
import time
from functools import lru_cache
from pathlib import Path

import pytest

# What a page's outputs depend on besides its own code (paths relative to the repository root).
INPUTS = ("spinup_lite", "exercises", "solutions", "bench", "book/data")
INPUT_SUFFIXES = (".py", ".txt", ".json", ".csv", ".npz", ".yml", ".yaml", ".toml")
FINGERPRINT_FILE = "inputs.sha256"
CACHED_KEY = "nbval_cache_cached"  # how the controller tells xdist workers which notebooks are cached


def pytest_addoption(parser):
    group = parser.getgroup("nbval_cache", "chapter notebooks into the book's jupyter-cache")
    group.addoption("--nbval-rerun", action="store_true",
                    help="execute every notebook, also those whose outputs the cache already holds")
    group.addoption("--nbval-cache-dir", default=None,
                    help="the jupyter-cache to fill (default: execute.cache of _config.yml under the rootdir)")


def active(config) -> bool:
    return bool(config.getoption("nbval", False) or config.getoption("nbval_lax", False))


# ---------------------------------------------------------------------------------------------------------
# The cache and what invalidates it


def book_config(root: Path) -> dict:
    """The ``execute`` section of ``_config.yml`` ({} when there is none)."""
    import yaml

    path = root / "_config.yml"
    if not path.is_file():
        return {}
    with open(path, encoding="utf-8") as f:
        return (yaml.safe_load(f) or {}).get("execute", {}) or {}


def cache_dir(config) -> Path:
    root = Path(config.rootpath)
    chosen = config.getoption("nbval_cache_dir") or book_config(root).get("cache") or "_build/.jupyter_cache"
    return (root / chosen).resolve()


def inputs_fingerprint(root: Path, inputs=INPUTS) -> str:
    """A hash of the files the pages' outputs depend on besides the pages (see INPUTS): in a git checkout
    the tracked ones (a benchmark run still writing its progress file beside the data is not one of them),
    else every file there."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z", "--", *inputs], cwd=root, capture_output=True,
                                check=True).stdout.decode().split("\0")
        paths = sorted(root / name for name in listed if name)
    except (OSError, subprocess.CalledProcessError):
        paths = sorted(path for top in inputs for path in (root / top).rglob("*"))
    digest = hashlib.sha256()
    for path in paths:
        if path.is_file() and path.suffix in INPUT_SUFFIXES and "__pycache__" not in path.parts:
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


class CacheLock:
    """One writer at a time for the cache in ``cache_folder`` (two xdist workers share its SQLite database and
    files). The lock file lives beside the cache, so that emptying the cache leaves it alone."""

    def __init__(self, cache_folder: Path):
        folder = cache_folder.parent / (cache_folder.name + "-lock")
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / ".lock"

    def __enter__(self):
        self.file = open(self.path, "w")
        fcntl.flock(self.file, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.file, fcntl.LOCK_UN)
        self.file.close()


def open_cache(folder: Path, fingerprint: str):
    """The jupyter-cache in ``folder``, emptied first when it was filled with other inputs than
    ``fingerprint``."""
    from jupyter_cache import get_cache

    with CacheLock(folder):
        stamp = folder / FINGERPRINT_FILE
        if folder.exists() and (not stamp.is_file() or stamp.read_text().strip() != fingerprint):
            shutil.rmtree(folder)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(fingerprint + "\n")
        return get_cache(str(folder))


def cached_notebooks(cache, paths) -> set[str]:
    """The notebooks among ``paths`` whose code and kernelspec the cache holds outputs for."""
    import nbformat

    found = set()
    for path in paths:
        try:
            cache.match_cache_notebook(nbformat.read(path, as_version=4))
        except KeyError:
            continue
        found.add(str(Path(path).resolve()))
    return found


def check_twins_have_distinct_kernelspecs(paths) -> None:
    """Stop with one line when an en/zh pair would share a cache entry (and the zh page show English)."""
    import nbformat

    by_name = {}
    for path in paths:
        path = Path(path)
        if path.parent.name in ("en", "zh"):
            spec = nbformat.read(path, as_version=4).metadata.get("kernelspec")
            by_name.setdefault(path.name, {})[path.parent.name] = spec
    for name, specs in sorted(by_name.items()):
        if len(specs) == 2 and specs["en"] == specs["zh"]:
            raise pytest.UsageError(
                f"notebooks/en/{name} and notebooks/zh/{name} have the same kernelspec, so the build would show "
                "one page's outputs on both: give book/zh/ pages 'display_name: Python 3 (zh)' in their front "
                "matter and run `make notebooks`")


# ---------------------------------------------------------------------------------------------------------
# The kernels' environment


def prepare_environment(root: Path) -> None:
    """What the kernels inherit: this environment's programs first on PATH (shell cells such as
    ``%%bash python -m spinup_lite.run ...`` find this python, as they do for a reader who activated it),
    MuJoCo rendering offscreen, one OpenMP thread per kernel (two kernels share two cores here, and more
    threads made training several times slower), and a runtime folder for SDL, which pygame (Gymnasium's
    CartPole drawing) asks for and would otherwise complain about inside a page."""
    bin_dir = os.path.dirname(sys.executable)
    if os.environ.get("PATH", "").split(os.pathsep)[0] != bin_dir:
        os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if not runtime or not os.path.isdir(runtime):
        runtime = root / "_build" / "xdg-runtime"
        runtime.mkdir(parents=True, exist_ok=True)
        runtime.chmod(0o700)
        os.environ["XDG_RUNTIME_DIR"] = str(runtime)


# ---------------------------------------------------------------------------------------------------------
# Kernels forked from a warm server (forked_kernel.py)


def start_kernel_server(config) -> None:
    """In a process that runs notebooks (an xdist worker, or pytest without xdist): start forked_kernel.py's
    server and make nbval's kernel (``--nbval-current-env``) its client, so that each page's kernel starts with
    torch, numpy, gymnasium and ipykernel imported. ``SPINUP_LITE_FORK_KERNELS=0`` keeps fresh kernels. The
    first kernel waits for the server to be up (as long as one import of torch, which it saves); if the server
    has died, kernels start fresh."""
    if os.environ.get("SPINUP_LITE_FORK_KERNELS", "1") == "0":
        return
    if getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput"):
        return   # the xdist controller runs no cell
    import tempfile

    import forked_kernel
    import nbval.kernel

    folder = tempfile.mkdtemp(prefix="spinup_lite_kernels_")
    path = os.path.join(folder, "server")
    server = subprocess.Popen([sys.executable, forked_kernel.__file__, "serve", path], stdin=subprocess.DEVNULL)
    os.environ[forked_kernel.SERVER_ENV] = path
    config._kernel_server = (server, folder)
    original = nbval.kernel.NbvalKernelspecManager.get_kernel_spec

    deadline = time.time() + 120   # one wait in all, not one per kernel, should the server hang

    def get_kernel_spec(self, kernel_name):
        spec = original(self, kernel_name)
        if kernel_name == nbval.kernel.CURRENT_ENV_KERNEL_NAME:
            while server.poll() is None and not os.path.exists(path) and time.time() < deadline:
                time.sleep(0.05)
            spec.argv = [sys.executable, forked_kernel.__file__, "kernel", "-f", "{connection_file}"]
        return spec

    nbval.kernel.NbvalKernelspecManager.get_kernel_spec = get_kernel_spec


def pytest_unconfigure(config):
    server, folder = getattr(config, "_kernel_server", (None, None))
    if server is not None:
        server.terminate()
        server.wait()
        shutil.rmtree(folder, ignore_errors=True)


# ---------------------------------------------------------------------------------------------------------
# pytest hooks


def notebook_paths(config) -> list[Path]:
    """Every notebook under the command line's arguments (files or folders)."""
    found = []
    for arg in config.args:
        path = Path(config.invocation_params.dir, arg.split("::")[0]).resolve()
        if path.is_dir():
            found.extend(sorted(p for p in path.rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts))
        elif path.suffix == ".ipynb" and path.is_file():
            found.append(path)
    return found


def pytest_configure(config):
    if not active(config):
        return
    root = Path(config.rootpath)
    prepare_environment(root)
    start_kernel_server(config)
    config._nbval_state = {}
    worker_input = getattr(config, "workerinput", None)
    if worker_input is not None:  # an xdist worker: the controller has opened the cache already
        config._nbval_cached = set(worker_input.get(CACHED_KEY, ()))
        return
    paths = notebook_paths(config)
    check_twins_have_distinct_kernelspecs(paths)
    cache = open_cache(cache_dir(config), inputs_fingerprint(root))
    config._nbval_cached = set() if config.getoption("nbval_rerun") else cached_notebooks(cache, paths)
    cache_pages_without_code(config, cache, [path for path in paths if str(path) not in config._nbval_cached])


def cache_pages_without_code(config, cache, paths) -> None:
    """A notebook with no code cell (a page of prose and maths) has nothing to execute and gives nbval no
    item: it goes into the cache as it is, so that the build does not start a kernel for it either."""
    import nbformat
    from jupyter_cache.base import CacheBundleIn

    for path in paths:
        notebook = nbformat.read(path, as_version=4)
        if not any(cell.cell_type == "code" for cell in notebook.cells):
            with CacheLock(cache_dir(config)):
                cache.cache_notebook_bundle(CacheBundleIn(notebook, str(path), data={"execution_seconds": 0.0}),
                                            check_validity=False, overwrite=True)


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """xdist: every worker deselects the same notebooks (collections must agree across workers)."""
    node.workerinput[CACHED_KEY] = sorted(getattr(node.config, "_nbval_cached", ()))


def is_cell(item) -> bool:
    return type(item).__name__ == "IPyNbCell"


def notebook_of(item) -> str:
    return str(Path(str(item.parent.fspath)).resolve())


@lru_cache(maxsize=None)
def trains(path: str) -> bool:
    """A page that makes a training run (its English version trains, its twin replays the run)."""
    return "train_once(" in Path(path).read_text(encoding="utf-8")


# Seconds per notebook in a quiet fresh-clone run (scripts/record_durations.py --notebooks LOG > this file).
NOTEBOOK_DURATIONS_FILE = Path(__file__).with_name("notebook_durations.txt")


@lru_cache(maxsize=None)
def recorded_seconds() -> dict:
    """``{notebook path relative to the repository: seconds}`` from NOTEBOOK_DURATIONS_FILE ({} without it)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("record_durations",
                                                  Path(__file__).resolve().parents[1] / "record_durations.py")
    record_durations = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(record_durations)
    return record_durations.read_seconds(NOTEBOOK_DURATIONS_FILE)


def start_order(is_notebook: bool, language: str, seconds: float, makes_a_training_run: bool) -> tuple:
    """The sort key of one test item in the notebook phase (smaller starts earlier).

    Other tests (the exercises) first, so that one worker grades them while the other starts on the pages; then
    the English pages before the Chinese ones (an English page makes the training run its twin replays); within
    each language the slowest page first (``seconds`` recorded, 0 for a page not in the file), so that the last
    pages to start are short ones and the two workers end together, instead of one running the longest page
    alone at the end; among pages of equal record, those that train first."""
    if not is_notebook:
        return (0, False, 0.0, False)
    return (1, language != "en", -seconds, not makes_a_training_run)


def pytest_collection_modifyitems(session, config, items):
    if not active(config):
        return
    cached = config._nbval_cached
    keep, skipped_cached = [], []
    for item in items:
        (skipped_cached if is_cell(item) and notebook_of(item) in cached else keep).append(item)
    if skipped_cached:
        config.hook.pytest_deselected(items=skipped_cached)
        config._nbval_deselected_notebooks = len({notebook_of(item) for item in skipped_cached})

    # Each notebook's cells stay together and in order: they share one key, and the sort is stable.
    root = Path(config.rootpath).resolve()

    def rank(item):
        if not is_cell(item):
            return start_order(False, "", 0.0, False)
        path = Path(notebook_of(item))
        relative = path.relative_to(root).as_posix() if path.is_relative_to(root) else str(path)
        return start_order(True, path.parent.name, recorded_seconds().get(relative, 0.0), trains(str(path)))

    keep.sort(key=rank)
    items[:] = keep
    for item in keep:
        if is_cell(item):
            config._nbval_state.setdefault(notebook_of(item), {"cells": [], "failed": None, "start": None})[
                "cells"].append(item)


def pytest_runtest_setup(item):
    if not is_cell(item):
        return
    state = item.config._nbval_state[notebook_of(item)]
    if state["start"] is None:
        state["start"] = time.time()
    if state["failed"] is not None:
        pytest.skip(f"an earlier cell of this notebook failed (Cell {state['failed']})")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    if not is_cell(item) or call.when != "call":
        return
    report = outcome.get_result()
    state = item.config._nbval_state[notebook_of(item)]
    if report.failed and state["failed"] is None:
        state["failed"] = item.cell_num
    if item is state["cells"][-1] and state["failed"] is None and not report.skipped:
        store_executed_notebook(item.config, state, time.time() - state["start"])


def store_executed_notebook(config, state, seconds: float) -> None:
    """The notebook as nbval read it, with the outputs each cell produced, into the build's cache."""
    import nbformat
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn

    cells = state["cells"]
    notebook = cells[0].parent.nb
    for count, item in enumerate(cells, start=1):
        cell = item.cell
        cell.execution_count = count
        cell.outputs = [strip_for_notebook(output, count) for output in (item.test_outputs or [])]
    nbformat.validate(notebook)
    folder = cache_dir(config)
    with CacheLock(folder):
        get_cache(str(folder)).cache_notebook_bundle(
            CacheBundleIn(notebook, str(cells[0].parent.fspath), data={"execution_seconds": seconds}),
            check_validity=False, overwrite=True)


def strip_for_notebook(output, count: int):
    """One of nbval's output records as an nbformat output (the fields a notebook file has)."""
    import nbformat

    kind = output["output_type"]
    if kind == "stream":
        return nbformat.v4.new_output("stream", name=output["name"], text=output["text"])
    if kind == "execute_result":
        return nbformat.v4.new_output("execute_result", data=output["data"],
                                      metadata=output.get("metadata", {}), execution_count=count)
    if kind == "display_data":
        return nbformat.v4.new_output("display_data", data=output["data"], metadata=output.get("metadata", {}))
    return nbformat.v4.new_output("error", ename=output["ename"], evalue=output["evalue"],
                                  traceback=output["traceback"])


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Each executed notebook's time (the sum of its cells' times as pytest measured them) and its slowest
    cell, the slowest first, so that the CI log keeps the per-page budget in view."""
    if not active(config) or hasattr(config, "workerinput"):
        return
    per_notebook = {}
    for reports in terminalreporter.stats.values():
        for report in reports:
            nodeid = getattr(report, "nodeid", "")
            if ".ipynb::Cell " not in nodeid or getattr(report, "when", "") not in ("setup", "call", "teardown"):
                continue
            name, cell = nodeid.split("::Cell ")
            total, slowest = per_notebook.get(name, (0.0, (-1, 0.0)))
            if report.when == "call" and report.duration > slowest[1]:
                slowest = (int(cell), report.duration)
            per_notebook[name] = (total + report.duration, slowest)
    deselected = getattr(config, "_nbval_deselected_notebooks", 0)
    terminalreporter.section("notebooks")
    if deselected:
        terminalreporter.write_line(f"{deselected} notebook(s) unchanged since they last ran: outputs in the "
                                    "cache, not executed again")
    for name, (total, (cell, seconds)) in sorted(per_notebook.items(), key=lambda kv: -kv[1][0]):
        terminalreporter.write_line(f"{total:6.1f} s  {name}  (slowest: Cell {cell}, {seconds:.1f} s)")
    if per_notebook:
        terminalreporter.write_line(f"{sum(t for t, _ in per_notebook.values()):6.1f} s  in all, "
                                    f"{len(per_notebook)} notebook(s) executed")
