"""Mechanical rules for what a reader sees on the book's pages (issue 25), each failing with file:line.

* Bold renders: no rendered text still shows ``**``, and every ``**`` written to close a bold span can
  close one. CommonMark lets ``**`` close only when it is "right-flanking": after punctuation it must be
  followed by a space or punctuation, so ``**注意。**然后`` shows literal stars (or pairs with the wrong
  ``**`` further on). Keep the punctuation outside the bold: ``**注意**。然后``.
* Chapter links in Chinese prose are ``《{doc}`x`》``, with no space on either side: a ``{doc}`` renders the
  chapter's title, and a space beside Chinese text shows in every browser. A ``{doc}`` that opens a list
  item or a table cell is a label, not part of a sentence, and needs no 《》 (it still takes no space
  before Chinese text after it).
* One rendering per term: no Chinese page uses a variant that book/terminology.md rules out (its notes say
  不用“X”, 不写“X” ...), in prose or in the Chinese strings of its code cells. A variant inside a longer term
  of the table is that term (双 Q 学习 in 裁剪双 Q 学习), and a variant quoted on its own (“基准”) is
  talked about, not used. Every term the native reviews found missing is in the table.
* "The seed" is never the source document: an English page says "the original Spinning Up documentation"
  or "Spinning Up's Chinese edition", a Chinese page 原版 Spinning Up 文档 / 中文版. "seed" stays for random
  seeds; inline code and code cells are not checked.
* Theory and algorithm pages end with ``## Check yourself`` / ``## 自测`` (only the references may follow):
  3 to 5 dropdown admonitions, the same number in both languages.
* Each algorithm page with an exercise links it with {ref}, and the exercises page links back to the page.

Each rule is checked on today's pages and, through small examples, on itself.
"""

from __future__ import annotations

import ast
import io
import re
import sys
import tokenize
import unicodedata
from pathlib import Path

import pytest

from myst_pages import CJK, PARSER, REPO_ROOT, code_cells, directive_body, directive_name, prose

sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
import glossary  # noqa: E402  (the Sphinx extension that reads terminology.md for the tooltips)

BOOK = REPO_ROOT / "book"
EN_PAGES = sorted((BOOK / "en").glob("*.md"))
ZH_PAGES = sorted((BOOK / "zh").glob("*.md"))
SHARED_PAGES = [BOOK / "index.md", BOOK / "terminology.md"]  # reader-facing, outside the language folders
TERMINOLOGY = BOOK / "terminology.md"


def relative(page: Path) -> str:
    return page.relative_to(REPO_ROOT).as_posix()


def page_id(page: Path) -> str:
    return relative(page).removeprefix("book/")


def read(page: Path) -> str:
    return page.read_text(encoding="utf-8")


def report(page: Path, problems: list[tuple[int, str]]) -> str:
    return "\n".join(f"  {relative(page)}:{line}: {reason}" for line, reason in problems)


# --------------------------------------------------------------------------------------------------
# Bold that renders


def is_punctuation(char: str) -> bool:
    """CommonMark's "punctuation character": ASCII punctuation or a Unicode P* (or S*) character."""
    return bool(char) and (unicodedata.category(char)[0] in "PS")


def is_whitespace(char: str) -> bool:
    return char == "" or char.isspace()


def left_flanking(before: str, after: str) -> bool:
    """Can a ``**`` between these two characters open emphasis? ("" is the start or end of the text.)"""
    return not is_whitespace(after) and (
        not is_punctuation(after) or is_whitespace(before) or is_punctuation(before))


def right_flanking(before: str, after: str) -> bool:
    """Can a ``**`` between these two characters close emphasis?"""
    return not is_whitespace(before) and (
        not is_punctuation(before) or is_whitespace(after) or is_punctuation(after))


# Spans of inline source in which ``**`` is not a delimiter: code spans, $maths$, roles, escapes.
NOT_DELIMITERS = re.compile(r"(`+)[\s\S]*?(?<!`)\1(?!`)|\$\$[\s\S]*?\$\$|\$[^$\n]+\$|\\\*")


def bold_delimiters(source: str) -> list[int]:
    """Offsets of the ``**`` runs (exactly two asterisks) of an inline source, outside code and maths."""
    hidden = [False] * len(source)
    for match in NOT_DELIMITERS.finditer(source):
        hidden[match.start():match.end()] = [True] * (match.end() - match.start())
    offsets = []
    for match in re.finditer(r"(?<!\*)\*\*(?!\*)", source):
        if not hidden[match.start()]:
            offsets.append(match.start())
    return offsets


