"""The Chinese argument tables say what the code says.

An English reference page documents a function with Sphinx autodoc, straight from its docstring, so it
cannot go stale. Its Chinese twin describes the arguments in Chinese, in a Markdown table that a person
writes; this test keeps that table honest against ``inspect.signature``, so that a new argument, a removed
one or a changed default fails until the Chinese page says it too.

The convention (DESIGN.md, "An algorithm page"), for any page of ``book/zh``:

* An argument table is a Markdown table whose header is ``参数 | 默认值 | 说明``. Every such table comes
  right after an HTML comment naming the documented object by its dotted path, for example::

      <!-- signature: spinup_lite.algos.ppo.ppo.ppo -->

      | 参数 | 默认值 | 说明 |
      | --- | --- | --- |
      | `env_fn` | — | ... |

  The object may be a function, a class (its constructor's arguments, without ``self``) or a method
  (``module.Class.method``, without ``self``).
* One row per parameter, in the order of the signature. The first column is the name as inline code
  (```*args``` / ```**kwargs``` for variadic ones), the second the default as inline code, or ``—`` when
  there is none (also for ``*args`` and ``**kwargs``).
* Defaults are compared by value, not by spelling. The cell is read as a Python literal (``3e-4`` equals
  ``0.0003``; ``'trpo'``, ``None``, ``True``, ``(64, 64)``), ``dict()`` / ``dict(key=literal, ...)`` is
  read as the dict it builds, and a class or function default is written by its name, either short
  (``MLPActorCritic``), a dotted tail of where it is defined (``core.MLPActorCritic``), or a full dotted
  path that imports to the same object (``spinup_lite.algos.ppo.core.MLPActorCritic``). Anything else must
  equal ``repr(default)``.
* The English twin (``book/en/<same name>.md``) documents the same object with autodoc: an
  ``autofunction``, ``autoclass`` or ``automethod`` directive naming it, or naming its class with
  ``:members:`` when it is a method (a method autodoc would show: public, defined in that class, with a
  docstring; or listed by name after ``:members:``).
* The other way round, every object an English page documents with autodoc has its table on the Chinese
  twin: each ``autofunction`` / ``automethod`` target, each ``autoclass`` target (its constructor) and every
  method its ``:members:`` option brings in. Objects that take no arguments (``dump_tabular()``) need no
  table; the Chinese prose describes them.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
from pathlib import Path

import jupytext
import pytest
from markdown_it import MarkdownIt

REPO_ROOT = Path(__file__).resolve().parents[2]
BOOK = REPO_ROOT / "book"
HEADER = ("参数", "默认值", "说明")
NO_DEFAULT = "—"
SIGNATURE_COMMENT = re.compile(r"^\s*<!--\s*signature:\s*([\w.]+)\s*-->\s*$")
INLINE_CODE = re.compile(r"^`([^`]+)`$")
AUTODOC = re.compile(r"^\s*\.\.\s+auto(function|class|method)::\s*([\w.]+)\s*$", re.MULTILINE)
AUTODOC_OPTION = re.compile(r"^\s+:([\w-]+):(.*)$")


def markdown_text(page: Path) -> str:
    """The Markdown cells of a page, joined (code cells hold no tables)."""
    return "\n\n".join(cell.source for cell in jupytext.read(page).cells if cell.cell_type == "markdown")


def argument_tables(text: str) -> list[dict]:
    """Every ``参数 | 默认值 | 说明`` table of a Markdown text.

    Returns:
        list of dicts ``{"target": dotted path or None, "rows": [(name cell, default cell), ...]}``;
        ``target`` is None when no signature comment comes right before the table.
    """
    tokens = MarkdownIt("commonmark").enable("table").parse(text)
    tables, previous_block = [], None
    for i, token in enumerate(tokens):
        if token.type == "table_open":
            rows, row = [], []
            for inner in tokens[i + 1:]:
                if inner.type == "table_close":
                    break
                if inner.type == "tr_open":
                    row = []
                elif inner.type == "inline":
                    row.append(inner.content.strip())
                elif inner.type == "tr_close":
                    rows.append(row)
            if rows and tuple(rows[0][:3]) == HEADER:
                match = previous_block and SIGNATURE_COMMENT.match(previous_block.content.strip())
                tables.append({"target": match.group(1) if match else None,
                               "rows": [tuple(r[:2]) for r in rows[1:]]})
        # Remember the last block-level token before the table (the comment is an html_block).
        if token.level == 0 and token.nesting in (0, 1) and token.type != "inline":
            if token.type != "table_open":
                previous_block = token
    return tables


def resolve(dotted: str):
    """Import ``a.b.c.name`` (or ``a.b.Class.method``): the longest importable module prefix, then attributes."""
    parts = dotted.split(".")
    for split in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:split]))
        except ImportError:
            continue
        try:
            for attribute in parts[split:]:
                obj = getattr(obj, attribute)
        except AttributeError:
            continue
        return obj
    raise LookupError(f"cannot import {dotted!r}")


def signature_rows(obj) -> list[tuple[str, object]]:
    """``(name, default)`` per parameter, ``inspect.Parameter.empty`` when there is none; no ``self``."""
    rows = []
    for name, parameter in inspect.signature(obj).parameters.items():
        if parameter.kind is inspect.Parameter.VAR_POSITIONAL:
            name = "*" + name
        elif parameter.kind is inspect.Parameter.VAR_KEYWORD:
            name = "**" + name
        rows.append((name, parameter.default))
    if inspect.isfunction(obj) and rows and rows[0][0] == "self" and "." in obj.__qualname__:
        rows = rows[1:]  # a method looked up on its class
    return rows


def parse_default_cell(text: str):
    """A default cell's value: a Python literal, or ``dict(...)`` with literal keyword values.

    Raises ValueError when the text is neither (a name such as ``MLPActorCritic``, for example).
    """
    tree = ast.parse(text, mode="eval").body
    if isinstance(tree, ast.Call) and isinstance(tree.func, ast.Name) and tree.func.id == "dict" \
            and not tree.args:
        return {keyword.arg: ast.literal_eval(keyword.value) for keyword in tree.keywords}
    return ast.literal_eval(tree)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def default_matches(text: str, default) -> bool:
    """Whether a table's default cell (without backticks) stands for ``default``; see the module docstring."""
    if inspect.isclass(default) or inspect.isroutine(default) or inspect.ismodule(default):
        full = f"{default.__module__}.{default.__qualname__}" if not inspect.ismodule(default) else default.__name__
        if text == default.__name__ or full.endswith("." + text) or text == full:
            return True
        try:
            return resolve(text) is default
        except (LookupError, ValueError):
            return False
    try:
        value = parse_default_cell(text)
    except (ValueError, SyntaxError):
        return text == repr(default)
    if _is_number(value) and _is_number(default):
        return value == default
    return type(value) is type(default) and value == default


