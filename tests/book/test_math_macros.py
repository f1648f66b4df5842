"""Every command used in the book's math is one MathJax 3 knows: standard TeX, ams, cancel, or a macro of
_config.yml (sphinx.config.mathjax3_config.tex.macros).

MathJax does not fail a build on an unknown command: it draws it in red in the reader's browser. This test
finds such commands before that. It reads every book/**/*.md with the parser MyST uses for math (dollar
math, $$...$$, amsmath environments, {math} directives, and math inside prose directives such as
prf:lemma), and collects each \\command and each \\begin{environment}.

A command not in the lists below fails the test. If MathJax 3 defines it in its base, ams or cancel
package (https://docs.mathjax.org/en/latest/input/tex/macros/index.html), add it to STANDARD_COMMANDS;
otherwise define it once in _config.yml, so that every page can use it. Macros of _config.yml that take
arguments must be given that many {...} groups (\\underE{sub}{expr}).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from markdown_it import MarkdownIt
from mdit_py_plugins.amsmath import amsmath_plugin
from mdit_py_plugins.colon_fence import colon_fence_plugin
from mdit_py_plugins.dollarmath import dollarmath_plugin
from mdit_py_plugins.front_matter import front_matter_plugin

REPO_ROOT = Path(__file__).resolve().parents[2]
BOOK = REPO_ROOT / "book"
PAGES = sorted(path for path in BOOK.rglob("*.md") if not {"_vendor", "_build"} & set(path.parts))

# Standard MathJax 3 commands (packages base, ams, cancel), grouped to be read. Not every command MathJax
# has, only those the book uses or is likely to: extend it when a page needs another standard one.
STANDARD_COMMANDS = set("""
    alpha beta gamma delta epsilon varepsilon zeta eta theta vartheta iota kappa lambda mu nu xi pi varpi rho
    varrho sigma varsigma tau upsilon phi varphi chi psi omega
    Gamma Delta Theta Lambda Xi Pi Sigma Upsilon Phi Psi Omega
    sum prod int iint oint lim limsup liminf sup inf max min exp log ln sin cos tan arg det dim ker Pr deg gcd
    sinh cosh tanh bmod pmod mod
    frac dfrac tfrac sqrt binom dbinom tbinom over choose
    nabla partial infty propto cdot cdots ldots dots vdots ddots times div pm mp circ bullet star ast setminus
    wedge vee cap cup oplus otimes odot prime
    leq le geq ge neq ne approx sim simeq cong equiv doteq ll gg subset subseteq supset supseteq in notin ni
    mid parallel perp forall exists nexists neg lnot land lor emptyset varnothing top bot ell hbar Re Im aleph
    to gets rightarrow leftarrow Rightarrow Leftarrow leftrightarrow Leftrightarrow mapsto implies iff
    longrightarrow longleftarrow Longrightarrow longmapsto uparrow downarrow
    therefore because
    left right middle big Big bigg Bigg bigl bigr Bigl Bigr biggl biggr Biggl Biggr
    langle rangle lfloor rfloor lceil rceil lvert rvert lVert rVert vert Vert backslash
    mathrm mathbf mathit mathsf mathtt mathcal mathbb mathfrak mathscr boldsymbol bm text textrm textbf textit
    texttt mbox operatorname mathop mathbin mathrel displaystyle textstyle scriptstyle
    hat widehat bar overline underline tilde widetilde vec dot ddot breve check acute grave
    overbrace underbrace overset underset stackrel substack overrightarrow overleftarrow
    quad qquad hspace vspace hfill phantom hphantom vphantom
    begin end label tag nonumber notag eqref ref
    color textcolor boxed cancel bcancel xcancel cancelto
    xrightarrow xleftarrow limits nolimits
""".split())
CONTROL_SYMBOLS = set(r"\\ \, \; \: \! \{ \} \| \  \# \% \& \_ \$ \> \<".split(" ")) | {"\\ "}
STANDARD_ENVIRONMENTS = set("""
    align align* aligned alignat alignat* alignedat equation equation* gather gather* gathered split multline
    multline* cases matrix pmatrix bmatrix Bmatrix vmatrix Vmatrix smallmatrix array subarray
""".split())


def config_macros() -> dict[str, int]:
    """{name: number of arguments} of the macros _config.yml defines for every page."""
    config = yaml.safe_load((REPO_ROOT / "_config.yml").read_text(encoding="utf-8"))
    macros = config["sphinx"]["config"]["mathjax3_config"]["tex"]["macros"]
    return {name: (value[1] if isinstance(value, list) else 0) for name, value in macros.items()}


def parser() -> MarkdownIt:
    """The math syntax of the book's MyST settings (dollarmath with $$ inline, amsmath, colon fences)."""
    return (MarkdownIt("commonmark").use(front_matter_plugin).use(colon_fence_plugin)
            .use(dollarmath_plugin, double_inline=True).use(amsmath_plugin))