def bold_problems(text: str) -> list[tuple[int, str]]:
    """(line, reason) for each place of a page whose bold does not render as written."""
    problems = []
    for piece in prose(text):
        for child, line in piece.children():
            if child.type == "text" and "**" in child.content:
                at = child.content.index("**")
                shown = child.content[max(0, at - 12):at + 14]
                problems.append((line, f"renders literal ** in {shown!r}"))
        source = piece.inline.content
        delimiters = bold_delimiters(source)
        if len(delimiters) % 2:
            continue  # an odd count already leaves a literal ** above
        for number, offset in enumerate(delimiters):
            before = source[offset - 1] if offset else ""
            after = source[offset + 2] if offset + 2 < len(source) else ""
            line = piece.line + source.count("\n", 0, offset)
            context = source[max(0, offset - 8):offset + 10].replace("\n", " ")
            if number % 2 == 1 and not right_flanking(before, after):
                problems.append((line, f"this ** is meant to close bold but cannot ({before!r} before it, {after!r} "
                                       f"after it: keep the punctuation outside the bold): {context!r}"))
            elif number % 2 == 0 and not left_flanking(before, after):
                problems.append((line, f"this ** is meant to open bold but cannot ({before!r} before it, {after!r} "
                                       f"after it): {context!r}"))
    return sorted(set(problems))


@pytest.mark.parametrize("page", EN_PAGES + ZH_PAGES + SHARED_PAGES, ids=page_id)
def test_bold_renders(page):
    problems = bold_problems(read(page))
    assert not problems, (
        f"{len(problems)} bold span(s) of {relative(page)} do not render as written (a closing ** right after "
        f"punctuation and before a character does not close in CommonMark):\n{report(page, problems)}"
    )


def test_bold_check_flags_what_a_reader_would_see():
    assert [line for line, _ in bold_problems("**注意。**然后继续。\n")] == [1, 1]
    # Mis-paired: no literal stars are left, but the bold covers the wrong words.
    assert bold_problems("**第一句。**接着是**术语**，后文。\n")
    assert [line for line, _ in bold_problems("第一段。\n\n- 列表\n- **坏的。**项\n")] == [4, 4]
    assert bold_problems(":::{admonition} **问题。**真的？\n:class: dropdown\n答案。\n:::\n")
    fine = "\n".join([
        "**注意**。然后继续。",
        "**注意。** 然后继续。",
        "PPO 有两个变体。**PPO-Clip** 用裁剪。",
        "代码 `a ** b` 和 `**kwargs` 不算。",
        "数学 $x^{**}$ 也不算。",
        "**Note.** English works: punctuation, then a space.",
        "",
        "```{code-cell} ipython3",
        "print('**')",
        "```",
        "",
        "| **表头** | 值 |",
        "|---|---|",
        "| **加粗**。 | 1 |",
    ])
    assert bold_problems(fine) == []


# --------------------------------------------------------------------------------------------------
# Chapter links in Chinese prose: 《{doc}`x`》 without spaces

def role_target(content: str) -> str:
    """The target of a role's content: ``title <target>`` -> ``target``."""
    match = re.search(r"<([^<>]+)>\s*$", content)
    return (match.group(1) if match else content).strip()


def doc_link_problems(text: str) -> list[tuple[int, str]]:
    problems = []
    for piece in prose(text):
        children = list(piece.children())
        for index, (child, line) in enumerate(children):
            if child.type != "myst_role" or child.meta.get("name") != "doc":
                continue
            link = f"{{doc}}`{child.content}`"
            previous = children[index - 1][0] if index else None
            following = children[index + 1][0] if index + 1 < len(children) else None
            before = previous.content if previous is not None and previous.type == "text" else ""
            after = following.content if following is not None and following.type == "text" else ""
            at_start = all(c.type == "text" and not c.content.strip() for c, _ in children[:index])
            label = at_start and piece.where in ("list item", "table cell")
            chinese_around = bool(CJK.search(piece.inline.content))
            if not chinese_around:
                continue
            wrapped = before.endswith("《") and after.startswith("》")
            outer_before, outer_after = (before[:-1], after[1:]) if wrapped else (before, after)
            faults = []
            if re.search(r"\s$", outer_before) and CJK.search(outer_before.rstrip()[-1:] or ""):
                faults.append("a space before it")
            if re.match(r"\s", outer_after) and CJK.match(outer_after.lstrip()[:1] or ""):
                faults.append("a space after it")
            if not wrapped and not label:
                faults.append("no 《》 in a Chinese sentence")
            if faults:
                shown = f"《{link}》" if wrapped else link
                problems.append((line, f"{shown}: {', '.join(faults)}; write …《{link}》… with no space"))
    return sorted(set(problems))


@pytest.mark.parametrize("page", ZH_PAGES, ids=page_id)
def test_chapter_links_in_chinese_prose(page):
    problems = doc_link_problems(read(page))
    assert not problems, (
        f"{len(problems)} chapter link(s) of {relative(page)} are not written 《{{doc}}`x`》 without spaces:\n"
        + report(page, problems)
    )