def expected_cell(default) -> str:
    """How the table should write a default (for the error message)."""
    if default is inspect.Parameter.empty:
        return NO_DEFAULT
    if isinstance(default, dict) and not default:
        return "`dict()`"
    if inspect.isclass(default) or inspect.isroutine(default):
        return f"`{default.__name__}`"
    return f"`{default!r}`"


def table_problems(table: dict, page: str) -> list[str]:
    """Every way a table disagrees with its target's signature (an empty list: it agrees)."""
    where = f"{page} (the table of {table['target']})" if table["target"] else f"{page} (a table)"
    if table["target"] is None:
        return [f"{where}: put <!-- signature: dotted.path.of.the.function --> right before the table"]
    try:
        obj = resolve(table["target"])
    except LookupError as err:
        return [f"{where}: {err}"]
    expected = signature_rows(obj)
    problems = []
    names = []
    for name_cell, default_cell in table["rows"]:
        match = INLINE_CODE.match(name_cell)
        names.append(match.group(1) if match else name_cell)
        if not match:
            problems.append(f"{where}: write the argument {name_cell!r} as inline code")
    expected_names = [name for name, _ in expected]
    if names != expected_names:
        missing = [n for n in expected_names if n not in names]
        extra = [n for n in names if n not in expected_names]
        problems.append(f"{where}: the rows must be the arguments of {table['target']} in order "
                        f"{expected_names}; missing {missing}, not in the signature {extra}")
        return problems
    for (name, default), (_, default_cell) in zip(expected, table["rows"]):
        if default is inspect.Parameter.empty or name.startswith("*"):
            if default_cell != NO_DEFAULT:
                problems.append(f"{where}: {name} has no default, write {NO_DEFAULT} (got {default_cell!r})")
            continue
        match = INLINE_CODE.match(default_cell)
        if not match or not default_matches(match.group(1), default):
            problems.append(f"{where}: the default of {name} is {default!r} in the code; write "
                            f"{expected_cell(default)} (got {default_cell!r})")
    return problems


def autodoc_directives(text: str) -> list[tuple[str, str, dict[str, str]]]:
    """``(kind, target, options)`` of every autodoc directive in a text, in order.

    ``options`` maps each option of the directive (the indented ``:name: value`` lines right under it) to
    its value, e.g. ``{"members": "", "special-members": "__init__"}``.
    """
    directives = []
    lines = text.splitlines()
    for index, line in enumerate(lines):
        match = AUTODOC.match(line)
        if not match:
            continue
        options = {}
        for option_line in lines[index + 1:]:
            option = AUTODOC_OPTION.match(option_line)
            if not option:
                break
            options[option.group(1)] = option.group(2).strip()
        directives.append((match.group(1), match.group(2), options))
    return directives


