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


def build(source: Path, output: Path) -> str:
    """Build the project (html, warnings are errors) and return the landing page's HTML."""
    # A process per build: docutils keeps Sphinx's node classes registered from one app to the next.
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(source), str(output)],
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    return (output / "book" / "index.html").read_text(encoding="utf-8")


def test_the_landing_page_links_only_built_files_and_follows_them(tmp_path):
    source, output, built = tmp_path / "src", tmp_path / "out", tmp_path / "src" / "_build" / "export"
    (source / "book").mkdir(parents=True)
    (source / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(REPO_ROOT / 'book' / '_ext')!r})\n"
        "extensions = ['offline_files']\nroot_doc = 'book/index'\nhtml_theme = 'basic'\n"
        "exclude_patterns = ['_build']\n", encoding="utf-8")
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
