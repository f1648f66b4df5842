"""Sphinx extension: the site's own interface text in Chinese on the Chinese pages.

The whole course is one Sphinx project with one global ``language`` (English), so the theme writes its
buttons, tooltips and labels in English on every page. For every page under ``book/zh/`` this extension
swaps them for Chinese while the page is written, so the static HTML is already Chinese (no flash of
English, no JavaScript needed):

* the templates' own strings: the theme calls ``translate(...)`` (sphinx-book-theme) and ``_()``
  (pydata-sphinx-theme, Sphinx); the page's context gets a Chinese version of both. That covers the
  search box, the right-hand "Contents", the previous/next labels, the download, full-screen, colour-mode
  and sidebar buttons' tooltips;
* the labels of hidden code cells ("Show code cell source" / "Hide code cell source", from myst-nb), set
  on the page's doctree;
* a few attributes that Sphinx, myst-nb or a template write in English without asking anyone ("Link to
  this heading", "Toggle primary sidebar", ...): rewritten in the finished HTML of the Chinese pages.

The copy buttons of code cells (sphinx-copybutton) pick their Chinese tooltips themselves from
``<html lang="zh-CN">``, which book/_ext/twin_links.py sets on these pages.

A string missing from ``CHINESE`` falls back to the Chinese catalogues that Sphinx and the two themes ship,
then to the English. The table below comes first so that the course's terms win ("notebook" stays English).
"""

from __future__ import annotations

import functools
import gettext
from pathlib import Path

from docutils import nodes
from sphinx.application import Sphinx

#: The interface strings of the Chinese pages: English as the theme writes it -> Chinese.
CHINESE = {
    # Search
    "Search": "搜索",
    "Search this book...": "搜索本书……",
    "Search...": "搜索……",
    "Search the docs ...": "搜索本书……",
    "Search Results": "搜索结果",
    # The page's own table of contents (right-hand sidebar, and the print version)
    "Contents": "本页目录",
    "On this page": "本页目录",
    # Previous / next
    "previous": "上一页",
    "next": "下一页",
    "previous page": "上一页",
    "next page": "下一页",
    # Header buttons
    "Download this page": "下载本页",
    "Download notebook file": "下载 notebook 文件",
    "Download source file": "下载源文件",
    "Print to PDF": "打印为 PDF",
    "Fullscreen mode": "全屏模式",
    "Color mode": "颜色模式",
    "Light": "浅色",
    "Dark": "深色",
    "System Settings": "跟随系统",
    "Toggle primary sidebar": "显示或隐藏左侧目录",
    "Toggle secondary sidebar": "显示或隐藏本页目录",
    # Navigation landmarks and links
    "Skip to main content": "跳到正文",
    "Back to top": "回到顶部",
    "Site navigation": "站点导航",
    "Section Navigation": "本节导航",
    "Main": "正文",
    "Page": "本页",
    "Index": "索引",
    "By": "作者",
    "Version warning": "版本提示",
    "Link to this heading": "指向本标题的链接",
    "Toggle hidden content": "显示或隐藏内容",
    # myst-nb's labels of hidden cells ("Show code cell {type}", type = source / output / outputs / content)
    "Show code cell source": "显示代码单元的源代码",
    "Hide code cell source": "隐藏代码单元的源代码",
    "Show code cell output": "显示代码单元的输出",
    "Hide code cell output": "隐藏代码单元的输出",
    "Show code cell outputs": "显示代码单元的输出",
    "Hide code cell outputs": "隐藏代码单元的输出",
    "Show code cell content": "显示代码单元的全部内容",
    "Hide code cell content": "隐藏代码单元的全部内容",
}

#: Attributes that Sphinx, myst-nb and the themes write in English without asking gettext (in the page body,
#: or fixed in a template): rewritten in the HTML files of the Chinese pages once the build has written them.
FIXED_ATTRIBUTES = [
    ("title", "Link to this heading"),
    ("aria-label", "Toggle hidden content"),
    ("title", "Toggle primary sidebar"),
    ("title", "Toggle secondary sidebar"),
    ("aria-label", "Download this page"),
    ("aria-label", "Main"),
    ("aria-label", "Page"),
    ("aria-label", "language"),
]
CHINESE["language"] = "语言"

