"""The site's search in both languages (book/_ext/bilingual_search.py), on a throw-away two-page project.

The Python index and the browser's query splitter must cut Chinese the same way, or a query finds nothing:
the index is read from searchindex.js, and the splitter that language_data.js ships is run with node when
it is installed (the browser check searches the real site in Chromium either way).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
EXTENSIONS = REPO_ROOT / "book" / "_ext"
sys.path.insert(0, str(EXTENSIONS))

import bilingual_search  # noqa: E402


def test_chinese_runs_become_overlapping_pairs():
    search = bilingual_search.SearchBilingual({})
    assert search.split("用策略梯度训练 the policy。熵") == ["用策", "策略", "略梯", "梯度", "度训", "训练", "熵",
                                                         "the", "policy"]


def test_short_stems_of_seen_latin_words_are_kept_whole_and_each_index_keeps_its_own_words():
    """SearchChinese's rule for Latin words (an acronym whose stem would be under 3 letters stays whole), with
    the words seen kept in a set of this index's own, not in the list Sphinx shares between all of them."""
    search, other = bilingual_search.SearchBilingual({}), bilingual_search.SearchBilingual({})
    search.split("RNNs ONS policies")
    assert isinstance(search.latin_terms, set) and search.latin_terms == {"RNNs", "ONS", "policies"}
    assert other.latin_terms == set()
    assert search.stem("ONS") == "ons"          # seen, and its stem "on" would be too short: kept whole
    assert search.stem("policies") == "polici"  # stemmed as in English
    assert other.stem("ONS") == "on"            # not seen by this index: stemmed
    assert search.stem("策略") == "策略"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("search")
    source, output = root / "src", root / "out"
    (source / "book" / "en").mkdir(parents=True)
    (source / "book" / "zh").mkdir(parents=True)
    (source / "book" / "en" / "page.md").write_text("# Policy gradient\n\nThe policies learn.\n", encoding="utf-8")
    (source / "book" / "zh" / "page.md").write_text("# 策略梯度\n\n用策略梯度训练智能体。\n", encoding="utf-8")
    (source / "index.md").write_text("# Index\n\n```{toctree}\nbook/en/page\nbook/zh/page\n```\n", encoding="utf-8")
    (source / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(EXTENSIONS)!r})\n"
        "extensions = ['myst_parser', 'bilingual_search']\nproject = 'search'\nhtml_theme = 'basic'\n"
        "html_search_language = 'zh'\n", encoding="utf-8")
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(source), str(output)],
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    return output


def search_index(output: Path) -> dict:
    text = (output / "searchindex.js").read_text(encoding="utf-8")
    return json.loads(re.search(r"Search\.setIndex\((.*)\)\s*$", text, re.S).group(1))


def test_the_index_holds_chinese_pairs_and_stemmed_english(built):
    index = search_index(built)
    documents = index["docnames"]

    def pages_with(term):
        found = index["terms"].get(term, [])
        found = [found] if isinstance(found, int) else found
        title_found = index["titleterms"].get(term, [])
        title_found = [title_found] if isinstance(title_found, int) else title_found
        return {documents[i] for i in [*found, *title_found]}

    assert pages_with("训练") == {"book/zh/page"}
    assert "book/zh/page" in pages_with("梯度") and "book/en/page" not in pages_with("梯度")  # (the index's toctree has it)
    assert "book/en/page" in pages_with("polici")  # "policies" and "policy" share the English stem
    assert "用策略梯度训练智能体" not in index["terms"]  # not one word any more


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed; the browser check runs the splitter")
def test_the_browser_splits_a_query_as_the_index_does(built):
    language_data = (built / "_static" / "language_data.js").read_text(encoding="utf-8")
    assert "function splitQuery" in language_data
    script = language_data + "\nconsole.log(JSON.stringify(splitQuery('策略梯度 policy，熵')));"
    result = subprocess.run(["node", "-e", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout) == ["策略", "略梯", "梯度", "policy", "熵"]