def test_chapter_link_check():
    def lines(text):
        return [line for line, _ in doc_link_problems(text)]

    assert lines("见 {doc}`ppo` 一章。\n") == [1]  # space before, space after, no 《》: one place
    assert "a space before it, a space after it, no 《》" in doc_link_problems("见 {doc}`ppo` 一章。\n")[0][1]
    assert lines("先读{doc}`ppo`，再读别的。\n") == [1]  # no 《》
    assert lines("先读 《{doc}`ppo`》，再读。\n") == [1]  # space before 《
    assert lines("见《{doc}`ppo`》一章。\n\n另一段\n{doc}`td3`。\n") == [4]  # soft break: same paragraph
    assert lines("| 算法 | 章节 |\n|---|---|\n| PPO | 见 {doc}`ppo` |\n") == [3]
    fine = "\n".join([
        "见《{doc}`ppo`》一章，以及《{doc}`td3`》《{doc}`sac`》。",
        "",
        "- {doc}`ppo`：近端策略优化。",
        "- 《{doc}`td3`》：也可以加书名号。",
        "",
        "| 算法 | 章节 |",
        "|---|---|",
        "| PPO | {doc}`ppo` |",
        "",
        "An English sentence links {doc}`ppo` with spaces.",
        "",
        "See `{doc}` in code.",
    ])
    assert doc_link_problems(fine) == []


# --------------------------------------------------------------------------------------------------
# One rendering per term


def terminology_rows() -> list[tuple[str, str, str, str]]:
    """(English, 中文, symbol, note) of every row of book/terminology.md's tables, read as the glossary reads them."""
    return [(row.english, row.chinese, row.symbol, row.note) for row in glossary.terminology_rows(read(TERMINOLOGY))]


# In a note: 不用“X”, 不写“X”, 不混用“X”, 不与“X”混用, each possibly with several quoted forms (“X”“Y”、“Z”).
RULING_OUT = re.compile(r"(?:不用|不写|不混用|不与)((?:[、和或]?“[^”]+”)+)")


def forbidden_variants() -> dict[str, str]:
    """Variant -> the table's English term, from the notes of book/terminology.md."""
    variants = {}
    for english, _, _, note in terminology_rows():
        for group in RULING_OUT.findall(note):
            for variant in re.findall(r"“([^”]+)”", group):
                variants.setdefault(variant, english)
    return variants


def table_terms() -> list[str]:
    """Every Chinese rendering in the table (a cell "A；B" or "A / B" gives A and B)."""
    terms = []
    for _, chinese, _, _ in terminology_rows():
        for term in re.split(r"[；;/]", chinese):
            term = re.sub(r"（[^）]*）", "", term).strip()
            if term:
                terms.append(term)
    return terms


FORBIDDEN = forbidden_variants()
TABLE_TERMS = table_terms()


def variant_uses(text: str) -> list[tuple[int, str]]:
    """(offset, variant) of each use of a ruled-out variant in a piece of Chinese text."""
    uses = []
    for variant in FORBIDDEN:
        for match in re.finditer(re.escape(variant), text):
            start, end = match.span()
            if text[start - 1:start] == "“" and text[end:end + 1] == "”":
                continue  # quoted: talked about, not used
            inside_a_term = any(
                variant in term and term != variant and any(
                    hit.start() <= start and end <= hit.end() for hit in re.finditer(re.escape(term), text))
                for term in TABLE_TERMS)
            if not inside_a_term:
                uses.append((start, end, variant))
    # 续跑点 is one use, not also one of 续跑: drop a use that lies inside a longer one.
    return [(start, variant) for start, end, variant in uses
            if not any(s <= start and end <= e and (s, e) != (start, end) for s, e, _ in uses)]


def python_strings(source: str):
    """(line within the source, text) of every string literal of a code cell that holds Chinese."""
    cleaned = "\n".join("" if line.lstrip().startswith(("%", "!")) else line for line in source.split("\n"))
    try:
        for token in tokenize.generate_tokens(io.StringIO(cleaned).readline):
            if token.type == tokenize.STRING and CJK.search(token.string):
                yield token.start[0] - 1, token.string
            elif getattr(tokenize, "FSTRING_MIDDLE", None) == token.type and CJK.search(token.string):
                yield token.start[0] - 1, token.string
    except (tokenize.TokenError, IndentationError, SyntaxError):
        return


