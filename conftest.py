"""Loads the course's notebook plugin for every pytest run in this repository (it acts only with nbval's
``--nbval-lax``/``--nbval``): nbval executes the chapter notebooks and the plugin puts what they produced into
the book's jupyter-cache. See scripts/book/nbval_cache.py."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "scripts" / "book"))
pytest_plugins = ["nbval_cache"]
