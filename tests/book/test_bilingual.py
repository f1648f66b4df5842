"""The bilingual rule: every chapter exists in English and Chinese, with the same shape.

Twins (book/en/NAME.md and book/zh/NAME.md) must have
* the same headings: same number, same levels, in the same order (the text is translated, of course);
* byte-identical code cells (same count, order and source), so both notebooks compute the same thing;
* identical fenced code blocks (the shell commands a reader copies), for the same reason;
and both must be listed in _toc.yml, in the same order within their language part.
"""

from __future__ import annotations

from pathlib import Path

import jupytext
import pytest
import yaml
from markdown_it import MarkdownIt

REPO_ROOT = Path(__file__).resolve().parents[2]
BOOK = REPO_ROOT / "book"
LANGUAGES = ("en", "zh")


def chapter_names(language: str) -> set[str]:
    return {path.stem for path in (BOOK / language).glob("*.md")}


ALL_CHAPTERS = sorted(chapter_names("en") | chapter_names("zh"))


def markdown_tokens(chapter: Path):
    """Block tokens of every Markdown cell of a chapter (code cells are not Markdown)."""
    parser = MarkdownIt("commonmark")
    notebook = jupytext.read(chapter)
    for cell in notebook.cells:
        if cell.cell_type == "markdown":
            yield from parser.parse(cell.source)


def heading_levels(chapter: Path) -> list[int]:
    """Levels of the headings in order, e.g. [1, 2, 2, 3, 2] (fenced code is not mistaken for headings)."""
    return [int(token.tag[1:]) for token in markdown_tokens(chapter) if token.type == "heading_open"]


def code_cells(chapter: Path) -> list[str]:
    return [cell.source for cell in jupytext.read(chapter).cells if cell.cell_type == "code"]


def fenced_blocks(chapter: Path) -> list[tuple[str, str]]:
    """(language, content) of every fenced code block in the Markdown text, e.g. ("bash", "pip ...")."""
    # An {eval-rst} block holds the English page's autodoc (prose, from the docstrings); its Chinese twin is a
    # table of arguments, checked against the signature by test_argument_tables.py instead.
    return [(token.info.strip(), token.content) for token in markdown_tokens(chapter)
            if token.type == "fence" and token.info.strip() != "{eval-rst}"]


def toc_chapters_by_language() -> dict[str, list[str]]:
    """Chapter names per language folder, in the order _toc.yml lists them."""
    toc = yaml.safe_load((REPO_ROOT / "_toc.yml").read_text(encoding="utf-8"))
    listed = {language: [] for language in LANGUAGES}
    for part in toc.get("parts", []):
        for entry in part.get("chapters", []):
            parts = entry["file"].split("/")
            if len(parts) == 3 and parts[0] == "book" and parts[1] in LANGUAGES:
                listed[parts[1]].append(parts[2])
    return listed


def test_there_are_chapters():
    assert ALL_CHAPTERS, "no chapters found under book/en or book/zh"


@pytest.mark.parametrize("name", ALL_CHAPTERS)
def test_chapter_exists_in_both_languages(name):
    missing = [language for language in LANGUAGES if not (BOOK / language / f"{name}.md").is_file()]
    assert not missing, f"book/{missing[0]}/{name}.md is missing: every chapter needs an en and a zh version"


def test_toc_lists_the_same_chapters_in_the_same_order():
    listed = toc_chapters_by_language()
    assert listed["en"] == listed["zh"], "_toc.yml must list the en and zh chapters in the same order"
    assert sorted(listed["en"]) == ALL_CHAPTERS, "_toc.yml must list every chapter under book/en and book/zh"


@pytest.mark.parametrize("name", ALL_CHAPTERS)
def test_same_heading_structure(name):
    english, chinese = (heading_levels(BOOK / language / f"{name}.md") for language in LANGUAGES)
    assert english, f"book/en/{name}.md has no headings"
    assert english == chinese, f"{name}: heading levels differ: en {english} vs zh {chinese}"
    assert english[0] == 1 and english.count(1) == 1, f"{name}: a chapter starts with exactly one # title"


@pytest.mark.parametrize("name", ALL_CHAPTERS)
def test_identical_code_cells(name):
    english, chinese = (code_cells(BOOK / language / f"{name}.md") for language in LANGUAGES)
    assert len(english) == len(chinese), f"{name}: {len(english)} code cells in en, {len(chinese)} in zh"
    for index, (en_source, zh_source) in enumerate(zip(english, chinese)):
        assert en_source == zh_source, f"{name}: code cell {index} differs between en and zh"


@pytest.mark.parametrize("name", ALL_CHAPTERS)
def test_identical_fenced_code_blocks(name):
    english, chinese = (fenced_blocks(BOOK / language / f"{name}.md") for language in LANGUAGES)
    assert english == chinese, f"{name}: the fenced code blocks (shell commands) differ between en and zh"


@pytest.mark.parametrize("language", LANGUAGES)
@pytest.mark.parametrize("name", ALL_CHAPTERS)
def test_chapter_is_an_executable_notebook(name, language):
    """MyST-NB only executes a Markdown file whose front matter names a kernel."""
    notebook = jupytext.read(BOOK / language / f"{name}.md")
    assert notebook.metadata.get("kernelspec", {}).get("name") == "python3", (
        f"book/{language}/{name}.md needs the jupytext/kernelspec front matter of the other chapters"
    )


def test_helpers_ignore_comments_in_code(tmp_path):
    """Guard the helpers themselves: '#' lines inside a fence or a code cell are not headings."""
    chapter = tmp_path / "sample.md"
    chapter.write_text(
        "---\nkernelspec:\n  name: python3\n  display_name: Python 3\n---\n\n"
        "# Title\n\n```bash\n# not a heading\necho hi\n```\n\n"
        "```{code-cell} ipython3\n# not a heading either\nx = 1\n```\n\n## Section\n",
        encoding="utf-8",
    )
    assert heading_levels(chapter) == [1, 2]
    assert code_cells(chapter) == ["# not a heading either\nx = 1"]
    assert fenced_blocks(chapter) == [("bash", "# not a heading\necho hi\n")]
