"""The book is built by two Sphinx processes (scripts/book/jupyter_book_jobs.py), which the extensions it loads
allow only with book/_ext/parallel_reading.py: tested on a throw-away Sphinx project with those extensions and
proofs cross-referenced between pages, built strictly (-W) with two processes, with and without it."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
from sphinx.errors import ExtensionError

REPO_ROOT = Path(__file__).resolve().parents[2]
EXTENSIONS = REPO_ROOT / "book" / "_ext"
sys.path.insert(0, str(EXTENSIONS))

import parallel_reading  # noqa: E402

spec = importlib.util.spec_from_file_location("jupyter_book_jobs", REPO_ROOT / "scripts" / "book" /
                                              "jupyter_book_jobs.py")
jupyter_book_jobs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(jupyter_book_jobs)

# Sphinx reads in parallel only when more than five pages are to be read.
PAGES = 8


def write_project(root: Path, with_parallel_reading: bool) -> None:
    """Eight pages, each with a numbered theorem that the next page refers to, under a numbered toctree, and
    the extensions of the book that stopped parallel reading."""
    root.mkdir(parents=True)
    extensions = ["sphinx_proof", "sphinx_multitoc_numbering", "sphinx_jupyterbook_latex"]
    if with_parallel_reading:
        extensions.append("parallel_reading")
    # Each page read appends the reading process's id to readers.txt.
    (root / "conf.py").write_text(f"import os, sys\nsys.path.insert(0, {str(EXTENSIONS)!r})\n"
                                  f"extensions = {extensions!r}\nproject = 'p'\nhtml_theme = 'basic'\n"
                                  "numfig = True\n\n\ndef note_reader(app, docname, source):\n"
                                  f"    with open({str(root / 'readers.txt')!r}, 'a') as f:\n"
                                  "        f.write('%d\\n' % os.getpid())\n\n\n"
                                  "def setup(app):\n    app.connect('source-read', note_reader)\n",
                                  encoding="utf-8")
    names = [f"page{i}" for i in range(PAGES)]
    (root / "index.rst").write_text("Index\n=====\n\n.. toctree::\n   :numbered:\n\n" +
                                    "".join(f"   {name}\n" for name in names), encoding="utf-8")
    for i, name in enumerate(names):
        reference = f"See :prf:ref:`theorem-{i - 1}`.\n" if i else ""
        (root / f"{name}.rst").write_text(
            f"Page {i}\n=======\n\n.. prf:theorem:: Number {i}\n   :label: theorem-{i}\n\n   Statement {i}.\n\n"
            + reference, encoding="utf-8")


def build(source: Path, output: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sphinx", "-W", "-j", "2", "-b", "html", str(source), str(output)],
                          capture_output=True, text=True, timeout=180)


def test_two_processes_read_the_pages_and_the_proofs_are_merged(tmp_path):
    write_project(tmp_path / "src", True)
    result = build(tmp_path / "src", tmp_path / "out")
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    readers = (tmp_path / "src" / "readers.txt").read_text().split()
    assert len(readers) == PAGES + 1 and len(set(readers)) >= 2, readers   # read by more than one process
    # Theorem 3 was read by whichever process read page3; page4's reference to it resolved to its number.
    html = (tmp_path / "out" / "page4.html").read_text(encoding="utf-8")
    assert 'href="page3.html#theorem-3"' in html and "Theorem 4" in html, html[-3000:]


def test_without_it_the_strict_parallel_build_fails(tmp_path):
    write_project(tmp_path / "src", False)
    result = build(tmp_path / "src", tmp_path / "out")
    assert result.returncode != 0
    assert "does not declare if it is safe for parallel reading" in result.stderr, result.stderr[-3000:]


def test_a_domain_that_starts_keeping_data_is_refused_rather_than_merged_into_nothing():
    class Domain:
        name = "prf"

    parallel_reading.merge_empty_domain_data(Domain(), {"page0"}, {"version": 0})   # nothing kept: nothing to do
    with pytest.raises(ExtensionError, match="BOOK_BUILD_JOBS=1"):
        parallel_reading.merge_empty_domain_data(Domain(), {"page0"}, {"version": 0, "objects": {}})


@pytest.mark.parametrize("value, jobs", [(None, 2), ("1", 1), ("3", 3)])
def test_jobs_come_from_the_environment(value, jobs):
    assert jupyter_book_jobs.jobs_from_environment({} if value is None else {"BOOK_BUILD_JOBS": value}) == jobs


@pytest.mark.parametrize("value", ["0", "two", "-1", ""])
def test_a_bad_number_of_jobs_is_a_one_line_error(value):
    with pytest.raises(SystemExit, match="BOOK_BUILD_JOBS must be a whole number of processes, 1 or more"):
        jupyter_book_jobs.jobs_from_environment({"BOOK_BUILD_JOBS": value})


def _sleep_forever():
    import time

    while True:
        time.sleep(1)


def test_a_failed_build_ends_its_reader_processes_and_says_so_in_one_line(monkeypatch, capsys):
    """What a failed parallel read can leave: a child process the interpreter would wait for at exit."""
    import multiprocessing

    children = []

    def failing_build(argv):
        child = multiprocessing.get_context("fork").Process(target=_sleep_forever)
        child.start()
        children.append(child)
        raise RuntimeError("There was an error in building your book.")

    monkeypatch.setattr(jupyter_book_jobs, "main", failing_build)
    sphinx_module = jupyter_book_jobs.jupyter_book.sphinx   # run() sets jobs on it: undone after the test
    monkeypatch.setattr(sphinx_module, "build_sphinx", sphinx_module.build_sphinx)
    assert jupyter_book_jobs.run(["build", "."]) == 1
    children[0].join(timeout=10)
    assert not children[0].is_alive()
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the build failed (RuntimeError" in err and "BOOK_BUILD_JOBS=1" in err, err


def test_a_usage_error_keeps_the_command_lines_own_message(monkeypatch, capsys):
    sphinx_module = jupyter_book_jobs.jupyter_book.sphinx   # run() sets jobs on it: undone after the test
    monkeypatch.setattr(sphinx_module, "build_sphinx", sphinx_module.build_sphinx)
    assert jupyter_book_jobs.run(["build", "--no-such-option"]) == 2
    err = capsys.readouterr().err
    assert "No such option '--no-such-option'" in err and "the build failed" not in err, err
