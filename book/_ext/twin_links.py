"""Sphinx extension: link every chapter to its twin page in the other language.

The course is written twice, once per language, with the same file names::

    book/en/installation.md   <->   book/zh/installation.md

For every page under ``book/en/`` or ``book/zh/`` this extension

* puts a small banner above the page title with a link to the twin page ("阅读中文版" on English pages,
  "Read in English" on Chinese pages), so nobody has to write those links by hand;
* sets the page's ``<html lang=...>`` to the language it is written in (Sphinx has only one global
  ``language``), which helps screen readers, fonts and search engines;
* hides the "previous" / "next" buttons where they would cross from one language into the other (the
  table of contents lists all English chapters, then all Chinese ones);
* adds a script that hides the other language's parts of the sidebar on every language page;
* warns when a page has no twin. The book is built with ``-W``, so a missing translation fails the build.

Pages outside the two language folders (the landing page, the terminology table) get no banner.
"""

from __future__ import annotations

from html import escape

from sphinx.application import Sphinx
from sphinx.util import logging

logger = logging.getLogger(__name__)

#: Folder (relative to the source root) that holds one sub-folder per language.
BOOK_FOLDER = "book"

#: For each language folder: the folder of its twin, the banner text pointing there, and the
#: language tags of this page and of the twin (BCP 47, as used by ``lang`` and ``hreflang``).
LANGUAGES = {
    "en": {"twin": "zh", "link_text": "阅读中文版 →", "lang": "en", "twin_lang": "zh-CN"},
    "zh": {"twin": "en", "link_text": "Read in English →", "lang": "zh-CN", "twin_lang": "en"},
}


def page_language(docname: str) -> str | None:
    """Return the language folder ("en" or "zh") of a document, or None for shared pages.

    ``docname`` is Sphinx's document name: the path without suffix, with ``/`` separators,
    e.g. ``"book/en/about"``.
    """
    parts = docname.split("/")
    if len(parts) >= 3 and parts[0] == BOOK_FOLDER and parts[1] in LANGUAGES:
        return parts[1]
    return None


def twin_docname(docname: str) -> str | None:
    """Return the document name of the twin page, e.g. ``book/en/about`` -> ``book/zh/about``."""
    language = page_language(docname)
    if language is None:
        return None
    parts = docname.split("/")
    parts[1] = LANGUAGES[language]["twin"]
    return "/".join(parts)


def warn_about_missing_twins(app: Sphinx, env) -> None:
    """After all pages are read: every language page must have its twin in the build."""
    for docname in sorted(env.found_docs):
        twin = twin_docname(docname)
        if twin is not None and twin not in env.found_docs:
            logger.warning(
                "page %r has no twin %r in the other language; write it (same file name) and list "
                "it in _toc.yml",
                docname,
                twin,
                location=docname,
                type="twin_links",
                subtype="missing",  # the one-language PDF and EPUB builds suppress it (scripts/book/export.py)
            )


def twin_banner_html(link_text: str, href: str, twin_lang: str) -> str:
    """The HTML of the language banner placed above the page title."""
    return (
        '<div class="twin-language-link" role="navigation" aria-label="language">'
        f'<a class="twin-language-link__anchor" href="{escape(href)}" hreflang="{twin_lang}" '
        f'lang="{twin_lang}">{escape(link_text)}</a>'
        "</div>\n"
    )


def drop_cross_language_neighbours(app: Sphinx, pagename: str, context: dict) -> None:
    """Remove the previous/next links of a language page that lead to a page of the other language."""
    language = page_language(pagename)
    # The HTML builder works out [parent, previous, next] for every page from the toctree.
    relations = getattr(app.builder, "relations", {}).get(pagename)
    if language is None or not relations:
        return
    _, previous_doc, next_doc = relations
    crosses = {doc for doc in (previous_doc, next_doc) if doc and page_language(doc) not in (None, language)}
    if previous_doc in crosses:
        context["prev"] = None
    if next_doc in crosses:
        context["next"] = None
    # Simpler themes draw the same links from `rellinks`: (docname, title, accesskey, text) tuples.
    if "rellinks" in context:
        context["rellinks"] = [link for link in context["rellinks"] if link[0] not in crosses]


def add_twin_link(app: Sphinx, pagename: str, templatename: str, context: dict, doctree) -> None:
    """``html-page-context`` handler: prepend the banner to the body of every language page."""
    drop_cross_language_neighbours(app, pagename, context)
    language = page_language(pagename)
    twin = twin_docname(pagename)
    if language is None or twin not in app.env.found_docs or "body" not in context:
        return
    settings = LANGUAGES[language]
    href = app.builder.get_relative_uri(pagename, twin)
    context["body"] = twin_banner_html(settings["link_text"], href, settings["twin_lang"]) + context["body"]
    context["language"] = settings["lang"]


def setup(app: Sphinx) -> dict:
    app.connect("env-check-consistency", warn_about_missing_twins)
    app.connect("html-page-context", add_twin_link)
    app.add_css_file("twin-links.css")
    # The sidebar of a language page lists only that language's chapters (book/_static/language-sidebar.js).
    app.add_js_file("language-sidebar.js")
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
