"""The EPUB's reading order without a dangling entry: Sphinx's epub builder (8.x) prefixes every table-of-
contents link with the root document's folder but never normalises the result, so with the root at
``book/zh/about`` the link to ``book/terminology`` becomes ``book/zh/../terminology.xhtml``. That name is no
file of the book, so the spine got an ``itemref`` whose ``idref`` has no manifest item (epubcheck rejects
such a book, and some readers stop at it), while the page itself was listed again at the end as a non-linear
extra. Here each link is normalised (``posixpath.normpath``, the ``#fragment`` kept) right after Sphinx
collects them, so the page takes its place in the reading order under its real name.

Loaded only by the exports (scripts/book/export.py). tests/book/test_exports.py checks that every spine entry
of the EPUBs it builds has its manifest item.
"""

from __future__ import annotations

import posixpath


def normalised(refuri: str) -> str:
    """``book/zh/../terminology.xhtml#x`` -> ``book/terminology.xhtml#x``; other links unchanged."""
    target, hash_mark, fragment = refuri.partition("#")
    return posixpath.normpath(target) + hash_mark + fragment


def _normalise_toc_links(app) -> None:
    builder = app.builder
    if not hasattr(builder, "get_toc"):
        return                       # not an epub builder
    collect = builder.get_toc

    def get_toc() -> None:
        collect()
        for item in builder.refnodes:
            item["refuri"] = normalised(item["refuri"])

    builder.get_toc = get_toc


def setup(app):
    app.connect("builder-inited", _normalise_toc_links)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
