"""The book's pages as MyST sees them, for the tests of tests/book that check what a reader gets.

``PARSER`` is myst-parser's own Markdown parser with the extensions of ``_config.yml``. ``prose(text)``
walks a page's Markdown and yields every piece of prose a reader sees, with its line number in the file:
paragraphs, list items, table cells and headings, also inside colon-fence and other prose directives (after
their option lines) and the titles of admonitions, while code cells, fenced code, ``$$`` maths, HTML blocks
and the front matter are skipped. ``code_cells(text)`` gives the code cells with their first line.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]

# Han characters, CJK symbols and punctuation (、。「」), full-width forms (，：；（）).
CJK = re.compile(r"[\u3000-\u303f\u3400-\u4dbf\u4e00-\u9fff\uf900-\ufaff\uff00-\uffef]")

# Backtick-fenced directives whose content is not Markdown prose: never parsed as prose.
NON_PROSE_DIRECTIVES = {
    "code-cell", "code-block", "code", "sourcecode", "literalinclude", "math", "eval-rst", "raw",
    "csv-table", "include", "toctree", "bibliography", "footbibliography", "glue", "glue:figure",
}
# Directives whose argument is a title a reader sees (parsed as inline Markdown).
TITLED_DIRECTIVES = {"admonition", "dropdown", "topic", "sidebar", "card"}
# Option lines at the top of a directive's content: ":label: zh-ppo", or a YAML block between two "---".
OPTION_LINE = re.compile(r"^:[\w-]+:")


def myst_parser():
    """MyST's Markdown parser with the extensions the book enables in _config.yml."""
    from markdown_it.renderer import RendererHTML
    from myst_parser.config.main import MdParserConfig
    from myst_parser.parsers.mdit import create_md_parser

    config = yaml.safe_load((REPO_ROOT / "_config.yml").read_text(encoding="utf-8"))
    parse = config.get("parse", {})
    settings = MdParserConfig(
        enable_extensions=set(parse.get("myst_enable_extensions", [])),
        dmath_double_inline=bool(parse.get("myst_dmath_double_inline", False)),
    )
    return create_md_parser(settings, RendererHTML)


PARSER = myst_parser()


def directive_body(content: str) -> tuple[str, int]:
    """A directive's content without its option lines, and how many lines were dropped."""
    lines = content.split("\n")
    skipped = 0
    if lines and lines[0].strip() == "---":  # YAML options block
        closing = next((i for i in range(1, len(lines)) if lines[i].strip() == "---"), None)
        if closing is not None:
            skipped = closing + 1
    while skipped < len(lines) and OPTION_LINE.match(lines[skipped]):
        skipped += 1
    return "\n".join(lines[skipped:]), skipped


def directive_name(token) -> str:
    """``{admonition}`` -> ``admonition``; ``python`` (plain fenced code) -> ``python``."""
    return token.info.strip().split(" ")[0].strip("{}")


def is_prose_directive(token) -> bool:
    name = token.info.strip().split(" ")[0]
    if token.type == "colon_fence":
        return True
    return name.startswith("{") and name.strip("{}") not in NON_PROSE_DIRECTIVES


@dataclass
class Prose:
    """One inline run of prose: a paragraph, list item, table cell, heading or directive title."""

    inline: object  # the markdown-it "inline" token (its .children are text, code_inline, myst_role, ...)
    line: int  # line of its first line in the file (1-based)
    where: str  # "paragraph", "list item", "table cell", "heading" or "title"

    def children(self):
        """(child token, its line in the file) for every child of the inline token."""
        line = self.line
        for child in self.inline.children or []:
            yield child, line
            if child.type in ("softbreak", "hardbreak"):
                line += 1
            elif child.type in ("code_inline", "math_inline", "math_inline_double", "myst_role", "text"):
                line += child.content.count("\n")


def prose(text: str, first_line: int = 1):
    """Every Prose of a page's Markdown text (``first_line`` is the file line of the text's first line)."""
    tokens = PARSER.parse(text)
    last_line = first_line
    for index, token in enumerate(tokens):
        if token.map is not None:
            last_line = first_line + token.map[0]
        if token.type == "inline":
            before = tokens[index - 1].type if index else ""
            before2 = tokens[index - 2].type if index > 1 else ""
            if before in ("td_open", "th_open"):
                where = "table cell"
            elif before == "heading_open":
                where = "heading"
            elif before == "paragraph_open" and before2 == "list_item_open":
                where = "list item"
            else:
                where = "paragraph"
            yield Prose(token, last_line, where)
        elif token.type in ("colon_fence", "fence") and is_prose_directive(token):
            start = first_line + token.map[0]
            argument = token.info.strip()[len(token.info.strip().split(" ")[0]):].strip()
            name = directive_name(token)
            if argument and (name in TITLED_DIRECTIVES or name.startswith("prf:")):
                title = PARSER.parseInline(argument)[0]
                yield Prose(title, start, "title")
            body, skipped = directive_body(token.content)
            yield from prose(body, start + 1 + skipped)


def code_cells(text: str):
    """(source, line of the source's first line in the file) of every ``{code-cell}`` of a page."""
    for token in PARSER.parse(text):
        if token.type == "fence" and token.info.strip().startswith("{code-cell}"):
            body, skipped = directive_body(token.content)
            yield body, token.map[0] + 2 + skipped
