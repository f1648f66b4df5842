"""Sphinx extension: pybtex looks up each of its plugins once per build, not once per citation.

sphinxcontrib-bibtex asks pybtex for its style plugins for every citation it renders (the course's pages make
over a thousand such lookups), and pybtex answers each one from ``importlib.metadata.entry_points``, which
reads the metadata of every installed distribution again: about 20 ms per lookup in the course's virtual
environment, 1,270 lookups and about a fifth of a one-process build of the course in a profile. The installed distributions do not change
during a build, so this keeps each (group, name) answer. Plugins registered at run time
(``pybtex.plugin.register_plugin``) are still looked up first, as before, since pybtex checks them before it
asks for entry points.
"""

from __future__ import annotations

import functools

import pybtex.plugin


def setup(app) -> dict:
    if not hasattr(pybtex.plugin.entry_points, "cache_info"):   # once, even if the extension is set up again
        pybtex.plugin.entry_points = functools.lru_cache(maxsize=None)(pybtex.plugin.entry_points)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