#: Where Sphinx and the themes keep their zh_CN message catalogues: (package, folder, domain).
CATALOGUES = [
    ("sphinx", "locale", "sphinx"),
    ("pydata_sphinx_theme", "locale", "sphinx"),
    ("sphinx_book_theme", "theme/sphinx_book_theme/static/locales", "booktheme"),
]


def page_is_chinese(docname: str) -> bool:
    return docname.startswith("book/zh/")


def shipped_catalogue() -> gettext.NullTranslations:
    """The Chinese catalogues of Sphinx and the themes, chained (the first that knows a string wins)."""
    import importlib

    chained = gettext.NullTranslations()
    for package, folder, domain in CATALOGUES:
        try:
            localedir = Path(importlib.import_module(package).__file__).parent / folder
        except ImportError:
            continue
        for language in ("zh_CN", "zh"):
            try:
                chained.add_fallback(gettext.translation(domain, str(localedir), languages=[language]))
                break
            except OSError:
                continue
    return chained


class ChineseInterface:
    """``gettext`` for the templates of a Chinese page: the course's table, the shipped catalogues, English."""

    def __init__(self) -> None:
        self.catalogue = shipped_catalogue()

    def __call__(self, message, *args, **kwargs) -> str:
        if message is None:
            return message
        message = str(message)  # Sphinx's lazy translations are proxies, not str
        if message in CHINESE:
            return CHINESE[message]
        return self.catalogue.gettext(message)


@functools.lru_cache(maxsize=None)
def chinese_interface() -> ChineseInterface:
    """One instance per build process (the catalogues are read once)."""
    return ChineseInterface()


def translate_hidden_cell_labels(app: Sphinx, doctree: nodes.document, docname: str) -> None:
    """``doctree-resolved``: myst-nb's "Show code cell source" labels, in Chinese on a Chinese page."""
    if not page_is_chinese(docname):
        return
    for node in doctree.findall(nodes.Element):
        for key in ("prompt_show", "prompt_hide"):
            label = node.get(key)
            if isinstance(label, str) and label in CHINESE:
                node[key] = CHINESE[label]


def chinese_page_context(app: Sphinx, pagename: str, templatename: str, context: dict, doctree) -> None:
    """``html-page-context``: the templates of a Chinese page draw their strings from ``CHINESE``."""
    if not page_is_chinese(pagename):
        return
    interface = chinese_interface()
    context["translate"] = interface  # sphinx-book-theme
    context["gettext"] = interface  # `_()` in the pydata-sphinx-theme and Sphinx templates resolves it
    context["theme_search_bar_text"] = CHINESE["Search this book..."]
    context["theme_toc_title"] = CHINESE["Contents"]


def chinese_fixed_attributes(html: str) -> str:
    """The HTML of a Chinese page with the ``FIXED_ATTRIBUTES`` in Chinese."""
    for attribute, english in FIXED_ATTRIBUTES:
        html = html.replace(f'{attribute}="{english}"', f'{attribute}="{CHINESE[english]}"')
    return html


def rewrite_fixed_attributes(app: Sphinx, exception) -> None:
    """``build-finished``: the attributes no template variable controls, in the written Chinese pages."""
    if exception is not None or app.builder.format != "html":
        return
    for docname in sorted(app.env.found_docs):
        if not page_is_chinese(docname):
            continue
        path = Path(app.builder.outdir) / app.builder.get_target_uri(docname)
        if path.suffix != ".html" or not path.is_file():
            continue
        html = path.read_text(encoding="utf-8")
        rewritten = chinese_fixed_attributes(html)
        if rewritten != html:
            path.write_text(rewritten, encoding="utf-8")


def setup(app: Sphinx) -> dict:
    app.connect("doctree-resolved", translate_hidden_cell_labels)
    # After the themes (sphinx-book-theme fills its buttons and search text at priority 500-501).
    app.connect("html-page-context", chinese_page_context, priority=900)
    app.connect("build-finished", rewrite_fixed_attributes)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
