"""book/_ext/bibtex_plugins.py: pybtex's plugin lookups are answered once, and still answered right."""

from __future__ import annotations

import sys
from pathlib import Path

import pybtex.plugin

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))

import bibtex_plugins  # noqa: E402


def test_each_lookup_reads_the_installed_packages_once_and_finds_the_same_plugins(monkeypatch):
    monkeypatch.setattr(pybtex.plugin, "entry_points", pybtex.plugin.entry_points)   # undone after the test
    before = {name: pybtex.plugin.find_plugin("pybtex.style.formatting", name) for name in ("plain", "unsrt")}
    bibtex_plugins.setup(None)
    bibtex_plugins.setup(None)   # a second setup wraps nothing twice
    cached = pybtex.plugin.entry_points
    assert cached.cache_info().currsize == 0
    for _ in range(3):
        assert {name: pybtex.plugin.find_plugin("pybtex.style.formatting", name) for name in before} == before
    assert cached.cache_info().misses == 2 and cached.cache_info().hits == 4


def test_a_plugin_registered_at_run_time_still_comes_first(monkeypatch):
    monkeypatch.setattr(pybtex.plugin, "entry_points", pybtex.plugin.entry_points)
    bibtex_plugins.setup(None)
    plain = pybtex.plugin.find_plugin("pybtex.style.formatting", "plain")

    class Mine(plain):
        pass

    monkeypatch.setitem(pybtex.plugin._RUNTIME_PLUGINS, "pybtex.style.formatting", {"plain": Mine})
    assert pybtex.plugin.find_plugin("pybtex.style.formatting", "plain") is Mine
