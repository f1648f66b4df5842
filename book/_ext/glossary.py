"""Sphinx extension: book/terminology.md is the glossary; a term's first use on a page explains itself on hover.

book/terminology.md holds one table per topic, ``| English | 中文 | Symbol · 符号 | Note · 说明 |``, and at its
end a table of one-line definitions, ``| English | Definition | 定义 |`` (the English cell as in the topic
table; a term without a row there shows only its other-language term). The notes are not definitions
(they rule renderings out, name code objects), and keeping the definitions in a table of their own keeps a
new term one added line, which merges cleanly.

On every page under ``book/en/`` and ``book/zh/``, the first use of each listed term in the prose (not in
code, maths, links, headings or captions) becomes::

    <span class="glossary-term" tabindex="0" data-gloss="策略梯度 — the gradient of the expected return ...">
    policy gradient</span>

and book/_static/glossary.css draws ``data-gloss`` as a small box on hover or keyboard focus: on an English
page the Chinese term and the English definition, on a Chinese page the English term and the Chinese one.
The site stays static (no kernel, no script). Other builders (LaTeX, text) show the plain word.

``terminology_rows`` is also what the lint of ruled-out renderings reads (tests/book/test_page_rules.py).
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field
from pathlib import Path

TERMINOLOGY = "book/terminology.md"
DEFINITIONS_HEADING = "## One-line definitions"

#: English words that the pages also use in their everyday sense ("returns the action", "state the
#: result", "the exercise below"): a tooltip on the first such word would explain the wrong thing.
EVERYDAY_ENGLISH = {"return", "state", "mode", "rank", "exercise", "broadcast", "snapshot", "imagination",
                    "planning", "stability", "sampling", "transition", "horizon", "actor", "critic",
                    "buffer", "constraint", "entropy", "fit", "regression", "launcher", "closed form"}
CJK = re.compile(r"[\u3400-\u4dbf\u4e00-\u9fff]")


@dataclass
class Row:
    """One row of a topic table: the cells as written."""

    english: str
    chinese: str
    symbol: str
    note: str


@dataclass
class Term:
    """A glossary entry: how it is written in each language, and its one-line definitions."""

    english: str  # the English cell as a reader reads it, shown on Chinese pages
    chinese: str  # the Chinese cell, shown on English pages
    english_forms: list[str] = field(default_factory=list)  # what an English page's prose may contain
    chinese_forms: list[str] = field(default_factory=list)
    definition_en: str = ""
    definition_zh: str = ""

    def gloss(self, language: str) -> str:
        """The tooltip of a page in ``language``: the other language's term, then this language's definition."""
        other, definition = (self.chinese, self.definition_en) if language == "en" else (self.english, self.definition_zh)
        return f"{other} — {definition}" if definition else other


def table_rows(text: str) -> list[list[str]]:
    """The cells of every table row of a Markdown text, header and ``|---|`` lines left out."""
    rows = []
    for line in text.split("\n"):
        if not line.startswith("|") or re.match(r"^\|\s*:?-", line) or line.startswith("| English"):
            continue
        rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
    return rows


def split_sections(text: str) -> tuple[str, str]:
    """(the topic tables, the definitions table) of terminology.md's text."""
    head, _, definitions = text.partition(DEFINITIONS_HEADING)
    return head, definitions


def terminology_rows(text: str) -> list[Row]:
    """Every row of the topic tables (four cells or more; a ``|`` inside a note is kept)."""
    topics, _ = split_sections(text)
    return [Row(cells[0], cells[1], cells[2], " | ".join(cells[3:])) for cells in table_rows(topics) if len(cells) >= 4]


def definition_rows(text: str) -> dict[str, tuple[str, str]]:
    """English cell -> (English definition, Chinese definition) from the definitions table."""
    _, definitions = split_sections(text)
    return {cells[0]: (cells[1], cells[2]) for cells in table_rows(definitions) if len(cells) == 3}


def plain(text: str) -> str:
    """A cell as a reader reads it: no Markdown backticks or emphasis, no ``$...$`` maths."""
    text = re.sub(r"\$[^$]*\$", "", text)
    return re.sub(r"[`*]", "", text).strip()


def english_forms(cell: str) -> list[str]:
    """``discrete / continuous action space`` -> both spaces; ``reinforcement learning (RL)`` -> the words."""
    forms = []
    for part in re.split(r"[;,]", re.sub(r"\([^)]*\)", "", cell)):
        alternatives = [alternative.strip() for alternative in part.split(" / ") if alternative.strip()]
        if len(alternatives) > 1:  # "fully / partially observed": the first alternatives share the last's tail
            tail = alternatives[-1].split(" ")[1:]
            alternatives = [a if len(a.split(" ")) > 1 else " ".join([a, *tail]) for a in alternatives[:-1]] + [alternatives[-1]]
        forms += alternatives
    return [form for form in forms if len(form) >= 3 and form.lower() not in EVERYDAY_ENGLISH
            and not re.search(r"[`$]", form)]


def chinese_forms(cell: str) -> list[str]:
    """``同轨策略；同轨算法`` -> both; ``强化学习（RL）`` -> 强化学习; ``rollout（保留英文）`` -> nothing (English)."""
    forms = []
    for part in re.split(r"[；;/]", cell):
        part = re.sub(r"（[^）]*）", "", part).strip()
        if len(part) >= 2 and CJK.search(part):
            forms.append(part)
    return forms