def term_problems(text: str) -> list[tuple[int, str]]:
    problems = []
    for piece in prose(text):
        for child, line in piece.children():
            if child.type != "text":
                continue
            for _, variant in variant_uses(child.content):
                problems.append((line, f"“{variant}”: the terminology table rules it out ({FORBIDDEN[variant]})"))
    for source, first_line in code_cells(text):
        for offset, string in python_strings(source):
            for _, variant in variant_uses(string):
                problems.append((first_line + offset,
                                 f"“{variant}” in a string a code cell shows: the terminology table rules it out "
                                 f"({FORBIDDEN[variant]})"))
    return sorted(set(problems))


def test_terminology_rules_out_the_variants_the_reviews_found():
    expected = {"续跑", "续跑点", "接着跑", "继续训练", "前置章节", "前置知识", "单元格", "优化器步", "Q 学习",
                "阴影带宽", "底本", "中文译本"}
    assert expected <= set(FORBIDDEN), f"book/terminology.md's notes should rule out {sorted(expected - set(FORBIDDEN))}"


def test_no_ruled_out_variant_is_a_term_of_the_table():
    clashes = [(variant, term) for variant in FORBIDDEN for term in TABLE_TERMS if term == variant]
    assert not clashes, f"book/terminology.md both uses and rules out: {clashes}"


@pytest.mark.parametrize("page", ZH_PAGES, ids=page_id)
def test_one_rendering_per_term(page):
    problems = term_problems(read(page))
    assert not problems, (
        f"{len(problems)} variant(s) of {relative(page)} that book/terminology.md rules out (use the table's term):\n"
        + report(page, problems)
    )


def test_term_check():
    assert [line for line, _ in term_problems("从续跑点接着跑。\n")] == [1, 1]
    assert term_problems("TD3 用裁剪双 Q 学习。中文版把它译作“基准”。\n") == []
    cell = "```{code-cell} ipython3\nprint(tr('code cell', '单元格'))\n```\n"
    assert [line for line, _ in term_problems("正文。\n\n" + cell)] == [4]
    assert term_problems("```bash\n# 单元格\n```\n") == []


# Terms the two native reviews (zh-review-A §3.2, zh-review-B §3.2) found in the pages but not in the table.
REVIEWED_MISSING_TERMS = [
    "状态-动作对", "梯度步", "步长", "性能指标", "测试回合", "回合回报", "实验名", "样本估计", "估计量", "全批次",
    "KL 上限", "类别分布", "标准化", "均方误差", "回归", "拟合", "局部最优", "动作边界", "控制代价", "回溯系数",
    "同轨动作值函数", "策略梯度定理", "黑塞矩阵-向量乘积", "拉格朗日对偶", "自动微分", "惩罚系数", "值函数裁剪",
    "梯度范数裁剪", "过拟合", "泛化误差", "文档字符串", "占位符", "会话",
    "深度确定性策略梯度", "双延迟 DDPG", "软演员-评论家", "信赖域策略优化", "近端策略优化",
    "高估", "目标策略", "软贝尔曼备份", "目标熵", "权衡系数", "变量替换", "雅可比矩阵", "奈特", "更新时间表",
    "状态值网络", "OU 噪声", "总体标准差", "批归一化", "优先经验回放", "TD 误差", "进化策略", "预热",
    "行动进程", "学习进程", "臂", "最优臂", "rendezvous", "预备知识", "中文版", "原版 Spinning Up 文档",
]


def test_terms_the_reviews_found_missing_are_in_the_table():
    missing = [term for term in REVIEWED_MISSING_TERMS if term not in TABLE_TERMS]
    assert not missing, f"add to book/terminology.md (English | 中文 | symbol | note): {missing}"


# --------------------------------------------------------------------------------------------------
# Never "the seed" for the source document

# English: "the seed" with a possessive or a verb of a text (the seed's list, the seed says/names/writes ...),
# "seed" before the name of a part of a text (seed L2085, the seed text/era/translation), or "the seed" after
# a preposition that points into a document (in the seed, than the seed's). A seed with another determiner
# (a seed's return, one seed, each seed) or a number (seed 0, seeds) is a random seed.
SEED_AS_SOURCE_EN = re.compile(
    r"\bthe\s+seed(?:['’]s\b"
    r"|\s+(?:says|said|names|named|writes|wrote|has|had|gives|gave|lists|listed|uses|used|calls|called|translates"
    r"|renders|spells|puts|keeps|drops|omits|notes|explains|describes|defines|shows|mentions|reads|cites"
    r"|counts|adds|links|states|claims|recommends|suggests|includes|contains|follows)\b)"
    r"|\bseed\s+(?:L\d+|(?:lines?|text|era|doc|docs|document|documents|documentation|translation|edition|version"
    r"|original|pages?|list)\b)"
    r"|\b(?:in|than|like|unlike|follows?|following|per|as|from) the seed\b(?!\s*(?:alone|\d|=|value))",
    re.IGNORECASE,
)
# Chinese: 种子 named as a text (种子文档, 种子的列表, 种子给出, 种子把 …, 比种子多 …).
SEED_AS_SOURCE_ZH = re.compile(
    r"种子(?:文档|文本|原文|清单|的?译文|的?列表|的?原文|的?写法|的?说法|的?标题|版|页|里|中的|给出|把|说|写|称|叫|译|列|提到|没有)"
    r"|(?:比|按|照|据|依)种子(?!数)"
)


