"""The landing page's links to the offline files (book/_ext/offline_files.py), on a throw-away Sphinx project.

The page must link exactly the files `make pdf epub` has built, each copied into the site so that the link
resolves, name the command while any is missing, and follow the files on the next (incremental) build.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))

MISSING = "Not built yet: run "  # the note's start, before the commands (which HTML splits into words)
ALL = [f"spinup-lite-{language}.{extension}" for language in ("en", "zh") for extension in ("pdf", "epub")]


def build(source: Path, output: Path, jobs: int = 1) -> str:
    """Build the project (html, warnings are errors) and return the landing page's HTML."""
    # A process per build: docutils keeps Sphinx's node classes registered from one app to the next.
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-j", str(jobs), "-b", "html", str(source),
                             str(output)], capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    return (output / "book" / "index.html").read_text(encoding="utf-8")


def write_conf(source: Path) -> None:
    """conf.py of a project whose landing page is book/index, with the extension."""
    (source / "book").mkdir(parents=True)
    (source / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(REPO_ROOT / 'book' / '_ext')!r})\n"
        "extensions = ['offline_files']\nroot_doc = 'book/index'\nhtml_theme = 'basic'\n"
        "exclude_patterns = ['_build']\n", encoding="utf-8")


def test_the_landing_page_links_only_built_files_and_follows_them(tmp_path):
    source, output, built = tmp_path / "src", tmp_path / "out", tmp_path / "src" / "_build" / "export"
    write_conf(source)
    (source / "book" / "index.rst").write_text("Home\n====\n\n.. offline-files::\n", encoding="utf-8")

    built.mkdir(parents=True)
    (built / "spinup-lite-zh.epub").write_bytes(b"x" * 2_500_000)
    (built / "spinup-lite-en.pdf").write_bytes(b"%PDF")
    page = build(source, output)
    assert 'href="../downloads/spinup-lite-zh.epub"' in page and "EPUB (2.5 MB)" in page
    assert 'href="../downloads/spinup-lite-en.pdf"' in page and "spinup-lite-zh.pdf" not in page
    assert MISSING in page, "two files are missing: the page must say how to build them"
    assert sorted(path.name for path in (output / "downloads").iterdir()) == ["spinup-lite-en.pdf",
                                                                              "spinup-lite-zh.epub"]

    for name in ALL:
        (built / name).write_bytes(b"%PDF-or-zip")
    page = build(source, output)
    assert all(f'href="../downloads/{name}"' in page for name in ALL) and MISSING not in page
    assert sorted(path.name for path in (output / "downloads").iterdir()) == sorted(ALL)

    for name in ALL:
        (built / name).unlink()
    page = build(source, output)
    assert "downloads/" not in page and not list((output / "downloads").glob("*")), "stale links or copies"
    assert MISSING in page


def test_a_build_that_reads_on_two_cores_copies_the_files_too(tmp_path):
    """As the book is built (scripts/book/jupyter_book_jobs.py): the page is read in another process, whose
    record of the files the main process must get, or it copies nothing and the links are broken."""
    source, output, built = tmp_path / "src", tmp_path / "out", tmp_path / "src" / "_build" / "export"
    write_conf(source)
    pages = [f"page{i}" for i in range(7)]   # Sphinx reads in parallel only when more than five pages are to read
    (source / "book" / "index.rst").write_text("Home\n====\n\n.. offline-files::\n\n.. toctree::\n\n" +
                                               "".join(f"   {name}\n" for name in pages), encoding="utf-8")
    for name in pages:
        (source / "book" / f"{name}.rst").write_text(f"{name}\n{'=' * len(name)}\n\nText.\n", encoding="utf-8")
    built.mkdir(parents=True)
    (built / "spinup-lite-zh.epub").write_bytes(b"x" * 1000)
    page = build(source, output, jobs=2)
    assert 'href="../downloads/spinup-lite-zh.epub"' in page
    assert [path.name for path in (output / "downloads").iterdir()] == ["spinup-lite-zh.epub"]