def glossary(text: str) -> list[Term]:
    """The glossary of terminology.md's text, one Term per topic-table row that a page can use."""
    definitions = definition_rows(text)
    terms = []
    for row in terminology_rows(text):
        en_forms, zh_forms = english_forms(row.english), chinese_forms(row.chinese)
        if not en_forms and not zh_forms:
            continue
        definition_en, definition_zh = definitions.get(row.english, ("", ""))
        terms.append(Term(plain(row.english), plain(row.chinese), en_forms, zh_forms, definition_en, definition_zh))
    return terms


class Matcher:
    """Finds the listed terms in a page's text, longest form first, English case-insensitively."""

    def __init__(self, terms: list[Term], language: str) -> None:
        self.language = language
        self.by_form: dict[str, Term] = {}
        for term in terms:
            for form in (term.english_forms if language == "en" else term.chinese_forms):
                self.by_form.setdefault(self.key(form), term)
        forms = sorted(self.by_form, key=len, reverse=True)
        if not forms:
            self.pattern = None
        elif language == "en":  # whole words, an optional plural s
            self.pattern = re.compile(r"\b(" + "|".join(map(re.escape, forms)) + r")s?\b", re.I)
        else:
            self.pattern = re.compile("|".join(map(re.escape, forms)))

    def key(self, form: str) -> str:
        return form.lower() if self.language == "en" else form

    def matches(self, text: str):
        """(start, end, Term) of every listed form in ``text``, left to right, not overlapping."""
        if self.pattern is None:
            return
        for match in self.pattern.finditer(text):
            found = match.group(1) if self.language == "en" else match.group(0)
            yield match.start(), match.end(), self.by_form[self.key(found)]


# ----------------------------------------------------------------------------------------------------------
# Sphinx

try:
    from docutils import nodes
except ImportError:  # the parsing above is also used without docutils installed
    nodes = None


if nodes is not None:
    class glossary_term(nodes.inline):
        """A term's first use on a page; ``gloss`` is the tooltip text."""


SKIPPED_PARENTS = ("literal", "literal_block", "math", "math_block", "reference", "title", "caption", "raw",
                   "subtitle", "rubric", "footnote", "citation", "target", "glossary_term", "desc_signature")


def page_language(docname: str) -> str | None:
    parts = docname.split("/")
    return parts[1] if len(parts) >= 3 and parts[0] == "book" and parts[1] in ("en", "zh") else None


def in_prose(node) -> bool:
    """Whether a Text node is prose a reader reads (no code, maths, link, heading or caption around it)."""
    parent = node.parent
    while parent is not None:
        if type(parent).__name__ in SKIPPED_PARENTS or "cell_output" in parent.get("classes", []):
            return False
        parent = parent.parent
    return True


def mark_first_uses(doctree, matcher: Matcher, language: str) -> int:
    """Wrap the first use of every term in a glossary_term node; the number of terms marked."""
    used: set[int] = set()
    for text in list(doctree.findall(nodes.Text)):
        if not in_prose(text):
            continue
        content, pieces, cursor = str(text), [], 0
        for start, end, term in matcher.matches(content):
            if id(term) in used:
                continue
            used.add(id(term))
            pieces.append(nodes.Text(content[cursor:start]))
            pieces.append(glossary_term(content[start:end], content[start:end], gloss=term.gloss(language)))
            cursor = end
        if pieces:
            pieces.append(nodes.Text(content[cursor:]))
            text.parent.replace(text, [piece for piece in pieces if not isinstance(piece, nodes.Text) or str(piece)])
    return len(used)


@functools.lru_cache(maxsize=4)
def matchers(path: str, modified: float) -> dict[str, Matcher]:
    """One Matcher per language for a terminology file (read again when its modification time changes)."""
    terms = glossary(Path(path).read_text(encoding="utf-8"))
    return {language: Matcher(terms, language) for language in ("en", "zh")}


def add_tooltips(app, doctree, docname: str) -> None:
    """``doctree-resolved``: the first use of each glossary term on a language page gets its tooltip."""
    language = page_language(docname)
    path = Path(app.srcdir) / TERMINOLOGY
    if language is None or not path.is_file():
        return
    mark_first_uses(doctree, matchers(str(path), path.stat().st_mtime)[language], language)


def visit_glossary_term_html(self, node) -> None:
    from html import escape

    self.body.append(f'<span class="glossary-term" tabindex="0" data-gloss="{escape(node["gloss"], quote=True)}">')


def depart_glossary_term_html(self, node) -> None:
    self.body.append("</span>")


def visit_plain(self, node) -> None:
    pass


def depart_plain(self, node) -> None:
    pass


def setup(app) -> dict:
    plain_visitors = (visit_plain, depart_plain)
    app.add_node(glossary_term, html=(visit_glossary_term_html, depart_glossary_term_html),
                 latex=plain_visitors, text=plain_visitors, man=plain_visitors, texinfo=plain_visitors)
    app.connect("doctree-resolved", add_tooltips)
    app.add_css_file("glossary.css")
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
