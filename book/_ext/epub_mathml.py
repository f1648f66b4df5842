"""Maths as MathML in the EPUB: every equation converted at build time, so that a reader without scripts
shows typeset maths, not TeX (EPUB 3 supports MathML; MathJax needs JavaScript, which most readers lack).

Loaded only by the exports (scripts/book/export.py), which set ``epub_math_renderer = "mathml"`` and
``html_math_renderer = "mathjax"``: the EPUB gets MathML, the PDF's one-page HTML keeps MathJax, and both
builds share one configuration, so the EPUB reuses the pages the PDF's build has read. The site does not
load it. ``latex2mathml`` converts the TeX after the book's own macros
(``mathjax3_config.tex.macros`` of _config.yml) have been expanded in it.

An equation that does not convert cleanly (latex2mathml raises, leaves a command it does not know as
``\\name`` text, or writes XML that does not parse) is shown as its TeX source, visibly marked, and listed:
a warning of type ``epub_mathml.fallback`` per equation and ``mathml-fallbacks.txt`` in the build folder.
tests/book/test_epub_mathml.py converts every equation of the course's pages and requires none to fall back.
"""

from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ElementTree
from pathlib import Path

from docutils import nodes
from sphinx.locale import _
from sphinx.util import logging
from sphinx.util.math import get_node_equation_number

logger = logging.getLogger(__name__)

MATHML_NAMESPACE = "http://www.w3.org/1998/Math/MathML"

# The macros whose _config.yml definition latex2mathml would render wrongly, redefined for MathML with the
# same meaning: a one-letter \mathrm comes out italic (no mathvariant), \mathop{...} wraps an mrow in an
# <mo>, which MathML does not allow, and latex2mathml drops subarray's rows into one line (\substack stacks
# them). \text and \operatorname give the same upright letters.
MATHML_MACROS = {
    "E": "{\\text{E}}",
    "underE": ["\\underset{\\substack{#1}}{\\text{E}}\\left[ #2 \\right]", 2],
    "argmax": "\\operatorname{arg\\,max}",
    "argmin": "\\operatorname{arg\\,min}",
}
# Standard TeX that latex2mathml 3.81 does not know, written with what it does know.
MISSING_COMMANDS = {"arg": "\\operatorname{arg}", "|": "\u2016"}  # \| as its character: \Big\| fails otherwise
# Environments latex2mathml 3.81 does not know, and the one it renders the same way (`aligned` and `split`
# are both right/left column pairs; latex2mathml reads `aligned`'s & as a letter).
ENVIRONMENTS = {"aligned": "split"}


class ConversionError(Exception):
    """One equation that latex2mathml could not turn into valid MathML; the message says why."""


def course_macros(mathjax3_config: dict) -> dict:
    """{name: body or [body, number of arguments]}: _config.yml's macros with the MathML redefinitions, and
    MISSING_COMMANDS."""
    macros = dict(((mathjax3_config or {}).get("tex") or {}).get("macros") or {})
    macros.update({name: body for name, body in MATHML_MACROS.items() if name in macros})
    return {**MISSING_COMMANDS, **macros}


def _group(tex: str, start: int) -> tuple[str, int]:
    """The {...} group (without braces) that starts at or after ``start`` (spaces skipped), and its end."""
    index = start
    while index < len(tex) and tex[index].isspace():
        index += 1
    if index >= len(tex) or tex[index] != "{":
        raise ConversionError(f"a macro argument is not in braces at {tex[index:index + 20]!r}")
    depth = 0
    for end in range(index, len(tex)):
        if tex[end] == "{" and tex[end - 1:end] != "\\":
            depth += 1
        elif tex[end] == "}" and tex[end - 1:end] != "\\":
            depth -= 1
            if depth == 0:
                return tex[index + 1:end], end + 1
    raise ConversionError(f"unbalanced braces in {tex!r}")


def expand_macros(tex: str, macros: dict, depth: int = 10) -> str:
    """``tex`` with every macro of ``macros`` replaced by its body (arguments #1, #2... substituted)."""
    if not macros:
        return tex
    pattern = re.compile(r"\\(%s)(?![A-Za-z])" % "|".join(sorted(map(re.escape, macros), key=len, reverse=True)))
    for _round in range(depth):
        match = pattern.search(tex)
        if not match:
            return tex
        out, position = [], 0
        while match:
            definition = macros[match.group(1)]
            body, count = (definition, 0) if isinstance(definition, str) else definition
            end = match.end()
            for number in range(1, count + 1):
                argument, end = _group(tex, end)
                body = body.replace(f"#{number}", argument)
            out += [tex[position:match.start()], body]
            position = end
            match = pattern.search(tex, end)
        tex = "".join(out) + tex[position:]
    raise ConversionError(f"macros nested more than {depth} deep in {tex!r}")


def _rename_environments(tex: str) -> str:
    for name, replacement in ENVIRONMENTS.items():
        tex = re.sub(r"\\(begin|end)\{%s\}" % name, r"\\\1{%s}" % replacement, tex)
    return tex


