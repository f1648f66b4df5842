"""Sphinx extension: the ``{offline-files}`` directive, the landing page's links to the PDF and EPUB files.

The four files (PDF and EPUB, English and Chinese) are built by ``make pdf`` / ``make epub``
(scripts/book/export.py, into _build/export/), not by ``make book``: building them takes minutes more than
the site. So the site links only the files that exist when it is built: the directive writes a link (with
the file's size) for each file found in _build/export/, which the build then copies to ``downloads/`` of
the site, and names the command for the others. Every link of the built site therefore resolves, and a
reader who has not built the files is told how, instead of finding broken links.

The page holding the directive is read again whenever the set of built files changes (``env-get-outdated``),
so ``make pdf epub`` followed by ``make book`` adds the links.
"""

from __future__ import annotations

import posixpath
import shutil
from pathlib import Path

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

LANGUAGES = {"en": "English", "zh": "简体中文"}
FORMATS = ("pdf", "epub")
SITE_FOLDER = "downloads"  # in the built site, beside book/
# What the page says while some files are missing; the commands set as code.
MISSING = ["Not built yet: run ", "make pdf epub", ", then ", "make book", " (see Installation) · 尚未生成：先运行 ",
           "make pdf epub", "，再运行 ", "make book", "（见《安装》）"]


def file_name(language: str, extension: str) -> str:
    """As scripts/book/export.py names them."""
    return f"spinup-lite-{language}.{extension}"


def built_files(folder: Path) -> dict[str, tuple[int, int]]:
    """{file name: (size in bytes, modification time in ns)} of the offline files present in ``folder``."""
    found = {}
    for language in LANGUAGES:
        for extension in FORMATS:
            path = folder / file_name(language, extension)
            if path.is_file():
                found[path.name] = (path.stat().st_size, path.stat().st_mtime_ns)
    return found


def export_folder(app) -> Path:
    return Path(app.srcdir) / app.config.offline_files_folder


class OfflineFiles(SphinxDirective):
    """A list, one item per language, with a link per built file; the command to run for the others."""

    def run(self):
        files = built_files(export_folder(self.env.app))
        self.env.offline_files_docs = getattr(self.env, "offline_files_docs", set()) | {self.env.docname}
        self.env.offline_files_built = files
        here = posixpath.dirname(self.env.docname)
        items = nodes.bullet_list()
        for language, label in LANGUAGES.items():
            paragraph = nodes.paragraph("", f"{label}: ")
            for index, extension in enumerate(FORMATS):
                if index:
                    paragraph += nodes.Text(" · ")
                name = file_name(language, extension)
                text = extension.upper()
                if name in files:
                    uri = posixpath.relpath(f"{SITE_FOLDER}/{name}", here or ".")
                    paragraph += nodes.reference("", f"{text} ({files[name][0] / 1e6:.1f} MB)", refuri=uri,
                                                 classes=["offline-file"])
                else:
                    paragraph += nodes.Text(text)
            items += nodes.list_item("", paragraph)
        result = [items]
        if len(files) < len(LANGUAGES) * len(FORMATS):
            note = nodes.paragraph(classes=["offline-files-missing"])
            for index, piece in enumerate(MISSING):  # text and commands in turn
                note += nodes.literal(piece, piece) if index % 2 else nodes.Text(piece)
            result.append(note)
        return result


def outdated(app, env, added, changed, removed):
    """The pages with the directive, when the built files are not those they were written with."""
    if getattr(env, "offline_files_built", None) != built_files(export_folder(app)):
        return sorted(getattr(env, "offline_files_docs", set()) - set(removed))
    return []


def copy_files(app, exception) -> None:
    """Into the site's downloads/: exactly the files the pages link (the site's own builders only)."""
    if exception is not None or app.builder.name not in ("html", "dirhtml"):
        return
    linked = getattr(app.env, "offline_files_built", {})
    target = Path(app.outdir) / SITE_FOLDER
    for stale in target.glob("spinup-lite-*.*"):
        if stale.name not in linked:
            stale.unlink()
    if linked:
        target.mkdir(exist_ok=True)
        for name in linked:
            shutil.copy2(export_folder(app) / name, target / name)


def merge_from_reader(app, env, docnames, other) -> None:
    """``env-merge-info``: what a parallel reader process saw (the build reads on two cores: without this the
    main process would not know the files the landing page links, and would copy none of them)."""
    env.offline_files_docs = getattr(env, "offline_files_docs", set()) | getattr(other, "offline_files_docs", set())
    if hasattr(other, "offline_files_built"):
        env.offline_files_built = other.offline_files_built


def setup(app):
    app.add_config_value("offline_files_folder", "_build/export", "env")
    app.add_directive("offline-files", OfflineFiles)
    app.connect("env-get-outdated", outdated)
    app.connect("env-merge-info", merge_from_reader)
    app.connect("build-finished", copy_files)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
