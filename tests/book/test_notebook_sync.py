"""The committed notebooks/ must match the book's chapters (regenerate with `make notebooks`).

jupytext.toml pairs book/<lang>/<name>.md with notebooks/<lang>/<name>.ipynb. These tests read each
chapter with jupytext, independently of scripts/book/make_notebooks.py, and compare it cell by cell
(type and source) with the committed notebook, which must also carry no outputs.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import jupytext
import nbformat
import pytest
from jupytext.config import load_jupytext_config
from jupytext.paired_paths import paired_paths

REPO_ROOT = Path(__file__).resolve().parents[2]
LANGUAGES = ("en", "zh")
CHAPTERS = sorted(path.relative_to(REPO_ROOT) for lang in LANGUAGES for path in (REPO_ROOT / "book" / lang).glob("*.md"))
MAKE_NOTEBOOKS = REPO_ROOT / "scripts" / "book" / "make_notebooks.py"


def committed_notebook(chapter: Path) -> Path:
    """book/en/about.md -> notebooks/en/about.ipynb (the layout the tests expect, not asked from jupytext)."""
    return REPO_ROOT / "notebooks" / chapter.parent.name / f"{chapter.stem}.ipynb"


def cells_of(notebook) -> list[tuple[str, str]]:
    return [(cell.cell_type, cell.source) for cell in notebook.cells]


def test_there_are_chapters():
    assert CHAPTERS, "no chapters under book/en or book/zh"


@pytest.mark.parametrize("chapter", CHAPTERS, ids=str)
def test_jupytext_config_pairs_chapter_with_its_notebook(chapter):
    source = REPO_ROOT / chapter
    config = load_jupytext_config(str(source))
    assert config is not None, "jupytext.toml is missing or not found from the chapter's folder"
    formats = config.default_formats(str(source))
    paired = {Path(path) for path, _ in paired_paths(str(source), "md:myst", formats)}
    assert committed_notebook(chapter) in paired, f"jupytext does not pair {chapter} with notebooks/"


@pytest.mark.parametrize("chapter", CHAPTERS, ids=str)
def test_committed_notebook_matches_chapter(chapter):
    notebook_path = committed_notebook(chapter)
    assert notebook_path.is_file(), f"{notebook_path.relative_to(REPO_ROOT)} is missing: run `make notebooks`"
    committed = nbformat.read(notebook_path, as_version=4)
    nbformat.validate(committed)
    expected = jupytext.read(REPO_ROOT / chapter)
    assert cells_of(committed) == cells_of(expected), (
        f"{notebook_path.relative_to(REPO_ROOT)} is out of sync with {chapter}: run `make notebooks`"
    )
    assert committed.metadata.get("kernelspec", {}).get("name") == "python3"


@pytest.mark.parametrize("chapter", CHAPTERS, ids=str)
def test_committed_notebook_has_no_outputs(chapter):
    committed = nbformat.read(committed_notebook(chapter), as_version=4)
    for index, cell in enumerate(committed.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, f"cell {index} has outputs: commit it clean"


def test_no_notebook_without_a_chapter():
    notebooks = {p.relative_to(REPO_ROOT) for lang in LANGUAGES for p in (REPO_ROOT / "notebooks" / lang).glob("*.ipynb")}
    expected = {committed_notebook(chapter).relative_to(REPO_ROOT) for chapter in CHAPTERS}
    assert notebooks == expected, f"notebooks without a chapter: {sorted(map(str, notebooks - expected))}"


def run_make_notebooks(root: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(MAKE_NOTEBOOKS), "--root", str(root), *extra],
        capture_output=True, text=True, timeout=120,
    )


def test_generator_in_a_fresh_copy_reproduces_the_committed_notebooks(tmp_path):
    """Regenerate from scratch in a temporary copy: the files must equal the committed ones byte for byte."""
    shutil.copytree(REPO_ROOT / "book", tmp_path / "book", ignore=shutil.ignore_patterns("_vendor", "_build"))
    shutil.copy(REPO_ROOT / "jupytext.toml", tmp_path / "jupytext.toml")
    result = run_make_notebooks(tmp_path)
    assert result.returncode == 0, result.stderr
    for chapter in CHAPTERS:
        generated = tmp_path / committed_notebook(chapter).relative_to(REPO_ROOT)
        assert generated.read_bytes() == committed_notebook(chapter).read_bytes(), f"{chapter}: regenerate notebooks"


def test_generator_check_mode_reports_a_stale_notebook(tmp_path):
    # Two twin chapters are enough to exercise the generator (converting all of them took half a minute).
    for language in LANGUAGES:
        (tmp_path / "book" / language).mkdir(parents=True)
        shutil.copy(REPO_ROOT / "book" / language / CHAPTERS[0].name, tmp_path / "book" / language)
    shutil.copy(REPO_ROOT / "jupytext.toml", tmp_path / "jupytext.toml")
    assert run_make_notebooks(tmp_path).returncode == 0
    assert run_make_notebooks(tmp_path, "--check").returncode == 0

    edited = tmp_path / CHAPTERS[0]
    edited.write_text(edited.read_text(encoding="utf-8") + "\nOne more sentence.\n", encoding="utf-8")
    result = run_make_notebooks(tmp_path, "--check")
    assert result.returncode == 1
    assert "out of date" in result.stderr and CHAPTERS[0].stem in result.stderr
