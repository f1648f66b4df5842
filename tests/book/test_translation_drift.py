"""The translation-drift guard (book/_ext/translation_drift.py, scripts/book/drift.py).

Every Chinese page records a hash of its English twin's prose; the real tree must match, a changed English
page in a fixture must not, and a draft build of a lagging page shows the note while a strict build fails.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
EXTENSIONS = REPO_ROOT / "book" / "_ext"
sys.path.insert(0, str(EXTENSIONS))

import translation_drift  # noqa: E402

CHINESE_PAGES = sorted((REPO_ROOT / "book" / "zh").glob("*.md"))

ENGLISH = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---

# A page

The agent acts, the environment answers
with a reward.

```{code-cell} ipython3
print("hello")
```

The end.
"""

CHINESE = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3 (zh)
  language: python
  name: python3
---

# 一页

智能体做出动作，环境给出奖励。

```{code-cell} ipython3
print("hello")
```

完。
"""


@pytest.fixture
def twins(tmp_path):
    """book/en/page.md and book/zh/page.md in a throw-away tree, the Chinese one renewed."""
    (tmp_path / "book" / "en").mkdir(parents=True)
    (tmp_path / "book" / "zh").mkdir(parents=True)
    english, chinese = tmp_path / "book" / "en" / "page.md", tmp_path / "book" / "zh" / "page.md"
    english.write_text(ENGLISH, encoding="utf-8")
    chinese.write_text(CHINESE, encoding="utf-8")
    assert translation_drift.renew(chinese)
    return english, chinese


@pytest.mark.parametrize("page", CHINESE_PAGES, ids=lambda page: page.stem)
def test_every_chinese_page_follows_its_english_twin(page):
    message = translation_drift.problem(page, shown_as=str(page.relative_to(REPO_ROOT)))
    assert message is None, message


def test_a_renewed_page_passes_and_renewing_twice_changes_nothing(twins):
    english, chinese = twins
    assert translation_drift.problem(chinese) is None
    assert not translation_drift.renew(chinese)
    text = chinese.read_text(encoding="utf-8")
    assert text.count(translation_drift.KEY) == 1
    # Only the record line was added: the rest of the page is as it was.
    assert text.replace(f"{translation_drift.KEY}: {translation_drift.recorded_hash(text)}\n", "") == CHINESE


def test_changed_english_prose_fails_in_one_line_naming_page_and_command(twins):
    english, chinese = twins
    english.write_text(ENGLISH.replace("with a reward.", "with a reward and the next state."), encoding="utf-8")
    message = translation_drift.problem(chinese, shown_as="book/zh/page.md")
    assert message is not None and "\n" not in message
    assert "book/zh/page.md" in message and "book/en/page.md" in message
    assert "python scripts/book/drift.py --renew book/zh/page.md" in message
    assert translation_drift.renew(chinese)
    assert translation_drift.problem(chinese) is None


def test_code_cells_and_rewrapping_are_not_prose(twins):
    english, chinese = twins
    changed = ENGLISH.replace('print("hello")', 'print("bye")').replace("answers\nwith", "answers with")
    english.write_text(changed, encoding="utf-8")
    assert translation_drift.problem(chinese) is None


def test_a_page_without_a_record_is_reported(twins):
    english, chinese = twins
    chinese.write_text(CHINESE, encoding="utf-8")
    assert "records no en_prose_sha256" in translation_drift.problem(chinese)


def run_drift_script(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "book" / "drift.py"), *args],
                          capture_output=True, text=True, timeout=60, cwd=REPO_ROOT)


def test_the_command_checks_the_real_tree_and_refuses_a_non_chapter_in_one_line():
    result = run_drift_script()
    assert result.returncode == 0, result.stdout
    result = run_drift_script("--renew", "book/en/ppo.md")
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "not a Chinese chapter" in result.stderr


def sphinx_build(source: Path, output: Path, draft: bool) -> subprocess.CompletedProcess:
    environment = dict(os.environ, **{translation_drift.DRAFT_VARIABLE: "1" if draft else "0"})
    return subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(source), str(output)],
                          capture_output=True, text=True, timeout=180, env=environment)


def test_a_lagging_page_fails_a_strict_build_and_shows_the_note_in_a_draft_build(tmp_path, twins):
    english, chinese = twins
    source = english.parents[2]
    (source / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(EXTENSIONS)!r})\n"
        "extensions = ['myst_nb', 'translation_drift']\nnb_execution_mode = 'off'\nproject = 'drift'\nhtml_theme = 'basic'\n"
        "exclude_patterns = ['out*', 'jupyter_execute']\n",
        encoding="utf-8",
    )
    (source / "index.md").write_text("# Index\n\n```{toctree}\nbook/en/page\nbook/zh/page\n```\n", encoding="utf-8")
    assert sphinx_build(source, tmp_path / "out-fresh", draft=False).returncode == 0
    english.write_text(ENGLISH.replace("The end.", "The very end."), encoding="utf-8")
    strict = sphinx_build(source, tmp_path / "out-strict", draft=False)
    assert strict.returncode != 0 and "drift.py --renew book/zh/page.md" in strict.stderr
    draft = sphinx_build(source, tmp_path / "out-draft", draft=True)
    assert draft.returncode == 0, draft.stderr
    html = (tmp_path / "out-draft" / "book" / "zh" / "page.html").read_text(encoding="utf-8")
    assert "translation-drift" in html and translation_drift.NOTE_EN in html
    assert "translation-drift" not in (tmp_path / "out-draft" / "book" / "en" / "page.html").read_text(encoding="utf-8")