def seed_problems(text: str) -> list[tuple[int, str]]:
    problems = []
    for piece in prose(text):
        for child, line in piece.children():
            if child.type != "text":
                continue
            for pattern in (SEED_AS_SOURCE_EN, SEED_AS_SOURCE_ZH):
                for match in pattern.finditer(child.content):
                    context = child.content[max(0, match.start() - 15):match.end() + 10]
                    problems.append((line, f"{match.group(0)!r} calls the source document 'the seed' ({context!r}); "
                                           "write the original Spinning Up documentation / 中文版 / 原版文档"))
    return sorted(set(problems))


@pytest.mark.parametrize("page", EN_PAGES + ZH_PAGES + SHARED_PAGES, ids=page_id)
def test_the_source_document_is_never_the_seed(page):
    problems = seed_problems(read(page))
    assert not problems, (
        f"{len(problems)} place(s) of {relative(page)} call the source document 'the seed':\n" + report(page, problems)
    )


def test_seed_check():
    flagged = [
        "The seed's translation is wrong.",
        "See seed L2085 for the table.",
        "Here the seed says otherwise.",
        "As in the seed, we keep it.",
        "种子给出的是旧版本。",
        "种子的译文有误。",
        "所以比种子多三篇。",
        "种子文档作“非监督”。",
    ]
    for sentence in flagged:
        assert seed_problems(sentence + "\n"), sentence
    fine = [
        "Train three seeds.",
        "The run with seed 0 and seed=10, or `--seed 20`.",
        "Pick a random seed; one seed per setting; the same seed; differ only in their seed.",
        "The gap can come from the seed alone, never the seed: runs share a folder.",
        "A single seed has no standard error, so a seed's return is one number; the seed is set once.",
        "随机种子 0。",
        "种子 0、10、20 的回报，每个种子一条曲线，种子不同，种子数为 3。",
        "用同样的参数和种子训练，单凭种子就可能出现。",
        "Inline `the seed's` code is not prose.",
    ]
    for sentence in fine:
        assert not seed_problems(sentence + "\n"), sentence


# --------------------------------------------------------------------------------------------------
# Check yourself

CHECK_YOURSELF_PAGES = ["rl_intro1", "rl_intro2", "rl_intro3", "extra_pg_proof1", "extra_pg_proof2", "vpg", "trpo",
                        "ppo", "ddpg", "td3", "sac", "benchmarks", "debugging"]
CHECK_YOURSELF = {"en": "Check yourself", "zh": "自测"}
REFERENCES = {"References", "参考", "参考文献"}


def level_two_sections(text: str) -> list[tuple[str, int, list]]:
    """(title, line, block tokens) of each ``##`` section of a page (the tokens up to the next ``##``)."""
    tokens = PARSER.parse(text)
    sections = []
    for index, token in enumerate(tokens):
        if token.type == "heading_open" and token.tag == "h2":
            sections.append((tokens[index + 1].content.strip(), token.map[0] + 1, []))
        elif sections:
            sections[-1][2].append(token)
    return sections


def dropdown_questions(tokens) -> list[int]:
    """Lines of the dropdown admonitions among a section's top-level block tokens."""
    lines = []
    for token in tokens:
        if token.type in ("colon_fence", "fence") and directive_name(token) == "admonition":
            options = token.content.split("\n")[:directive_body(token.content)[1]]
            classes = next((line.split(":", 2)[2].split() for line in options if line.startswith(":class:")), [])
            if "dropdown" in classes:
                lines.append(token.map[0] + 1)
    return lines


def check_yourself(page: Path, language: str) -> tuple[list[int] | None, list[str]]:
    """(lines of the questions, or None without the section; problems) of one page."""
    sections = level_two_sections(read(page))
    titles = [title for title, _, _ in sections]
    wanted = CHECK_YOURSELF[language]
    if wanted not in titles:
        return None, [f"{relative(page)}: no `## {wanted}` section"]
    position = titles.index(wanted)
    title, line, tokens = sections[position]
    problems = []
    after = [other for other in titles[position + 1:] if other not in REFERENCES]
    if after:
        problems.append(f"{relative(page)}:{line}: `## {wanted}` must be the last section (only the references "
                        f"may follow), but {after} come after it")
    questions = dropdown_questions(tokens)
    if not 3 <= len(questions) <= 5:
        problems.append(f"{relative(page)}:{line}: `## {wanted}` has {len(questions)} dropdown questions "
                        "(:::{admonition} … + :class: dropdown); it needs 3 to 5")
    return questions, problems