MATH_TOKENS = {"math_inline", "math_inline_double", "math_block", "math_block_label", "amsmath"}
# Directives whose body is Markdown (math inside them counts); code and includes are skipped.
NOT_MARKDOWN = re.compile(r"^\{(code-cell|code-block|code|literalinclude|raw|eval-rst)\}|^[\w+-]*$")


def math_snippets(text: str, md: MarkdownIt | None = None):
    """Every piece of math in a MyST Markdown text, as (line number, TeX source)."""
    md = md or parser()
    for token in md.parse(text):
        line = token.map[0] + 1 if token.map else 0
        if token.type in MATH_TOKENS:
            yield line, token.content
        elif token.type in ("fence", "colon_fence"):
            info = token.info.strip()
            body = "\n".join(row for row in token.content.splitlines() if not row.startswith(":"))
            if info.startswith("{math}"):
                yield line, body
            elif info.startswith("{") and not NOT_MARKDOWN.match(info):
                yield from ((line + inner - 1, tex) for inner, tex in math_snippets(body, md))
        elif token.type == "inline":
            for child in token.children or []:
                if child.type in MATH_TOKENS:
                    yield line, child.content


COMMAND = re.compile(r"\\([A-Za-z]+|.)")


def problems_in(tex: str, macros: dict[str, int]) -> list[str]:
    """What MathJax would not know in one piece of math (empty when all is well)."""
    problems = []
    for match in COMMAND.finditer(tex):
        name = match.group(1)
        if not name.isalpha():
            if "\\" + name not in CONTROL_SYMBOLS:
                problems.append("unknown control symbol \\" + name)
        elif name in macros:
            rest = tex[match.end():]
            for _ in range(macros[name]):
                group = re.match(r"\s*\{", rest)
                if not group:
                    problems.append("\\%s takes %d {...} arguments" % (name, macros[name]))
                    break
                rest = skip_group(rest[group.end():])
        elif name not in STANDARD_COMMANDS:
            problems.append("undefined command \\" + name)
    for environment in re.findall(r"\\begin\{([^}]*)\}", tex):
        if environment not in STANDARD_ENVIRONMENTS:
            problems.append("unknown environment " + environment)
    return problems


def skip_group(text: str) -> str:
    """The text after the {...} group whose opening brace was just read (nested braces counted)."""
    depth = 1
    for index, char in enumerate(text):
        if char == "{" and text[index - 1:index] != "\\":
            depth += 1
        elif char == "}" and text[index - 1:index] != "\\":
            depth -= 1
            if depth == 0:
                return text[index + 1:]
    return ""


def test_there_are_pages():
    assert PAGES


def test_config_defines_the_course_macros():
    assert {"E", "underE", "Var", "KL", "argmax", "argmin", "clip"} <= set(config_macros())
    assert config_macros()["underE"] == 2


@pytest.mark.parametrize("page", PAGES, ids=lambda path: str(path.relative_to(BOOK)))
def test_math_uses_only_known_commands(page):
    macros = config_macros()
    found = []
    for line, tex in math_snippets(page.read_text(encoding="utf-8")):
        found += ["line %d: %s in %r" % (line, problem, tex.strip()[:80]) for problem in problems_in(tex, macros)]
    assert not found, "%s: MathJax would show errors:\n  %s" % (page.relative_to(REPO_ROOT), "\n  ".join(found))


def test_the_scanner_finds_what_it_should():
    """Guard the scanner: math in prose, display math, amsmath and prose directives is read; code is not."""
    page = "\n".join([
        "---", "kernelspec:", "  name: python3", "---", "", "# Title", "",
        r"Inline $\foo{x}$ and $\alpha$.", "",
        r"$$\underE{x}{y} + \underE{z}$$", "",
        r"\begin{align}a &= \barbaz \end{align}", "",
        ":::{prf:lemma} Name", ":label: en-x", r"Then $\qux$.", ":::", "",
        "```{code-cell} ipython3", r"label = '$\notmath$'", "```", "",
        r"Code `$\alsonot$` and an escaped \$ sign.",
    ])
    tex = [snippet for _, snippet in math_snippets(page)]
    problems = [problem for snippet in tex for problem in problems_in(snippet, config_macros())]
    assert problems == ["undefined command \\foo", "\\underE takes 2 {...} arguments",
                        "undefined command \\barbaz", "undefined command \\qux"]
