"""The glossary tooltips (book/_ext/glossary.py) read from book/terminology.md.

The real table: every definition row names a term of the topic tables and its Chinese definition uses no
rendering the table rules out (the same lint as the pages', tests/book/test_page_rules.py). A throw-away
Sphinx project: the first use of a term in prose gets the tooltip, later uses, code and headings do not.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
EXTENSIONS = REPO_ROOT / "book" / "_ext"
sys.path.insert(0, str(EXTENSIONS))

import glossary  # noqa: E402
from test_page_rules import FORBIDDEN, variant_uses  # noqa: E402  (the lint of ruled-out renderings)

TERMINOLOGY_TEXT = (REPO_ROOT / glossary.TERMINOLOGY).read_text(encoding="utf-8")


def test_every_definition_names_a_term_of_the_tables():
    terms = {row.english for row in glossary.terminology_rows(TERMINOLOGY_TEXT)}
    definitions = glossary.definition_rows(TERMINOLOGY_TEXT)
    assert len(definitions) >= 40
    unknown = sorted(set(definitions) - terms)
    assert not unknown, f"book/terminology.md defines terms its tables do not list (use the English cell as is): {unknown}"
    empty = sorted(english for english, (en, zh) in definitions.items() if not en or not zh)
    assert not empty, f"book/terminology.md: a definition row needs both an English and a Chinese definition: {empty}"


def test_chinese_definitions_use_no_ruled_out_rendering():
    problems = [(english, variant) for english, (_, zh) in glossary.definition_rows(TERMINOLOGY_TEXT).items()
                for _, variant in variant_uses(zh)]
    assert not problems, f"book/terminology.md's definitions use renderings its notes rule out: {problems}"
    assert FORBIDDEN, "the lint found no ruled-out rendering at all: is it reading the table?"


def test_the_glossary_is_the_table_and_the_lint_reads_the_same_rows():
    rows = glossary.terminology_rows(TERMINOLOGY_TEXT)
    assert len(rows) > 200 and all(row.english and row.chinese for row in rows)
    definitions = {english for english, _ in glossary.definition_rows(TERMINOLOGY_TEXT).values()}
    assert not any(row.chinese in definitions for row in rows), "the definitions table was read as a topic table"


@pytest.mark.parametrize("cell, forms", [
    ("policy gradient", ["policy gradient"]),
    ("reinforcement learning (RL)", ["reinforcement learning"]),
    ("fully / partially observed", ["fully observed", "partially observed"]),
    ("discrete / continuous action space", ["discrete action space", "continuous action space"]),
    ("action-value function, Q-function", ["action-value function", "Q-function"]),
    ("return", []),  # an everyday word too ("returns the action")
])
def test_english_forms(cell, forms):
    assert glossary.english_forms(cell) == forms


@pytest.mark.parametrize("cell, forms", [
    ("同轨策略；同轨算法", ["同轨策略", "同轨算法"]),
    ("强化学习（RL）", ["强化学习"]),
    ("rollout（保留英文）", []),
    ("臂", []),  # one character matches inside too many words (机械臂)
])
def test_chinese_forms(cell, forms):
    assert glossary.chinese_forms(cell) == forms


TABLE = """# Terms

## Topic

| English | 中文 | Symbol · 符号 | Note · 说明 |
|---|---|---|---|
| policy | 策略 | $\\pi$ | |
| policy gradient | 策略梯度 | | not 政策梯度 · 不用“政策梯度” |
| agent | 智能体 | | |

## One-line definitions · 一句话定义

| English | Definition | 定义 |
|---|---|---|
| policy gradient | the gradient of the expected return | 期望回报的梯度 |
"""

PAGES = {
    "book/en/page.md": "# Policy gradient\n\nThe `policy gradient` in code. The policy gradient moves the policy.\n"
                       "Later, the policy gradient again, and an agent.\n",
    "book/zh/page.md": "# 策略梯度\n\n策略梯度（policy gradient）推动策略。再说一次策略梯度。\n",
}


def test_first_use_on_a_page_gets_the_tooltip(tmp_path):
    source = tmp_path / "src"
    (source / "book").mkdir(parents=True)
    (source / "book" / "terminology.md").write_text(TABLE, encoding="utf-8")
    for name, text in PAGES.items():
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        (source / name).write_text(text, encoding="utf-8")
    (source / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(EXTENSIONS)!r})\n"
        "extensions = ['myst_parser', 'glossary']\nproject = 'glossary'\nhtml_theme = 'basic'\n",
        encoding="utf-8")
    (source / "index.md").write_text("# Index\n\n```{toctree}\nbook/en/page\nbook/zh/page\nbook/terminology\n```\n",
                                     encoding="utf-8")
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(source), str(tmp_path / "out")],
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    english = (tmp_path / "out" / "book" / "en" / "page.html").read_text(encoding="utf-8")
    chinese = (tmp_path / "out" / "book" / "zh" / "page.html").read_text(encoding="utf-8")
    terminology = (tmp_path / "out" / "book" / "terminology.html").read_text(encoding="utf-8")

    tooltip = '<span class="glossary-term" tabindex="0" data-gloss="策略梯度 — the gradient of the expected return">'
    assert english.count(tooltip) == 1, english
    assert f"The {tooltip}policy gradient</span> moves the" in english  # not the heading, not the code
    assert english.count('data-gloss="策略 — ') == 0 and english.count('data-gloss="策略"') == 1  # no definition: the term
    assert 'data-gloss="智能体"' in english
    assert english.count("glossary-term") == 3

    assert chinese.count('data-gloss="policy gradient — 期望回报的梯度"') == 1
    assert '<span class="glossary-term" tabindex="0" data-gloss="policy gradient — 期望回报的梯度">策略梯度</span>（policy gradient）' in chinese
    assert chinese.count('data-gloss="policy"') == 1  # 推动策略: 策略 alone, after 策略梯度 took its span
    assert "glossary-term" not in terminology  # the table itself is not glossed
