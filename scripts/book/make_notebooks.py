"""Generate notebooks/<lang>/<chapter>.ipynb from the book's MyST Markdown chapters.

The chapters under book/en/ and book/zh/ are the source of truth. jupytext.toml pairs each of them with a
notebook (``book///md:myst,notebooks///ipynb``), and this script asks jupytext for that pairing rather
than hard-coding the folders. The notebooks are written without outputs, with cell ids derived from the
cell position and content so that regenerating an unchanged chapter gives a byte-identical file (no
noise in git diffs).

Usage (from the repository root)::

    python scripts/book/make_notebooks.py            # write/refresh every notebook
    python scripts/book/make_notebooks.py --check    # exit 1 if any notebook is missing or out of date
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import jupytext
import nbformat
from jupytext.config import load_jupytext_config
from jupytext.paired_paths import paired_paths

REPO_ROOT = Path(__file__).resolve().parents[2]
LANGUAGE_FOLDERS = ("en", "zh")


def chapter_sources(repo_root: Path = REPO_ROOT) -> list[Path]:
    """Every chapter file: book/en/*.md and book/zh/*.md, sorted."""
    return sorted(path for language in LANGUAGE_FOLDERS for path in (repo_root / "book" / language).glob("*.md"))


def paired_notebook_path(chapter: Path) -> Path:
    """The .ipynb that jupytext.toml pairs with a chapter, e.g. book/en/about.md -> notebooks/en/about.ipynb."""
    config = load_jupytext_config(str(chapter))
    if config is None or not config.formats:
        raise SystemExit(f"no jupytext pairing configuration applies to {chapter}; is jupytext.toml missing?")
    formats = config.default_formats(str(chapter))
    for path, fmt in paired_paths(str(chapter), "md:myst", formats):
        if fmt["extension"] == ".ipynb":
            return Path(path)
    raise SystemExit(f"jupytext.toml pairs {chapter} with no .ipynb file")


def chapter_as_notebook(chapter: Path) -> nbformat.NotebookNode:
    """Read a chapter with jupytext and return it as a notebook without outputs and with stable cell ids."""
    notebook = jupytext.read(chapter)
    # The translation-drift record of a Chinese chapter (book/_ext/translation_drift.py) is for the book's
    # maintainers, and renewing it must not rewrite 27 notebooks.
    notebook.metadata.pop("en_prose_sha256", None)
    for index, cell in enumerate(notebook.cells):
        digest = hashlib.sha1(f"{cell.cell_type}\n{cell.source}".encode("utf-8")).hexdigest()[:8]
        cell.id = f"c{index:02d}-{digest}"
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    return notebook


def notebook_text(notebook: nbformat.NotebookNode) -> str:
    """The exact text jupytext writes for an .ipynb file."""
    return jupytext.writes(notebook, fmt="ipynb")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only report notebooks that are out of date")
    parser.add_argument("--root", type=Path, default=REPO_ROOT, help="repository root (default: this repository)")
    args = parser.parse_args(argv)
    root = args.root.resolve()

    stale = []
    for chapter in chapter_sources(root):
        target = paired_notebook_path(chapter)
        expected = notebook_text(chapter_as_notebook(chapter))
        current = target.read_text(encoding="utf-8") if target.exists() else None
        if current == expected:
            continue
        if args.check:
            stale.append(target)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(expected, encoding="utf-8")
            print(f"wrote {target.relative_to(root)}")

    # A notebook whose chapter was deleted or renamed would linger and mislead readers.
    expected_targets = {paired_notebook_path(chapter) for chapter in chapter_sources(root)}
    existing = {path for language in LANGUAGE_FOLDERS for path in (root / "notebooks" / language).glob("*.ipynb")}
    orphans = sorted(existing - expected_targets)
    if args.check:
        for path in stale:
            print(f"out of date: {path.relative_to(root)} (run `make notebooks`)", file=sys.stderr)
        for path in orphans:
            print(f"no chapter for: {path.relative_to(root)} (delete it)", file=sys.stderr)
        return 1 if stale or orphans else 0
    for path in orphans:
        path.unlink()
        print(f"removed {path.relative_to(root)} (its chapter no longer exists)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
