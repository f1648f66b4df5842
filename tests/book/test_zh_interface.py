"""book/_ext/zh_interface.py: the site's interface text is Chinese on the Chinese pages, English elsewhere.

Tested on a throw-away Sphinx project (the basic theme, whose templates ask gettext like the book's theme
does); the book's own theme is checked in a browser by scripts/book/browser_check.py.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
EXTENSIONS = REPO_ROOT / "book" / "_ext"
sys.path.insert(0, str(EXTENSIONS))

import zh_interface  # noqa: E402


def test_every_fixed_attribute_has_its_chinese():
    for _, english in zh_interface.FIXED_ATTRIBUTES:
        assert any("\u4e00" <= char <= "\u9fff" for char in zh_interface.CHINESE[english]), english


def test_the_interface_falls_back_to_english():
    interface = zh_interface.ChineseInterface()
    assert interface("next") == "下一页"
    assert interface("Contents") == "本页目录"
    assert interface("no theme has this string") == "no theme has this string"


def test_chinese_pages_get_the_chinese_interface(tmp_path):
    source, output = tmp_path / "src", tmp_path / "out"
    source.mkdir()
    (source / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(EXTENSIONS)!r})\n"
        "extensions = ['twin_links', 'zh_interface']\nproject = 'twins'\nhtml_theme = 'basic'\n",
        encoding="utf-8",
    )
    (source / "index.rst").write_text("Index\n=====\n\n.. toctree::\n\n   book/en/a\n   book/zh/a\n", encoding="utf-8")
    for language, title in (("en", "About"), ("zh", "关于")):
        page = source / "book" / language / "a.rst"
        page.parent.mkdir(parents=True)
        page.write_text(f"{title}\n{'=' * 8}\n\nSection\n-------\n\nText.\n", encoding="utf-8")
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(source), str(output)],
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    english = (output / "book/en/a.html").read_text(encoding="utf-8")
    chinese = (output / "book/zh/a.html").read_text(encoding="utf-8")
    # Sphinx writes the heading links into the body; the basic theme's search box asks gettext.
    assert 'title="Link to this heading"' in english and 'title="指向本标题的链接"' in chinese
    assert 'title="Link to this heading"' not in chinese
    assert 'value="Go"' in english or "Quick search" in english
    assert "搜索" in chinese and "Quick search" not in chinese
    assert '<html lang="zh-CN"' in chinese