@pytest.mark.parametrize("name", CHECK_YOURSELF_PAGES)
def test_check_yourself_section(name):
    english, english_problems = check_yourself(BOOK / "en" / f"{name}.md", "en")
    chinese, chinese_problems = check_yourself(BOOK / "zh" / f"{name}.md", "zh")
    problems = english_problems + chinese_problems
    if english is not None and chinese is not None and len(english) != len(chinese):
        problems.append(f"book/en/{name}.md has {len(english)} questions, book/zh/{name}.md {len(chinese)}: "
                        "twins ask the same questions")
    assert not problems, "\n".join(problems)


def test_check_yourself_counts_dropdowns_only():
    page = "\n".join([
        "# T", "", "## Check yourself", "",
        ":::{admonition} Why?", ":class: dropdown", "Because.", ":::", "",
        ":::{admonition} And?", ":class: dropdown tip", "So.", ":::", "",
        ":::{note}", "Not a question.", ":::", "",
        ":::{admonition} Open", "Not hidden.", ":::", "",
        "## References", "",
    ])
    sections = level_two_sections(page)
    assert [title for title, _, _ in sections] == ["Check yourself", "References"]
    assert dropdown_questions(sections[0][2]) == [5, 10]


# --------------------------------------------------------------------------------------------------
# Exercises and the algorithm pages link each other

EXERCISES = {"ppo": "1-2", "td3": "1-3", "trpo": "2-1", "ddpg": "2-2"}


def roles(text: str, name: str) -> list[tuple[int, str]]:
    """(line, target) of every ``{name}`` role in a page's prose."""
    found = []
    for piece in prose(text):
        for child, line in piece.children():
            if child.type == "myst_role" and child.meta.get("name") == name:
                found.append((line, role_target(child.content)))
    return found


def exercise_sections(text: str) -> dict[str, tuple[int, str]]:
    """Label -> (line, Markdown from the label to the next label or heading of the same or higher level)."""
    lines = text.split("\n")
    sections = {}
    for index, line in enumerate(lines):
        match = re.match(r"^\((\w+-exercise-[\w-]+)\)=\s*$", line)
        if not match:
            continue
        end = index + 1
        level = None
        while end < len(lines):
            heading = re.match(r"^(#+)\s", lines[end])
            if heading and level is None:
                level = len(heading.group(1))
            elif heading and len(heading.group(1)) <= level:
                break
            elif re.match(r"^\(\w+-exercise-[\w-]+\)=\s*$", lines[end]):
                break
            end += 1
        sections[match.group(1)] = (index + 1, "\n".join(lines[index:end]))
    return sections


@pytest.mark.parametrize("language", ["en", "zh"])
@pytest.mark.parametrize("name", sorted(EXERCISES))
def test_algorithm_page_and_its_exercise_link_each_other(name, language):
    label = f"{language}-exercise-{EXERCISES[name]}"
    page = BOOK / language / f"{name}.md"
    exercises = BOOK / language / "exercises.md"
    problems = []
    if label not in [target for _, target in roles(read(page), "ref")]:
        problems.append(f"{relative(page)}: no {{ref}}`{label}` link to its exercise")
    sections = exercise_sections(read(exercises))
    if label not in sections:
        problems.append(f"{relative(exercises)}: no label ({label})=")
    else:
        line, section = sections[label]
        if name not in [target.split("/")[-1] for _, target in roles(section, "doc")]:
            problems.append(f"{relative(exercises)}:{line}: the exercise ({label}) does not link back to "
                            f"{{doc}}`{name}`")
    assert not problems, "\n".join(problems)


# --------------------------------------------------------------------------------------------------
# Tables a code cell prints: padded by display width where a column may hold Chinese

# Calls and methods that hand on the Chinese of their argument or object (sorted(labels), labels.items()).
PASSING_ON = {"sorted", "list", "tuple", "zip", "enumerate", "reversed", "dict", "set", "str", "max", "min", "next",
              "iter"}
PASSING_ON_METHODS = {"items", "values", "keys", "get", "strip", "format", "replace", "upper", "lower", "title",
                      "copy", "pop", "setdefault", "split"}
# The format-spec mini-language: [[fill]align][sign][z][#][0][width][grouping][.precision][type]
# A %-conversion: %[(key)][flags][width][.precision]type
PERCENT_CONVERSION = re.compile(r"%(?:\([^)]*\))?[-#0 +]*(\d*)(?:\.\d+)?([a-zA-Z%])")
FORMAT_SPEC = re.compile(r"^(?:.?[<>=^])?[+\- ]?z?#?0?(?P<width>\d+)?[_,]?(?:\.\d+)?(?P<type>[bcdeEfFgGnosxX%])?$")


