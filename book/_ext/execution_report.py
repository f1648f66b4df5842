"""Sphinx extension: the ``{execution-report}`` directive, a table of when and how long each chapter ran.

Every chapter runs under nbval in ``make test`` (scripts/book/execute.py); scripts/book/nbval_cache.py stores
the executed notebook in the build's jupyter-cache with the time its cells took (``execution_seconds``), and
the cache record's creation time is when that run finished. MyST-NB hands both to Sphinx for every page it
reads from the cache (``exec_data``: ``runtime``, ``mtime``). The directive turns them into a table of the
page's own language: each chapter (linked, by its title), its execution time and when it last ran (UTC),
the total, and the versions of spinup_lite and of the libraries the pages ran with. Like myst-nb's
``nb-exec-table``, but one language per table, the headings in the page's language, and no "cache" column
(every page comes from the cache; what matters is the nbval run that filled it).

The page that holds the table is read again on every build (``env-get-outdated``): its numbers change
whenever another page runs again.
"""

from __future__ import annotations

import importlib.metadata
from datetime import datetime, timezone

from docutils import nodes
from sphinx.addnodes import pending_xref
from sphinx.transforms.post_transforms import SphinxPostTransform
from sphinx.util.docutils import SphinxDirective

#: The libraries whose versions the report names: the course's package first.
PACKAGES = ("spinup_lite", "torch", "gymnasium", "mujoco", "numpy", "matplotlib", "nbval", "jupyter-book")

HEADERS = {
    "en": ("Chapter", "Execution time (s)", "Last executed (UTC)"),
    "zh": ("章节", "执行时间（秒）", "最近一次执行（UTC）"),
}
TOTAL = {"en": "All {count} chapters", "zh": "全部 {count} 章"}
VERSIONS = {"en": "Package versions of this build: ", "zh": "本次构建所用的软件包版本："}


class execution_report(nodes.General, nodes.Element):
    """Placeholder, replaced by the table once every page has been read."""


class ExecutionReport(SphinxDirective):
    def run(self):
        self.env.execution_report_docs = getattr(self.env, "execution_report_docs", set()) | {self.env.docname}
        return [execution_report()]


def page_language(docname: str) -> str:
    return "zh" if docname.startswith("book/zh/") else "en"


def report_rows(metadata: dict, language: str) -> list[tuple[str, float | None, float | None]]:
    """(docname, seconds, finished as a POSIX time) of every executed chapter of ``language``, by docname."""
    rows = []
    for docname in sorted(metadata):
        data = (metadata[docname] or {}).get("exec_data")
        if not data or not docname.startswith(f"book/{language}/"):
            continue
        rows.append((docname, data.get("runtime"), data.get("mtime")))
    return rows


def seconds_text(seconds: float | None) -> str:
    return "–" if seconds is None else f"{seconds:.1f}"


def when_text(timestamp: float | None) -> str:
    return "–" if not timestamp else datetime.fromtimestamp(timestamp, tz=timezone.utc).strftime("%Y-%m-%d %H:%M")


def versions(language: str = "en") -> str:
    found = []
    for package in PACKAGES:
        try:
            found.append(f"{package} {importlib.metadata.version(package)}")
        except importlib.metadata.PackageNotFoundError:
            continue
    return ("、" if language == "zh" else ", ").join(found)


def cell(content) -> nodes.entry:
    paragraph = nodes.paragraph()
    paragraph += content if isinstance(content, nodes.Node) else nodes.Text(content)
    return nodes.entry("", paragraph)


def report_table(docname: str, rows, language: str) -> list[nodes.Node]:
    table = nodes.table(classes=["colwidths-auto", "execution-report"])
    group = nodes.tgroup(cols=3)
    table += group
    for _ in range(3):
        group += nodes.colspec(colwidth=1)
    head, body = nodes.thead(), nodes.tbody()
    group += head
    group += body
    header = nodes.row()
    head += header
    for text in HEADERS[language]:
        header += cell(text)
    for target, seconds, finished in rows:
        link = pending_xref(refdoc=docname, reftarget="/" + target, reftype="doc", refdomain="std",
                            refexplicit=False, refwarn=True)
        link += nodes.inline(text=target)
        row = nodes.row()
        row += cell(link)
        row += cell(seconds_text(seconds))
        row += cell(when_text(finished))
        body += row
    total = nodes.row()
    total += cell(TOTAL[language].format(count=len(rows)))
    total += cell(seconds_text(sum(s for _, s, _ in rows if s is not None)))
    latest = max((f for _, _, f in rows if f), default=None)
    total += cell(when_text(latest))
    body += total
    note = nodes.paragraph(text=VERSIONS[language] + versions(language) + ("." if language == "en" else "。"))
    return [table, note]


class ExecutionReportTransform(SphinxPostTransform):
    default_priority = 8  # before the references are resolved: the chapter links are pending_xref nodes

    def run(self, **kwargs) -> None:
        from myst_nb.sphinx_ import NbMetadataCollector

        placeholders = list(self.document.findall(execution_report))
        if not placeholders:
            return
        docname = self.env.docname
        language = page_language(docname)
        rows = report_rows(NbMetadataCollector.get_doc_data(self.env), language)
        for placeholder in placeholders:
            placeholder.replace_self(report_table(docname, rows, language))


def always_outdated(app, env, added, changed, removed) -> list[str]:
    """``env-get-outdated``: the report pages, so that their numbers follow the other pages' runs."""
    return sorted(getattr(env, "execution_report_docs", set()) & set(env.found_docs))


def merge_report_docs(app, env, docnames, other) -> None:
    """``env-merge-info``: a parallel read's report pages."""
    env.execution_report_docs = getattr(env, "execution_report_docs", set()) | getattr(other, "execution_report_docs", set())


def setup(app) -> dict:
    app.add_node(execution_report)
    app.add_directive("execution-report", ExecutionReport)
    app.add_post_transform(ExecutionReportTransform)
    app.connect("env-get-outdated", always_outdated)
    app.connect("env-merge-info", merge_report_docs)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
