"""The small Sphinx extensions under book/_ext/, tested on a throw-away three-page Sphinx project."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
EXTENSIONS = REPO_ROOT / "book" / "_ext"
sys.path.insert(0, str(EXTENSIONS))

import twin_links  # noqa: E402


@pytest.mark.parametrize(
    "docname, twin",
    [
        ("book/en/about", "book/zh/about"),
        ("book/zh/installation", "book/en/installation"),
        ("book/en/algorithms/ppo", "book/zh/algorithms/ppo"),
        ("book/index", None),
        ("book/terminology", None),
        ("en/about", None),
    ],
)
def test_twin_docname(docname, twin):
    assert twin_links.twin_docname(docname) == twin


def write_project(root: Path, pages: dict[str, str]) -> None:
    """A minimal Sphinx project: conf.py loading twin_links, an index with a toctree, and the pages."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(EXTENSIONS)!r})\n"
        "extensions = ['twin_links']\nproject = 'twins'\nhtml_theme = 'basic'\n",
        encoding="utf-8",
    )
    toctree = "\n".join(f"   {name}" for name in pages)
    (root / "index.rst").write_text(f"Index\n=====\n\n.. toctree::\n\n{toctree}\n", encoding="utf-8")
    for name, title in pages.items():
        path = root / f"{name}.rst"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"{title}\n{'=' * len(title) * 2}\n\nText.\n", encoding="utf-8")


def build(source: Path, output: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(source), str(output)],
        capture_output=True, text=True, timeout=180,
    )


@pytest.fixture(scope="module")
def built_twins(tmp_path_factory):
    """One strict build shared by the two tests that read a good project: the pages ``about`` (twin links)
    and ``a``, ``b`` (previous/next links), in both languages, in this toctree order. zh/a still comes right
    after en/b, so the previous/next test sees the cross-language neighbours it checks for. One Sphinx run
    instead of two (each is an interpreter start and a Sphinx import)."""
    root = tmp_path_factory.mktemp("twins")
    source, output = root / "src", root / "out"
    write_project(source, {"book/en/about": "About", "book/zh/about": "关于",
                           "book/en/a": "A", "book/en/b": "B", "book/zh/a": "甲", "book/zh/b": "乙"})
    result = build(source, output)
    assert result.returncode == 0, result.stderr
    return output


def test_pages_link_to_their_twins(built_twins):
    output = built_twins
    english = (output / "book/en/about.html").read_text(encoding="utf-8")
    chinese = (output / "book/zh/about.html").read_text(encoding="utf-8")
    assert 'href="../zh/about.html"' in english and "阅读中文版" in english
    assert 'href="../en/about.html"' in chinese and "Read in English" in chinese
    assert '<html lang="zh-CN"' in chinese and '<html lang="en"' in english
    # The banner comes before the page title.
    assert english.index("twin-language-link") < english.index("<h1")
    # Shared pages get no banner.
    assert "twin-language-link" not in (output / "index.html").read_text(encoding="utf-8").split("<body")[1]


def test_missing_twin_fails_a_strict_build(tmp_path):
    source, output = tmp_path / "src", tmp_path / "out"
    write_project(source, {"book/en/about": "About", "book/en/lonely": "Lonely", "book/zh/about": "关于"})
    result = build(source, output)
    assert result.returncode != 0
    assert "book/zh/lonely" in result.stderr and "no twin" in result.stderr


def test_previous_next_links_stay_within_one_language(built_twins):
    output = built_twins
    last_english = (output / "book/en/b.html").read_text(encoding="utf-8")
    first_chinese = (output / "book/zh/a.html").read_text(encoding="utf-8")
    # Without the extension, the toctree order would make zh/a the "next" page of en/b.
    assert 'href="../zh/a.html"' not in last_english
    assert 'href="../en/b.html"' not in first_chinese
    # Within a language the links remain: en/a -> next -> en/b.
    assert 'href="b.html"' in (output / "book/en/a.html").read_text(encoding="utf-8")