def target_names(target) -> set[str]:
    """The names a for-loop or assignment target binds (d[k] = ... counts as binding d)."""
    names = set()
    for node in ast.walk(target):
        if isinstance(node, ast.Name):
            names.add(node.id)
    return names


def may_hold_chinese(node, names: set[str]) -> bool:
    """Can this expression's value be (or contain) Chinese text? ``names``: variables already known to."""
    def bound(generators) -> set[str]:
        inner = set(names)
        for generator in generators:
            if may_hold_chinese(generator.iter, inner):
                inner |= target_names(generator.target)
        return inner

    if isinstance(node, ast.Constant):
        return isinstance(node.value, str) and bool(CJK.search(node.value))
    if isinstance(node, ast.Name):
        return node.id in names
    if isinstance(node, ast.Call):
        function = node.func
        arguments = list(node.args) + [keyword.value for keyword in node.keywords]
        if isinstance(function, ast.Name):
            if function.id == "tr" or function.id in names:
                return True
            return function.id in PASSING_ON and any(may_hold_chinese(argument, names) for argument in arguments)
        if isinstance(function, ast.Attribute) and function.attr in PASSING_ON_METHODS:
            return may_hold_chinese(function.value, names) or any(may_hold_chinese(a, names) for a in arguments)
        return False
    if isinstance(node, (ast.Subscript, ast.Starred)):
        return may_hold_chinese(node.value, names)
    if isinstance(node, ast.JoinedStr):
        return any(may_hold_chinese(part.value if isinstance(part, ast.FormattedValue) else part, names)
                   for part in node.values)
    if isinstance(node, ast.BinOp):
        return may_hold_chinese(node.left, names) or may_hold_chinese(node.right, names)
    if isinstance(node, ast.IfExp):
        return may_hold_chinese(node.body, names) or may_hold_chinese(node.orelse, names)
    if isinstance(node, (ast.List, ast.Tuple, ast.Set)):
        return any(may_hold_chinese(element, names) for element in node.elts)
    if isinstance(node, ast.Dict):
        return any(may_hold_chinese(part, names) for part in node.keys + node.values if part is not None)
    if isinstance(node, (ast.ListComp, ast.SetComp, ast.GeneratorExp)):
        return may_hold_chinese(node.elt, bound(node.generators))
    if isinstance(node, ast.DictComp):
        inner = bound(node.generators)
        return may_hold_chinese(node.key, inner) or may_hold_chinese(node.value, inner)
    return False


def chinese_names(trees) -> set[str]:
    """Every variable (and function) of a page's code cells that may hold Chinese, to a fixed point."""
    names: set[str] = set()
    while True:
        before = len(names)
        for tree in trees:
            for node in ast.walk(tree):
                if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)) and node.value is not None:
                    if may_hold_chinese(node.value, names):
                        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                        for target in targets:
                            names |= target_names(target)
                elif isinstance(node, (ast.For, ast.comprehension)) and may_hold_chinese(node.iter, names):
                    names |= target_names(node.target)
                elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                      and node.func.attr in ("append", "extend", "insert", "update", "add")
                      and isinstance(node.func.value, ast.Name)
                      and any(may_hold_chinese(argument, names) for argument in node.args)):
                    names.add(node.func.value.id)
                elif isinstance(node, (ast.FunctionDef, ast.Lambda)):
                    body = node.body if isinstance(node, ast.FunctionDef) else [node.body]
                    returns = [n.value for part in body for n in ast.walk(part)
                               if isinstance(n, ast.Return) and n.value is not None]
                    if isinstance(node, ast.Lambda):
                        returns = [node.body]
                    if isinstance(node, ast.FunctionDef) and any(may_hold_chinese(value, names) for value in returns):
                        names.add(node.name)
        if len(names) == before:
            return names


