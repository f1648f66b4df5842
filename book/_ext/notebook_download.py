"""Sphinx extension: offer every chapter as a Jupyter notebook (.ipynb) in the download menu.

The sphinx-book-theme download button lists ``.ipynb`` only for pages whose notebook it has copied
itself, and it does that only when a launch service (Binder, JupyterHub, Colab, ...) is configured. This
book is meant to work offline, so it configures none. This extension does the copy instead: MyST-NB
writes each executed chapter to ``_build/jupyter_execute/<page>.ipynb``; we copy it next to the page's
source under ``_build/html/_sources/`` and tell the theme about it, so the menu offers
``.ipynb`` (with outputs), ``.md`` and ``.pdf``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from sphinx.application import Sphinx
from sphinx.util import logging

logger = logging.getLogger(__name__)


def executed_notebook_path(app: Sphinx, pagename: str) -> Path:
    """Where MyST-NB writes the executed notebook of a page: ``<build>/jupyter_execute/<page>.ipynb``."""
    return Path(app.outdir).parent / "jupyter_execute" / f"{pagename}.ipynb"


def offer_notebook_download(app: Sphinx, pagename: str, templatename: str, context: dict, doctree) -> None:
    """``html-page-context`` handler, run before the theme builds its header buttons."""
    if app.builder.format != "html" or "kernelspec" not in app.env.metadata.get(pagename, {}):
        return  # not a notebook page (e.g. the terminology table has no code)
    notebook = executed_notebook_path(app, pagename)
    if not notebook.is_file():
        logger.warning("no executed notebook at %s to offer for download", notebook, location=pagename)
        return
    target = Path(app.outdir) / "_sources" / f"{pagename}.ipynb"
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(notebook, target)
    context["ipynb_source"] = f"{pagename}.ipynb"


def setup(app: Sphinx) -> dict:
    # sphinx-book-theme adds its header buttons at priority 501; we must fill in ipynb_source first.
    app.connect("html-page-context", offer_notebook_download, priority=400)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