def class_members(cls, members_option: str) -> list[str]:
    """Names of the methods ``.. autoclass:: X`` with ``:members: <members_option>`` shows.

    An explicit list (``:members: store, get_stats``) is taken as it is; an empty option means what autodoc
    picks: the public callables defined in the class itself (not inherited) that have a docstring.
    """
    if members_option:
        return [name.strip() for name in members_option.split(",") if name.strip()]
    names = []
    for name, value in vars(cls).items():
        function = value.__func__ if isinstance(value, (staticmethod, classmethod)) else value
        if not name.startswith("_") and inspect.isroutine(function) and inspect.getdoc(function):
            names.append(name)
    return names


def documented_objects(text: str) -> list[str]:
    """Dotted paths of everything an English page documents with autodoc (classes' members included)."""
    documented = []
    for kind, target, options in autodoc_directives(text):
        documented.append(target)
        if kind == "class" and "members" in options:
            documented += [f"{target}.{name}" for name in class_members(resolve(target), options["members"])]
    return documented


def english_documents(text: str, target: str) -> bool:
    """Whether an English page's autodoc directives cover ``target`` (itself, or its class's members)."""
    return target in documented_objects(text)


def takes_arguments(dotted: str) -> bool:
    """Whether the object has a parameter to put in a table (``self`` of a method does not count)."""
    try:
        return bool(signature_rows(resolve(dotted)))
    except (TypeError, ValueError):  # no signature (a builtin): nothing to compare
        return False


PAGES_WITH_TABLES = sorted(page.stem for page in (BOOK / "zh").glob("*.md")
                           if argument_tables(markdown_text(page)))


def test_there_are_argument_tables():
    """The algorithm pages carry tables, so the checks below cannot pass vacuously."""
    assert PAGES_WITH_TABLES, "no book/zh page has a 参数 | 默认值 | 说明 table"


@pytest.mark.parametrize("name", PAGES_WITH_TABLES)
def test_chinese_table_matches_the_signature(name):
    problems = []
    for table in argument_tables(markdown_text(BOOK / "zh" / f"{name}.md")):
        problems += table_problems(table, f"book/zh/{name}.md")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("name", PAGES_WITH_TABLES)
def test_english_twin_documents_the_same_object(name):
    english = BOOK / "en" / f"{name}.md"
    assert english.is_file(), f"book/en/{name}.md is missing"
    text = markdown_text(english) + "\n" + english.read_text(encoding="utf-8")
    for table in argument_tables(markdown_text(BOOK / "zh" / f"{name}.md")):
        if table["target"]:
            assert english_documents(text, table["target"]), (
                f"book/en/{name}.md must document {table['target']} with autodoc "
                f"(```{{eval-rst}} block with .. autofunction:: {table['target']})")


PAGES_WITH_AUTODOC = sorted(page.stem for page in (BOOK / "en").glob("*.md")
                            if autodoc_directives(page.read_text(encoding="utf-8")))


@pytest.mark.parametrize("name", PAGES_WITH_AUTODOC)
def test_every_documented_object_has_a_chinese_table(name):
    chinese = BOOK / "zh" / f"{name}.md"
    if not chinese.is_file():
        pytest.skip(f"book/zh/{name}.md does not exist yet (test_bilingual.py reports that)")
    tables = {table["target"] for table in argument_tables(markdown_text(chinese))}
    missing = [target for target in documented_objects((BOOK / "en" / f"{name}.md").read_text(encoding="utf-8"))
               if target not in tables and takes_arguments(target)]
    assert not missing, (f"book/en/{name}.md documents these with autodoc, but book/zh/{name}.md has no "
                         f"argument table (<!-- signature: ... --> and 参数 | 默认值 | 说明) for: {missing}")


# ----------------------------------------------------------------------------------------------------
# The checker itself: it must catch what it is there to catch.

def _sample(a, b=3e-4, c=dict(), d="trpo", e=None, *rest, f=(64, 64), g=inspect.Parameter, **extra):
    """A function with one default of every kind the tables use."""


SAMPLE_PATH = f"{__name__}._sample"
GOOD_ROWS = [("`a`", "—"), ("`b`", "`0.0003`"), ("`c`", "`dict()`"), ("`d`", "`'trpo'`"), ("`e`", "`None`"),
             ("`*rest`", "—"), ("`f`", "`(64, 64)`"), ("`g`", "`Parameter`"), ("`**extra`", "—")]


def _page(rows, comment=f"<!-- signature: {SAMPLE_PATH} -->"):
    lines = ["## 文档", "", comment, "", "| 参数 | 默认值 | 说明 |", "| --- | --- | --- |"]
    lines += [f"| {name} | {default} | 说明文字 |" for name, default in rows]
    return "\n".join(lines) + "\n"


