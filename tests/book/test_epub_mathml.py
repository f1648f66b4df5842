"""The EPUB's MathML (book/_ext/epub_mathml.py): every equation of the course converts, in both languages.

Every piece of math of every page (found as tests/book/test_math_macros.py finds it: dollar math, $$...$$,
amsmath, {math} and the math inside prose directives) is converted the way the EPUB build converts it, with
the macros of _config.yml, inline and as a display. None may fail or fall back: the converter raises when
latex2mathml leaves a command as text or writes XML that does not parse, which is what the EPUB would then
show as TeX. The guards below check that those fallbacks are detected at all.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ElementTree

import pytest
import yaml

from test_math_macros import PAGES, REPO_ROOT, math_snippets

sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
import epub_mathml  # noqa: E402

MATHML = "{http://www.w3.org/1998/Math/MathML}"


@pytest.fixture(scope="module")
def macros():
    config = yaml.safe_load((REPO_ROOT / "_config.yml").read_text(encoding="utf-8"))
    return epub_mathml.course_macros(config["sphinx"]["config"]["mathjax3_config"])


def test_every_equation_of_the_course_converts_to_mathml(macros):
    """One test for the 60 pages, each distinct piece of math converted once inline and once as a display (as
    the build splits a display into equations); a test per page cost more than the conversions."""
    where, languages = {}, set()
    for page in PAGES:
        for line, tex in math_snippets(page.read_text(encoding="utf-8")):
            where.setdefault(tex, f"{page.relative_to(REPO_ROOT)}:{line}")
            languages.add(page.relative_to(REPO_ROOT / "book").parts[0])
    assert {"en", "zh"} <= languages and len(where) > 500, "the scanner no longer finds the book's math"
    failures = []
    for tex, place in where.items():
        for display, equations in ((False, [tex]), (True, epub_mathml.display_equations(tex))):
            for equation in equations:
                try:
                    epub_mathml.to_mathml(equation, display, macros)
                except epub_mathml.ConversionError as error:
                    failures.append(f"{place}: {error} in {tex.strip()[:80]!r}")
    assert not failures, f"{len(failures)} equations would show as TeX in the EPUB:\n  " + "\n  ".join(failures)


def test_the_course_macros_are_expanded(macros):
    mathml = epub_mathml.to_mathml(r"\underE{\tau \sim \pi_{\theta}}{R(\tau)} + \KL(p, q) + \argmax_a Q", True,
                                   macros)
    tree = ElementTree.fromstring(mathml)
    assert tree.get("display") == "block"
    assert tree.find(f".//{MATHML}munder") is not None  # E with tau ~ pi under it
    texts = "".join(element.text or "" for element in tree.iter())
    assert "E" in texts and "D" in texts and "KL" in texts and "arg" in texts and "\\" not in texts


def test_aligned_rows_become_a_table(macros):
    tree = ElementTree.fromstring(epub_mathml.to_mathml(r"\begin{aligned} a &= b \\ c &= d \end{aligned}",
                                                        True, macros))
    assert len(tree.findall(f".//{MATHML}mtr")) == 2


@pytest.mark.parametrize("tex, reason", [
    (r"\foo{x} + 1", "does not know"),           # latex2mathml would write <mi>\foo</mi>
    (r"\underE{x}", "not in braces"),            # a macro short of an argument
    (r"\left( x", "failed"),                     # latex2mathml raises
    (r"a & b", "does not parse"),                # an & outside a table: <mi>&</mi>
    (r"\begin{foo} x \end{foo}", "environment foo"),  # written as its contents only
])
def test_what_cannot_convert_is_reported_not_hidden(macros, tex, reason):
    with pytest.raises(epub_mathml.ConversionError, match=reason):
        epub_mathml.to_mathml(tex, False, macros)
