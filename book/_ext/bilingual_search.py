"""Sphinx extension: the site's search finds Chinese words as well as English ones.

Sphinx's search splits text into "words" at anything that is not a letter or digit. Chinese has no spaces,
so with the English search a whole Chinese sentence is one word, and searching 策略梯度 finds nothing.
Sphinx's own Chinese search needs jieba (a word segmenter the course does not otherwise need) and, without
it, indexes no Chinese at all. This search language indexes each run of Chinese characters as its
overlapping pairs (策略梯度 -> 策略, 略梯, 梯度; a lone character as itself), the usual n-gram approach of
search engines, and splits a query the same way in the browser, so a page matches when it holds every pair
of the query. English words are indexed and stemmed as before (Sphinx's English stemmer and stop words).

``_config.yml`` sets ``html_search_language: zh`` and this module registers itself as the ``zh`` search
language; the project's ``language`` (its interface text) stays English.
"""

from __future__ import annotations

import re

from sphinx.search import languages
from sphinx.search.zh import SearchChinese

HAN = re.compile(r"[\u3400-\u4dbf\u4e00-\u9fff\uf900-\ufaff]+")
LATIN = re.compile(r"[a-zA-Z0-9_]+")


def han_pairs(run: str) -> list[str]:
    """策略梯度 -> [策略, 略梯, 梯度]; a single character stays itself."""
    if len(run) == 1:
        return [run]
    return [run[i:i + 2] for i in range(len(run) - 1)]


#: The browser's half of the same split (replaces searchtools.js's splitQuery).
JS_SPLITTER = r"""
function splitQuery(query) {
  const terms = [];
  for (const piece of query.split(/[^\p{Letter}\p{Number}_]+/gu)) {
    if (!piece) continue;
    for (const run of piece.match(/\p{Script=Han}+|[^\p{Script=Han}]+/gu)) {
      if (/\p{Script=Han}/u.test(run)) {
        const chars = Array.from(run);
        if (chars.length === 1) terms.push(run);
        for (let i = 0; i + 1 < chars.length; i++) terms.push(chars[i] + chars[i + 1]);
      } else {
        terms.push(run);
      }
    }
  }
  return terms;
}
"""


class SearchBilingual(SearchChinese):
    """English words stemmed as in English; Chinese as overlapping character pairs."""

    lang = "zh"
    language_name = "English and Chinese"
    js_splitter_code = JS_SPLITTER

    def init(self, options) -> None:
        super().init(options)
        # The Latin words seen so far, which SearchChinese.stem only tests for membership: a set here, where
        # Sphinx keeps a list (one shared by every instance) that grows by every word of every page, and
        # testing each word against it took half a minute of the book build's single-process indexing.
        self.latin_terms = set()

    def split(self, input: str) -> list[str]:
        chinese = [pair for run in HAN.findall(input) for pair in han_pairs(run)]
        latin = LATIN.findall(input)
        self.latin_terms.update(latin)
        return chinese + latin

    def word_filter(self, stemmed_word: str) -> bool:
        return len(stemmed_word) > 1 or bool(HAN.fullmatch(stemmed_word))

    def stem(self, word: str) -> str:
        return word if HAN.fullmatch(word) else super().stem(word)


def setup(app) -> dict:
    languages["zh"] = SearchBilingual
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
