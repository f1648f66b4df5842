"""Rules for the Chinese pages that a reader would otherwise see broken.

* One line per paragraph. A line break inside a paragraph is a CommonMark *soft break*; MyST writes it to
  the HTML as a newline, and every browser but Firefox (and the Jupyter renderer) shows that newline as a
  space, also between two Chinese characters ("只会让 出问题的那项检查"). So no paragraph, list item or
  table-free prose block of a ``book/zh`` page may contain a soft break once it holds Chinese text.
* Chinese plot labels render: importing ``spinup_lite.book`` sets a CJK font for matplotlib, so a Chinese
  label draws without "Glyph ... missing" warnings; and no Chinese label on a page uses ``$...$`` maths,
  whose fonts have no Chinese glyphs at all.
* ``tr`` picks the page's language from the folder the page runs in.

The soft-break check parses each page with MyST's own Markdown parser, configured with the extensions of
``_config.yml``, so it sees what the book sees: code cells and other fences, ``$$`` maths, tables, HTML
blocks and the front matter are not paragraphs and are never flagged; the prose inside colon-fence
directives (``:::{prf:algorithm}``, admonitions) is parsed and checked too, after its option lines.
"""

from __future__ import annotations

import ast
import io
import logging
import warnings
from pathlib import Path

import pytest

from myst_pages import CJK, PARSER, directive_body, is_prose_directive

REPO_ROOT = Path(__file__).resolve().parents[2]
ZH_PAGES = sorted((REPO_ROOT / "book" / "zh").glob("*.md"))
ALL_PAGES = sorted((REPO_ROOT / "book").glob("*/*.md"))


def soft_breaks(text: str, first_line: int = 1) -> list[tuple[int, str]]:
    """(line number, the two lines joined by ' | ') of every soft break inside a paragraph with Chinese.

    ``first_line`` is the line number of the text's first line in its file (1-based).
    """
    found = []
    for token in PARSER.parse(text):
        if token.map is None:
            continue
        start = first_line + token.map[0]
        if token.type == "inline":
            if not CJK.search(token.content) or not token.children:
                continue
            lines = token.content.split("\n")
            line_index = 0
            for child in token.children:
                if child.type == "softbreak":
                    before, after = lines[line_index], lines[line_index + 1] if line_index + 1 < len(lines) else ""
                    found.append((start + line_index, f"{before.strip()} | {after.strip()}"))
                    line_index += 1
                elif child.type in ("code_inline", "math_inline", "math_inline_double"):
                    line_index += child.content.count("\n")  # a span that itself crosses lines
        elif token.type in ("colon_fence", "fence") and is_prose_directive(token):
            body, skipped = directive_body(token.content)
            found.extend(soft_breaks(body, start + 1 + skipped))
    return found


@pytest.mark.parametrize("page", ZH_PAGES, ids=lambda page: page.name)
def test_no_soft_break_inside_a_chinese_paragraph(page):
    breaks = soft_breaks(page.read_text(encoding="utf-8"))
    report = "\n".join(f"  book/zh/{page.name}:{line}: {joined}" for line, joined in breaks)
    assert not breaks, (
        f"{len(breaks)} line break(s) inside Chinese paragraphs of book/zh/{page.name}; browsers show each one "
        f"as a space between two characters. Write every Chinese paragraph and list item on one line:\n{report}"
    )


def test_soft_break_check_flags_only_real_soft_breaks():
    """Guard the checker: it flags a wrapped Chinese paragraph or list item, and nothing else below."""
    wrapped = "第一行中文，\n接着写下去。\n\n- 列表项里\n  也折了行\n\n> 引用里\n> 也一样\n"
    assert [line for line, _ in soft_breaks(wrapped)] == [1, 4, 7]
    inside_directive = ":::{prf:algorithm} 标题\n:label: zh-test\n\n算法里的\n一段话\n:::\n"
    assert [line for line, _ in soft_breaks(inside_directive)] == [4]

    not_soft_breaks = "\n".join([
        "---",
        "jupytext:",
        "  说明: 前置元数据里的中文",
        "---",
        "",
        "# 标题一",
        "## 标题二",
        "",
        "- 列表第一项",
        "- 列表第二项",
        "  - 嵌套的一项",
        "1. 编号列表",
        "2. 第二项",
        "",
        "| 英文 | 中文 |",
        "|---|---|",
        "| agent | 智能体 |",
        "| return | 回报 |",
        "",
        "$$",
        "G_t = \\text{回报}",
        "\\quad \\text{中文}",
        "$$",
        "",
        "\\begin{align}",
        "a &= \\text{中文} \\\\",
        "b &= \\text{第二行}",
        "\\end{align}",
        "",
        "```{code-cell} ipython3",
        "# 代码里的注释",
        "# 第二行注释",
        "x = 1",
        "```",
        "",
        "```bash",
        "echo 中文",
        "echo 第二行",
        "```",
        "",
        ":::{note}",
        ":class: 中文选项",
        ":name: 第二个选项",
        "一行中文正文。",
        ":::",
        "",
        "```{literalinclude} ../../spinup_lite/book.py",
        ":caption: 中文",
        ":language: python",
        "```",
        "",
        "<div>",
        "HTML 里的中文",
        "第二行",
        "</div>",
        "",
        "一段中文，行末有硬换行\\",
        "这不是软换行。",
        "",
        "(zh-label)=",
        "## 带标签的标题",
        "",
        "An English paragraph that",
        "wraps, as English may.",
        "",
    ])
    assert soft_breaks(not_soft_breaks) == []