def padding_problems(text: str) -> list[tuple[int, str]]:
    """(line, reason) of each place a code cell pads a value that may be Chinese by counting characters."""
    cells = []
    for source, first_line in code_cells(text):
        cleaned = "\n".join("" if line.lstrip().startswith(("%", "!")) else line for line in source.split("\n"))
        try:
            cells.append((ast.parse(cleaned), first_line))
        except SyntaxError:
            continue
    names = chinese_names([tree for tree, _ in cells])
    problems, padded = [], {}
    for tree, first_line in cells:
        for node in ast.walk(tree):
            line = first_line + getattr(node, "lineno", 1) - 1
            if isinstance(node, ast.FormattedValue) and isinstance(node.format_spec, ast.JoinedStr):
                parts = node.format_spec.values
                if not all(isinstance(part, ast.Constant) for part in parts):
                    continue
                spec = FORMAT_SPEC.match("".join(part.value for part in parts))
                if (spec and spec.group("width") and spec.group("type") in (None, "s")
                        and may_hold_chinese(node.value, names)):
                    padded.setdefault(line, []).append(f"{{{ast.unparse(node.value)}:{spec.group(0)}}}")
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr in ("ljust", "rjust", "center") and may_hold_chinese(node.func.value, names)):
                problems.append((line, f"{ast.unparse(node)} pads a value that may be Chinese by characters; use "
                                       "spinup_lite.book.pad or format_table"))
            elif (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mod) and isinstance(node.left, ast.Constant)
                  and isinstance(node.left.value, str)):
                conversions = [(width, kind) for width, kind in PERCENT_CONVERSION.findall(node.left.value)
                               if kind != "%"]
                values = node.right.elts if isinstance(node.right, ast.Tuple) else [node.right]
                for (width, kind), value in zip(conversions, values):
                    if width and kind == "s" and may_hold_chinese(value, names):
                        problems.append((line, f"{node.left.value!r} % …: %{width}s pads {ast.unparse(value)}, which "
                                               "may be Chinese, by characters; use spinup_lite.book.format_table"))
    for line, fields in padded.items():
        problems.append((line, f"{', '.join(fields)} pad(s) values that may be Chinese by characters; print the "
                               "table with spinup_lite.book.format_table (or pad with spinup_lite.book.pad)"))
    return sorted(set(problems))


@pytest.mark.parametrize("page", ZH_PAGES, ids=page_id)
def test_printed_tables_pad_chinese_by_display_width(page):
    problems = padding_problems(read(page))
    assert not problems, (
        f"{len(problems)} place(s) in the code cells of {relative(page)} pad text that is Chinese on this page with "
        "f-string or str padding, which counts a Han character as one column (it takes two):\n"
        + report(page, problems)
    )


def test_padding_check():
    def lines(code):
        return [line for line, _ in padding_problems("```{code-cell} ipython3\n" + code + "\n```\n")]

    assert lines("print(f\"{tr('defines', '定义'):8}: x\")") == [2]
    assert lines("names = tr(['a', 'b'], ['甲', '乙'])\nfor name, value in zip(names, [1, 2]):\n"
                 "    print(f'{name:>24}: {value:+.3f}')") == [4]
    assert lines("W = {tr('a', '甲'): 1}\nE = {n: w for n, w in W.items()}\nfor n, g in E.items():\n"
                 "    print(f'{n:<22}{E[n]:>14.0f}')") == [5]
    assert lines("rows = [(tr('a', '甲'), 1)]\nprint('\\n'.join(f'{a:10}{b:5}' for a, b in rows))") == [3]
    assert lines("label = tr('x', '某')\nprint(label.ljust(10))") == [3]
    assert lines("label = tr('x', '某')\nprint('%-10s %5.1f' % (label, 1.0))") == [3]
    assert lines("label = tr('x', '某')\nprint('%-10s %s' % ('run', label))") == []
    fine = "\n".join([
        "for name in ['ppo', 'sac']:",
        "    print(f'{name:10}{3.0:8.2f}')",  # English values
        "x = tr('a', '甲')",
        "print(f'{x}: {1.5:10.2f}')",  # Chinese, but not padded
        "print(f'{len(x):5d}')",  # a number
        "print(format_table([[x, 1]]))",
    ])
    assert lines(fine) == []


# --------------------------------------------------------------------------------------------------
# A Chinese page names the interface as the reader sees it

def interface_labels() -> dict[str, str]:
    """The theme's English labels of three words or more -> what a Chinese page shows instead."""
    import sys

    sys.path.insert(0, str(BOOK / "_ext"))
    import zh_interface

    return {english: chinese for english, chinese in zh_interface.CHINESE.items() if len(english.split()) >= 3}


def interface_label_problems(text: str) -> list[tuple[int, str]]:
    labels = interface_labels()
    problems = []
    for piece in prose(text):
        for child, line in piece.children():
            if child.type == "text":
                for english, chinese in labels.items():
                    if english in child.content:
                        problems.append((line, f"“{english}”: a Chinese page shows this button as “{chinese}”"))
    return sorted(set(problems))


@pytest.mark.parametrize("page", ZH_PAGES, ids=page_id)
def test_chinese_prose_names_the_interface_in_chinese(page):
    problems = interface_label_problems(read(page))
    assert not problems, f"{relative(page)} names interface labels in English:\n" + report(page, problems)


def test_interface_label_check():
    assert [line for line, _ in interface_label_problems("点击“Show code cell source”查看。\n")] == [1]
    assert interface_label_problems("点击“显示代码单元的源代码”查看。\n") == []