def to_mathml(tex: str, display: bool, macros: dict) -> str:
    """One equation as a <math> element; ConversionError when it would not show as typeset maths."""
    import latex2mathml.commands  # only the EPUB build needs it
    import latex2mathml.converter

    source = _rename_environments(expand_macros(tex, macros))
    # An environment latex2mathml does not know vanishes silently: only its contents are written.
    known = {name.lstrip("\\") for name in latex2mathml.commands.MATRICES}
    unknown = sorted(set(re.findall(r"\\begin\{([^}]*)\}", source)) - known)
    if unknown:
        raise ConversionError(f"latex2mathml does not know the environment {', '.join(unknown)}")
    try:
        mathml = latex2mathml.converter.convert(source, display="block" if display else "inline")
    except Exception as error:  # latex2mathml raises many kinds (its own, IndexError, KeyError...)
        raise ConversionError(f"latex2mathml failed ({type(error).__name__}: {error})") from None
    try:
        tree = ElementTree.fromstring(mathml)
    except ElementTree.ParseError as error:
        raise ConversionError(f"latex2mathml wrote XML that does not parse ({error})") from None
    # An unknown command comes out as its own name in an <mi>/<mo>: the reader would see "\foo".
    left = sorted({text for element in tree.iter() for text in [element.text] if text and "\\" in text})
    if left:
        raise ConversionError(f"latex2mathml does not know {', '.join(left)}")
    return mathml


def display_equations(tex: str, nowrap: bool = False) -> list[str]:
    """The equations of one display, as sphinx.ext.mathjax reads them: one per paragraph, several lines of
    one equation in a split (unless the display is raw, ``nowrap``: an amsmath environment)."""
    if nowrap:
        return [tex]
    parts = [part for part in tex.split("\n\n") if part.strip()]
    return [r"\begin{split}" + part + r"\end{split}" if r"\\" in part else part for part in parts]


def _record_fallback(self, node, tex: str, error: ConversionError) -> str:
    self.builder.mathml_fallbacks.append(f"{self.builder.current_docname}: {tex.strip()}  ({error})")
    logger.warning("equation shown as TeX in the EPUB: %s", error, location=node,
                   type="epub_mathml", subtype="fallback")
    # Visible as what it is, not as broken maths.
    return f'<code class="math-tex-fallback">{self.encode(tex)}</code>'


def _convert(self, node, tex: str, display: bool) -> str:
    macros = course_macros(self.builder.config.mathjax3_config)
    try:
        return to_mathml(tex, display, macros)
    except ConversionError as error:
        return _record_fallback(self, node, tex, error)


def visit_math(self, node: nodes.math) -> None:
    self.body.append(self.starttag(node, "span", "", CLASS="math notranslate nohighlight"))
    self.body.append(_convert(self, node, node.astext(), display=False) + "</span>")
    raise nodes.SkipNode


def visit_displaymath(self, node: nodes.math_block) -> None:
    """As sphinx.ext.mathjax lays out a display: its number, then each paragraph of it as one equation."""
    self.body.append(self.starttag(node, "div", CLASS="math notranslate nohighlight"))
    if node["number"] and not node["nowrap"]:
        number = get_node_equation_number(self, node)
        self.body.append('<span class="eqno">(%s)' % number)
        self.add_permalink_ref(node, _("Link to this equation"))
        self.body.append("</span>")
    for part in display_equations(node.astext(), node["nowrap"]):
        self.body.append(_convert(self, node, part, display=True))
    self.body.append("</div>\n")
    raise nodes.SkipNode


def _mark_mathml_items(builder) -> None:
    """EPUB 3 wants properties="mathml" on every content document that holds MathML (epubcheck checks it)."""
    opf = Path(builder.outdir) / "content.opf"
    text = opf.read_text(encoding="utf-8")

    def mark(match: re.Match) -> str:
        item, href = match.group(0), match.group(1)
        page = Path(builder.outdir) / href
        if page.suffix == ".xhtml" and page.is_file() and f'xmlns="{MATHML_NAMESPACE}"' in page.read_text(encoding="utf-8"):
            return item.replace(" />", ' properties="mathml" />')
        return item

    opf.write_text(re.sub(r'<item id="[^"]*" href="([^"]*)" media-type="[^"]*" />', mark, text), encoding="utf-8")


def builder_inited(app) -> None:
    if getattr(app.builder, "math_renderer_name", None) != "mathml":
        return
    app.builder.mathml_fallbacks = []  # what build_finished lists
    write_content = app.builder.build_content

    def build_content() -> None:  # content.opf is written, then zipped by build_epub: mark it in between
        # The MathJax that html_static_path copies (for the site) is of no use in a book without scripts;
        # content.opf lists what the output folder holds, so it goes first.
        shutil.rmtree(Path(app.builder.outdir) / "_static" / "mathjax", ignore_errors=True)
        write_content()
        _mark_mathml_items(app.builder)

    app.builder.build_content = build_content


def build_finished(app, exception) -> None:
    if exception is None and getattr(app.builder, "math_renderer_name", None) == "mathml":
        fallbacks = app.builder.mathml_fallbacks
        (Path(app.outdir) / "mathml-fallbacks.txt").write_text("".join(f"{line}\n" for line in fallbacks),
                                                              encoding="utf-8")


def setup(app):
    app.add_html_math_renderer("mathml", (visit_math, None), (visit_displaymath, None))
    # The epub builder reads `epub_math_renderer` before `html_math_renderer` (Builder.get_builder_config);
    # Sphinx does not declare it. Only the written pages depend on it: "html", not "env".
    app.add_config_value("epub_math_renderer", None, "html")
    app.connect("builder-inited", builder_inited)
    app.connect("build-finished", build_finished)
    return {"parallel_read_safe": True, "parallel_write_safe": False}
