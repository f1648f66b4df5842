"""Execute every chapter notebook once per language and keep the outputs in the build's jupyter-cache.

    python scripts/book/execute.py                 # all of notebooks/en and notebooks/zh, two at a time
    python scripts/book/execute.py --workers 1 notebooks/en/plotting.ipynb

This is the only place where the book's code cells run. Each notebook under ``notebooks/`` (what a reader
opens in JupyterLab) runs top to bottom in its own folder, as Jupyter runs it, and any error in a cell fails
the command with that cell's error. The executed notebook then goes into the jupyter-cache that the book
build reads (``execute.cache`` in ``_config.yml``, with ``execute_notebooks: cache``), so the build finds
every page's outputs there and executes nothing.

Why this gives each page its own language: jupyter-cache keys a notebook on its code cells and its
``kernelspec``. The en and zh twins have identical code, so the zh pages name their kernel
``Python 3 (zh)`` in their front matter (same kernel, ``python3``); without that the two would share one
cache entry and the Chinese page would show the English outputs. ``spinup_lite.book.tr`` picks each page's
labels from the folder it runs in.

The outputs also depend on code outside the notebooks (the package, the exercises and their solutions, the
committed data the pages plot): when a hash of those files changes, the cache is emptied first, so a page
never shows outputs of older code. English notebooks run before Chinese ones, so that a training run a page
makes (``spinup_lite.book.train_once``) is made by the English page and replayed by its twin.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import nbformat
import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
LANGUAGES = ("en", "zh")  # in this order: see the module docstring
# What a page's outputs depend on besides its own code (paths relative to the repository root).
INPUTS = ("spinup_lite", "exercises", "solutions", "bench", "book/data")
INPUT_SUFFIXES = (".py", ".txt", ".json", ".csv", ".npz", ".yml", ".yaml", ".toml")
FINGERPRINT_FILE = "inputs.sha256"
KERNEL_NOTICE = "Kernel is running over TCP without encryption"


def config(repo_root: Path = REPO_ROOT) -> dict:
    """The ``execute`` section of ``_config.yml``."""
    with open(repo_root / "_config.yml", encoding="utf-8") as f:
        return yaml.safe_load(f).get("execute", {})


def cache_path(repo_root: Path = REPO_ROOT) -> Path:
    """Where the build's jupyter-cache lives (``execute.cache``, relative to the repository root)."""
    path = config(repo_root).get("cache") or "_build/.jupyter_cache"
    return (repo_root / path).resolve()