def test_parser_finds_the_table_and_its_target():
    tables = argument_tables(_page(GOOD_ROWS))
    assert len(tables) == 1 and tables[0]["target"] == SAMPLE_PATH
    assert tables[0]["rows"] == GOOD_ROWS


def test_a_correct_table_passes():
    assert table_problems(argument_tables(_page(GOOD_ROWS))[0], "sample") == []


def test_defaults_are_compared_by_value():
    assert default_matches("3e-4", 0.0003) and default_matches("dict()", {})
    assert default_matches("dict(hidden_sizes=(32, 32))", {"hidden_sizes": (32, 32)})
    assert default_matches("inspect.Parameter", inspect.Parameter)
    assert not default_matches("1e-3", 0.0003)
    assert not default_matches("[64, 64]", (64, 64))
    assert not default_matches("1", True)
    assert not default_matches("'npg'", "trpo")
    assert not default_matches("Signature", inspect.Parameter)


@pytest.mark.parametrize("change, complaint", [
    (lambda rows: rows[:1] + [("`b`", "`1e-3`")] + rows[2:], "the default of b"),
    (lambda rows: rows[:6] + rows[7:], "missing ['f']"),
    (lambda rows: [rows[1], rows[0]] + rows[2:], "in order"),
    (lambda rows: rows + [("`new`", "`1`")], "not in the signature ['new']"),
    (lambda rows: [("`a`", "`0`")] + rows[1:], "a has no default"),
    (lambda rows: [("a", "—")] + rows[1:], "as inline code"),
])
def test_a_wrong_table_is_reported(change, complaint):
    problems = table_problems(argument_tables(_page(change(list(GOOD_ROWS))))[0], "sample")
    assert any(complaint in problem for problem in problems), problems


def test_a_table_needs_its_signature_comment():
    tables = argument_tables(_page(GOOD_ROWS, comment="Some prose instead of the comment."))
    assert tables[0]["target"] is None
    assert "signature:" in table_problems(tables[0], "sample")[0]


def test_other_tables_are_not_argument_tables():
    assert argument_tables("| 键 | 值 |\n| --- | --- |\n| `a` | 1 |\n") == []


def test_english_autodoc_is_recognised():
    block = "```{eval-rst}\n.. autofunction:: spinup_lite.algos.ppo.ppo.ppo\n```\n"
    assert english_documents(block, "spinup_lite.algos.ppo.ppo.ppo")
    assert not english_documents(block, "spinup_lite.algos.vpg.vpg.vpg")
    members = "```{eval-rst}\n.. autoclass:: spinup_lite.utils.logx.Logger\n   :members:\n```\n"
    assert english_documents(members, "spinup_lite.utils.logx.Logger.log_tabular")


class _SampleClass:
    """A class with one member of every kind autodoc's ``:members:`` sorts out."""

    def __init__(self, size, scale=1.0):
        """Make it."""

    def documented(self, x, y=2):
        """A public method with a docstring: shown."""

    def undocumented(self, x):
        pass

    def _private(self, x):
        """Private: not shown."""

    @staticmethod
    def static(z=None):
        """A static method with a docstring: shown."""


class _SampleChild(_SampleClass):
    def own(self):
        """Defined here: shown; the inherited ones are not."""


def test_autodoc_members_are_the_ones_autodoc_shows():
    assert class_members(_SampleClass, "") == ["documented", "static"]
    assert class_members(_SampleChild, "") == ["own"]
    assert class_members(_SampleClass, "undocumented, documented") == ["undocumented", "documented"]
    page = (f":::{{eval-rst}}\n.. autoclass:: {__name__}._SampleClass\n   :members:\n   :special-members: __init__\n\n"
            f".. autofunction:: {SAMPLE_PATH}\n\n.. autoclass:: {__name__}._SampleChild\n:::\n")
    assert documented_objects(page) == [f"{__name__}._SampleClass", f"{__name__}._SampleClass.documented",
                                        f"{__name__}._SampleClass.static", SAMPLE_PATH, f"{__name__}._SampleChild"]
    assert english_documents(page, f"{__name__}._SampleClass.static")
    assert not english_documents(page, f"{__name__}._SampleClass.undocumented")
    assert not english_documents(page, f"{__name__}._SampleChild.own"), "no :members: on that directive"


def test_method_and_constructor_signatures_drop_self():
    assert signature_rows(resolve(f"{__name__}._SampleClass")) == [("size", inspect.Parameter.empty),
                                                                   ("scale", 1.0)]
    assert signature_rows(resolve(f"{__name__}._SampleClass.documented")) == [("x", inspect.Parameter.empty),
                                                                              ("y", 2)]
    assert signature_rows(resolve(f"{__name__}._SampleClass.static")) == [("z", None)]
    assert takes_arguments(f"{__name__}._SampleClass.documented")
    assert not takes_arguments(f"{__name__}._SampleChild.own")
