"""Sphinx extension: in CI, execute every notebook cell from scratch.

Locally the book uses Jupyter Book's execution cache (``execute_notebooks: cache`` in _config.yml), so a
rebuild only re-runs the pages whose code changed. In continuous integration we want proof that every
cell still runs *today*, with the installed packages, so when the environment variable ``CI`` is
``true`` (GitHub Actions, GitLab and most CI systems set it) this switches MyST-NB to ``force`` mode,
which ignores the cache and runs every notebook.
"""

from __future__ import annotations

import os

from sphinx.application import Sphinx
from sphinx.config import Config
from sphinx.util import logging

logger = logging.getLogger(__name__)


def running_in_ci() -> bool:
    """True when the ``CI`` environment variable says so (``true``/``1``/``yes``, any case)."""
    return os.environ.get("CI", "").strip().lower() in {"true", "1", "yes"}


def force_execution_in_ci(app: Sphinx, config: Config) -> None:
    if running_in_ci():
        config.nb_execution_mode = "force"
        logger.info("CI=true: executing every notebook from scratch (nb_execution_mode = 'force')")


def setup(app: Sphinx) -> dict:
    # Run before MyST-NB reads its configuration at builder-inited.
    app.connect("config-inited", force_execution_in_ci, priority=100)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