def inputs_fingerprint(repo_root: Path = REPO_ROOT, inputs=INPUTS) -> str:
    """A hash of the files the pages' outputs depend on besides the pages (see INPUTS): in a git checkout
    the tracked ones (a benchmark run still writing its progress file beside the data is not one of them),
    else every file there."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z", "--", *inputs], cwd=repo_root, capture_output=True,
                                check=True).stdout.decode().split("\0")
        paths = sorted(repo_root / name for name in listed if name)
    except (OSError, subprocess.CalledProcessError):
        paths = sorted(path for top in inputs for path in (repo_root / top).rglob("*"))
    digest = hashlib.sha256()
    for path in paths:
        if path.is_file() and path.suffix in INPUT_SUFFIXES and "__pycache__" not in path.parts:
            digest.update(str(path.relative_to(repo_root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def open_cache(path: Path, fingerprint: str):
    """The jupyter-cache at ``path``, emptied first when it was filled with other inputs than ``fingerprint``."""
    from jupyter_cache import get_cache

    stamp = path / FINGERPRINT_FILE
    if path.exists() and (not stamp.is_file() or stamp.read_text().strip() != fingerprint):
        shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)
    stamp.write_text(fingerprint + "\n")
    return get_cache(str(path))


def chapter_notebooks(repo_root: Path = REPO_ROOT) -> list[Path]:
    """Every notebook with code cells, English ones first."""
    found = []
    for language in LANGUAGES:
        for path in sorted((repo_root / "notebooks" / language).glob("*.ipynb")):
            notebook = nbformat.read(path, as_version=4)
            if any(cell.cell_type == "code" for cell in notebook.cells):
                found.append(path)
    return found


def check_twins_have_distinct_kernelspecs(paths: list[Path]) -> None:
    """Exit with a one-line message when an en/zh pair would share a cache entry."""
    by_name = {}
    for path in paths:
        by_name.setdefault(path.name, {})[path.parent.name] = nbformat.read(path, as_version=4).metadata.get(
            "kernelspec")
    for name, specs in sorted(by_name.items()):
        if len(specs) == 2 and specs["en"] == specs["zh"]:
            sys.exit(f"execute.py: error: notebooks/en/{name} and notebooks/zh/{name} have the same kernelspec, "
                     "so the build would show one page's outputs on both: give book/zh/ pages "
                     "'display_name: Python 3 (zh)' in their front matter and run `make notebooks`")


def prepare_environment() -> None:
    """What the kernels inherit: this environment's programs first on PATH, MuJoCo renders offscreen, one OpenMP thread each (two kernels share two
    cores here, and more threads made training several times slower), and a runtime folder for SDL, which
    pygame (Gymnasium's CartPole drawing) asks for and would otherwise complain about inside a page."""
    # Shell cells (`%%bash python -m spinup_lite.run ...`) find this environment's python first, as they do
    # for a reader who activated it, also when this script was started as .venv/bin/python without that.
    bin_dir = os.path.dirname(sys.executable)
    if os.environ.get("PATH", "").split(os.pathsep)[0] != bin_dir:
        os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if not runtime or not os.path.isdir(runtime):
        runtime = REPO_ROOT / "_build" / "xdg-runtime"
        runtime.mkdir(parents=True, exist_ok=True)
        runtime.chmod(0o700)
        os.environ["XDG_RUNTIME_DIR"] = str(runtime)


def slowest_cell(notebook) -> str:
    """"slowest cell N: S s" from the timings nbclient recorded in each code cell's metadata, which it
    removes (the cached notebook stays as it was without them); "" when no cell has them."""
    from datetime import datetime

    slowest = None
    for index, cell in enumerate(notebook.cells):
        timing = cell.get("metadata", {}).pop("execution", None) if cell.cell_type == "code" else None
        if not timing or "iopub.status.busy" not in timing or "iopub.status.idle" not in timing:
            continue
        busy, idle = (datetime.fromisoformat(timing[key].replace("Z", "+00:00"))
                      for key in ("iopub.status.busy", "iopub.status.idle"))
        seconds = (idle - busy).total_seconds()
        if slowest is None or seconds > slowest[1]:
            slowest = (index, seconds)
    return "" if slowest is None else "slowest cell %d: %.0f s" % slowest


def execute_one(path: str, timeout: int) -> tuple[str, str | None, str, float, str]:
    """Run one notebook top to bottom in its own folder. Returns (path, error text or None, the executed
    notebook as JSON, seconds, which cell took longest: see :func:`slowest_cell`).

    nbclient runs without its stand-in for ipywidgets' ``Output`` widget (``widget_registry`` emptied), so
    what an ``interact`` cell draws lands in the cell's own outputs, and the static page shows the figure
    for the controls' default values. The stand-in also sent a message back to the kernel on the shell
    socket for every output it captured, while nbclient was waiting on that same socket for the cell's
    reply; now and then that wait missed the reply and sat until its timeout ran out (300 s of nothing,
    seen on the two pages with ``interact``), after which the notebook went on as if nothing had happened.
    """
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    notebook = nbformat.read(path, as_version=4)
    # A notebook's own metadata may override the two settings, as jupyter-cache's executor allowed before.
    overrides = notebook.metadata.get("execution", {})
    client = NotebookClient(notebook, timeout=overrides.get("timeout", timeout),
                            allow_errors=overrides.get("allow_errors", False), record_timing=True,
                            resources={"metadata": {"path": str(Path(path).parent)}})
    client.widget_registry = {}  # set in __init__, not a trait: see the docstring
    error, start = None, time.time()
    # The kernel writes to this process's stderr; keep what it says but its notice about local TCP, which
    # every kernel prints once and which says nothing about the page.
    with tempfile.TemporaryFile(mode="w+") as kernel_stderr:
        saved = os.dup(2)
        os.dup2(kernel_stderr.fileno(), 2)
        try:
            client.execute()
        except (CellExecutionError, CellTimeoutError) as err:
            error = str(err) or repr(err)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        kernel_stderr.seek(0)
        sys.stderr.write("".join(line for line in kernel_stderr if KERNEL_NOTICE not in line))
    seconds = time.time() - start
    slowest = slowest_cell(notebook)
    return path, error, nbformat.writes(notebook), seconds, slowest


def main(argv=None, repo_root: Path = REPO_ROOT) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("notebooks", nargs="*", help="only these notebooks (default: every chapter's)")
    parser.add_argument("--workers", type=int, default=int(os.environ.get("BOOK_WORKERS", "2")),
                        help="notebooks executed at once (default 2, or $BOOK_WORKERS)")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error("--workers needs 1 or more")
    paths = [Path(p).resolve() for p in args.notebooks] or chapter_notebooks(repo_root)
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        sys.exit("execute.py: error: no such notebook: %s (run `make notebooks` to generate them)" % missing[0])
    check_twins_have_distinct_kernelspecs(paths)
    prepare_environment()
    timeout = int(config(repo_root).get("timeout", 300))
    cache = open_cache(cache_path(repo_root), inputs_fingerprint(repo_root))

    todo = []
    for path in paths:
        try:
            cache.match_cache_notebook(nbformat.read(path, as_version=4))
        except KeyError:
            todo.append(path)
    print(f"{len(paths) - len(todo)} notebook(s) already in the cache, {len(todo)} to execute "
          f"({args.workers} at a time) into {os.path.relpath(cache_path(repo_root), repo_root)}", flush=True)
    failures, start = [], time.time()
    from jupyter_cache.base import CacheBundleIn

    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        # Submitted in order (English first), started in that order as workers come free.
        futures = [pool.submit(execute_one, str(path), timeout) for path in todo]
        for future in as_completed(futures):
            path, error, text, seconds, slowest = future.result()
            name = os.path.relpath(path, repo_root)
            if error is not None:
                failures.append(name)
                print(f"FAILED {name} after {seconds:.0f} s:\n{error}", flush=True)
                continue
            cache.cache_notebook_bundle(CacheBundleIn(nbformat.reads(text, as_version=4), path,
                                                      data={"execution_seconds": seconds}),
                                        check_validity=False, overwrite=True)
            print(f"ok     {name} ({seconds:.0f} s{'; ' + slowest if slowest else ''})", flush=True)
    print(f"{len(todo) - len(failures)} executed, {len(failures)} failed, in {time.time() - start:.0f} s", flush=True)
    if failures:
        print("execute.py: error: %d notebook(s) failed: %s" % (len(failures), ", ".join(failures)), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