def test_chinese_labels_render_without_missing_glyphs(caplog):
    """After ``import spinup_lite.book``, matplotlib draws Chinese text with a real font, not boxes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import spinup_lite.book  # noqa: F401  (sets the CJK font)

    with warnings.catch_warnings(), caplog.at_level(logging.WARNING, logger="matplotlib"):
        warnings.simplefilter("error")  # "Glyph ... missing from font(s)" is a UserWarning
        figure, axes = plt.subplots()
        axes.plot([0, 1], [-1, 1], label="回报 Gₜ")
        axes.set_xlabel("时间步 t（环境步数）")
        axes.set_ylabel("平均回报，−1 到 1")
        axes.set_title("折扣因子 γ = 0.90")
        axes.legend()
        figure.savefig(io.BytesIO(), format="png")
        plt.close(figure)
    glyph_messages = [record.getMessage() for record in caplog.records if "glyph" in record.getMessage().lower()]
    assert not glyph_messages, "matplotlib could not draw every character: " + "; ".join(glyph_messages[:3])


def tr_chinese_texts() -> list[tuple[str, str]]:
    """(page, Chinese text) of every ``tr(en, zh)`` call in the code cells of the book (f-string fields as 'X')."""
    import jupytext

    texts = []
    for page in ALL_PAGES:
        for cell in jupytext.read(page).cells:
            if cell.cell_type != "code":
                continue
            # IPython magics and shell escapes are not Python.
            source = "\n".join(line for line in cell.source.split("\n") if not line.lstrip().startswith(("%", "!")))
            try:
                tree = ast.parse(source)
            except SyntaxError:
                continue
            for node in ast.walk(tree):
                if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "tr"
                        and len(node.args) == 2):
                    chinese = node.args[1]
                    if isinstance(chinese, ast.Constant) and isinstance(chinese.value, str):
                        texts.append((page.relative_to(REPO_ROOT).as_posix(), chinese.value))
                    elif isinstance(chinese, ast.JoinedStr):
                        parts = [part.value if isinstance(part, ast.Constant) else "X" for part in chinese.values]
                        texts.append((page.relative_to(REPO_ROOT).as_posix(), "".join(parts)))
    return texts


def test_chinese_labels_on_the_pages_use_no_mathtext():
    """matplotlib's $...$ maths has no CJK glyphs: "奖励 $r_t$" draws boxes. Write symbols in Unicode (rₜ, γ)."""
    offending = [f"{page}: {text!r}" for page, text in tr_chinese_texts() if CJK.search(text) and "$" in text]
    assert not offending, "Chinese text passed to tr() must not use $...$ maths:\n" + "\n".join(offending)


def test_chinese_texts_on_the_pages_render(caplog):
    """Every Chinese string a page passes to tr() draws without a missing glyph (f-string fields as 'X')."""
    texts = [text for _, text in tr_chinese_texts()]
    if not texts:
        pytest.skip("no page uses tr() yet")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import spinup_lite.book  # noqa: F401

    with warnings.catch_warnings(), caplog.at_level(logging.WARNING, logger="matplotlib"):
        warnings.simplefilter("error")
        figure = plt.figure(figsize=(8, 0.3 * len(texts) + 1))
        for index, text in enumerate(texts):
            figure.text(0.01, 1 - (index + 1) / (len(texts) + 1), text.replace("\n", " "))
        figure.savefig(io.BytesIO(), format="png")
        plt.close(figure)
    glyph_messages = [record.getMessage() for record in caplog.records if "glyph" in record.getMessage().lower()]
    assert not glyph_messages, "matplotlib could not draw every character: " + "; ".join(glyph_messages[:3])


@pytest.mark.parametrize("folder, expected", [("zh", "中文"), ("en", "English"), ("elsewhere", "English")])
def test_tr_follows_the_folder_the_page_runs_in(tmp_path, monkeypatch, folder, expected):
    from spinup_lite.book import tr

    monkeypatch.delenv("SPINUP_LITE_LANG", raising=False)
    (tmp_path / folder).mkdir()
    monkeypatch.chdir(tmp_path / folder)
    assert tr("English", "中文") == expected


def test_tr_language_can_be_forced(tmp_path, monkeypatch):
    from spinup_lite.book import tr

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SPINUP_LITE_LANG", "zh")
    assert tr("English", "中文") == "中文"
