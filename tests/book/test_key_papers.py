"""The key papers page and the course's one bibliography, book/references.bib.

* The reading list is Spinning Up's, as the seed has it: the test parses the seed's list (its 13 numbered
  sections, their lettered subsections and the numbered entries) and checks that every seed entry is in the
  bib file exactly once, tagged with the keyword of its (sub)section, and that no other entry carries a
  key-papers keyword except the three the seed lost (its numbering starts at [4]).
* Each key papers page renders one filtered bibliography per (sub)section, in the seed's order, and gives
  every paper of that section a contribution note (a citation in the section's table).
* The bib file as a whole: every entry has a title, authors, a year, a venue and a url; no key appears twice;
  every key that a page cites ({cite}, {cite:p}, {cite:t}, {footcite}, ...) is in the file.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest
from pybtex.database import parse_file

REPO_ROOT = Path(__file__).resolve().parents[2]
BIB_FILE = REPO_ROOT / "book" / "references.bib"
SEED = REPO_ROOT.parent / "shared" / "seed" / "000_048fd3f3af4fdf05.txt"
PAGES = sorted((REPO_ROOT / "book").glob("*/*.md"))
KEY_PAPERS_PAGES = [REPO_ROOT / "book" / language / "key_papers.md" for language in ("en", "zh")]

# The keyword of each (sub)section of the seed's list, in the seed's order: "1a" is section 1, subsection a.
SECTION_KEYWORDS = {
    "1a": "kp-model-free-dqn",
    "1b": "kp-model-free-pg",
    "1c": "kp-model-free-dpg",
    "1d": "kp-model-free-distributional",
    "1e": "kp-model-free-action-baselines",
    "1f": "kp-model-free-pcl",
    "1g": "kp-model-free-combined",
    "1h": "kp-model-free-evolution",
    "2a": "kp-exploration-intrinsic",
    "2b": "kp-exploration-unsupervised",
    "3": "kp-transfer",
    "4": "kp-hierarchy",
    "5": "kp-memory",
    "6a": "kp-model-based-learned",
    "6b": "kp-model-based-given",
    "7": "kp-meta",
    "8": "kp-scaling",
    "9": "kp-real-world",
    "10": "kp-safety",
    "11": "kp-imitation",
    "12": "kp-reproducibility",
    "13": "kp-classic",
}
# Spinning Up's list starts with [1] DQN, [2] Deep Recurrent Q-Learning, [3] Dueling DQN; the seed lost them
# (its first entry is [4]), and the page restores them in the first section.
RESTORED = {"mnih2013dqn": "kp-model-free-dqn", "hausknecht2015drqn": "kp-model-free-dqn",
            "wang2015dueling": "kp-model-free-dqn"}
# How many entries each (sub)section has in the seed (counted from it; test_seed_counts_are_these checks them
# against the seed where the seed text is available, the other tests use them everywhere).
SEED_COUNTS = {"1a": 3, "1b": 8, "1c": 3, "1d": 4, "1e": 3, "1f": 2, "1g": 4, "1h": 1, "2a": 8, "2b": 3, "3": 8,
               "4": 3, "5": 5, "6a": 7, "6b": 2, "7": 4, "8": 5, "9": 4, "10": 6, "11": 6, "12": 7, "13": 6}
VENUE_FIELDS = ("journal", "booktitle", "howpublished", "school", "publisher")

SECTION_LINE = re.compile(r"^\s*(\d{1,2})\. (\S.*)$")
SUBSECTION_LINE = re.compile(r"^\s*([a-h])\. (\S.*)$")
ENTRY_LINE = re.compile(r"^\s*\[(\d+)\]\t(?P<title>.+?) \[(?P<url>https?://[^\]\s]+)\], ")
CITE_ROLE = re.compile(r"\{(?:foot)?cite(?::[a-z]+)?\}`([^`]+)`")
KEYPREFIX_OPTION = re.compile(r"^:keyprefix:\s*(\S+)\s*$", re.MULTILINE)
FILTER_OPTION = re.compile(r'^:filter:\s*keywords\s*%\s*"([^"]+)"\s*$', re.MULTILINE)


def normalized_url(url: str) -> str:
    """Compare links loosely: scheme, www., a trailing slash and the OpenReview '&noteId=' tail do not matter.
    The seed's text turned OpenReview's '---' into an em dash, which is put back."""
    url = url.strip().replace("\u2014", "---")
    url = re.sub(r"^https?://(www\.)?", "", url)
    url = re.sub(r"&noteId=.*$", "", url)
    return url.rstrip("/")


def normalized_title(title: str) -> str:
    return re.sub(r"[^a-z0-9]", "", re.sub(r"\\.|[{}]", "", title.lower()))


def parse_seed_list(text: str) -> list[dict]:
    """The seed's key papers list: one dict per entry with its number, (sub)section id, title and url."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if "深度强化学习的核心论文" in line)
    end = next(i for i, line in enumerate(lines) if i > start and "问题集1" in line)
    entries, section, subsection = [], None, ""
    for line in lines[start:end + 1]:
        if line.strip().startswith("问题集1"):
            # the last entry shares its line with the next chapter's title in the seed's text
            line = line.split("问题集1")[0]
        if match := SECTION_LINE.match(line):
            section, subsection = match.group(1), ""
        elif match := SUBSECTION_LINE.match(line):
            subsection = match.group(1)
        elif match := ENTRY_LINE.match(line):
            entries.append({"number": int(match.group(1)), "section": f"{section}{subsection}",
                            "title": match.group("title"), "url": match.group("url")})
    return entries


@pytest.fixture(scope="module")
def bib():
    return parse_file(str(BIB_FILE), "bibtex")


@pytest.fixture(scope="module")
def seed_entries():
    if not SEED.is_file():
        pytest.skip(f"the seed text is not at {SEED}")
    return parse_seed_list(SEED.read_text(encoding="utf-8"))


def key_paper_keyword(entry) -> str | None:
    keywords = [word.strip() for word in entry.fields.get("keywords", "").split(",")]
    found = [word for word in keywords if word.startswith("kp-")]
    assert len(found) <= 1, f"an entry belongs to one key papers section, not {found}"
    return found[0] if found else None


# ---------------------------------------------------------------------------------------------------------
# The seed's list, parsed


def test_seed_list_has_its_sections_and_entries(seed_entries):
    numbers = [entry["number"] for entry in seed_entries]
    assert numbers == list(range(4, 106)), "the seed numbers its entries [4] to [105], in order"
    assert len(seed_entries) == 102
    sections = list(dict.fromkeys(entry["section"] for entry in seed_entries))
    assert sections == list(SECTION_KEYWORDS), f"the seed's (sub)sections, in order: {sections}"
    assert len({re.match(r"\d+", section).group() for section in sections}) == 13


def test_seed_counts_are_these(seed_entries):
    assert dict(Counter(entry["section"] for entry in seed_entries)) == SEED_COUNTS
    assert sum(SEED_COUNTS.values()) == 102


def test_bib_has_the_listed_number_of_papers_per_section(bib):
    """Works without the seed: the kp- keywords of the bib file against the counts taken from the seed."""
    tagged = Counter(key_paper_keyword(entry) for entry in bib.entries.values() if key_paper_keyword(entry))
    expected = Counter({SECTION_KEYWORDS[section]: count for section, count in SEED_COUNTS.items()})
    expected.update(RESTORED.values())
    assert dict(tagged) == dict(expected)


def test_every_seed_entry_is_in_the_bib_once_with_its_section(bib, seed_entries):
    by_url, by_title = {}, {}
    for key, entry in bib.entries.items():
        by_url.setdefault(normalized_url(entry.fields.get("url", "")), set()).add(key)
        by_title.setdefault(normalized_title(entry.fields.get("title", "")), set()).add(key)
    for seed_entry in seed_entries:
        keys = by_url.get(normalized_url(seed_entry["url"]), set()) | by_title.get(
            normalized_title(seed_entry["title"]), set())
        label = f"seed [{seed_entry['number']}] {seed_entry['title']!r}"
        assert len(keys) == 1, f"{label} matches {sorted(keys) or 'no entry'} in references.bib (by url or title)"
        key = keys.pop()
        assert key_paper_keyword(bib.entries[key]) == SECTION_KEYWORDS[seed_entry["section"]], (
            f"{label} ({key}) needs keywords = {{{SECTION_KEYWORDS[seed_entry['section']]}}}")


def test_key_paper_entries_are_the_seed_list_plus_the_restored_three(bib, seed_entries):
    tagged = {key: key_paper_keyword(entry) for key, entry in bib.entries.items() if key_paper_keyword(entry)}
    for key, keyword in RESTORED.items():
        assert tagged.get(key) == keyword, f"{key} (restored at the start of the list) needs keywords = {{{keyword}}}"
    assert len(tagged) == len(seed_entries) + len(RESTORED), (
        f"{len(tagged)} entries carry a kp- keyword; the list has {len(seed_entries)} + {len(RESTORED)} restored")
    assert set(tagged.values()) == set(SECTION_KEYWORDS.values())


def test_section_keywords_do_not_contain_each_other():
    """The page filters with a regular-expression search (keywords % "kp-..."), so no keyword may be a
    substring of another one, or a section would pick up the papers of another."""
    for word in SECTION_KEYWORDS.values():
        others = [other for other in SECTION_KEYWORDS.values() if other != word and word in other]
        assert not others, f"{word} is part of {others}"


# ---------------------------------------------------------------------------------------------------------
# The key papers pages


@pytest.mark.parametrize("page", KEY_PAPERS_PAGES, ids=lambda page: page.parent.name)
def test_page_renders_each_section_in_the_seeds_order(page):
    text = page.read_text(encoding="utf-8")
    assert FILTER_OPTION.findall(text) == list(SECTION_KEYWORDS.values()), (
        f"{page.name}: one bibliography per section, filtered by its keyword, in the seed's order")


@pytest.mark.parametrize("page", KEY_PAPERS_PAGES, ids=lambda page: page.parent.name)
def test_page_has_a_note_for_every_paper_of_each_section(page, bib):
    """Between one bibliography and the one before it, the section's table cites each of its papers once."""
    text = page.read_text(encoding="utf-8")
    prefixes = KEYPREFIX_OPTION.findall(text)
    prefix = prefixes[0] if prefixes else ""
    assert prefixes in ([], [prefix] * len(SECTION_KEYWORDS)), f"{page.name}: use one :keyprefix: throughout"
    chunks = re.split(r'^:filter:\s*keywords\s*%\s*"[^"]+"\s*$', text, flags=re.MULTILINE)
    for keyword, chunk in zip(SECTION_KEYWORDS.values(), chunks):
        cited = [key.strip() for keys in CITE_ROLE.findall(chunk) for key in keys.split(",")]
        expected = sorted(prefix + key for key, entry in bib.entries.items() if key_paper_keyword(entry) == keyword)
        assert sorted(cited) == expected, f"{page.name}, section {keyword}: notes cite {sorted(cited)}"


# ---------------------------------------------------------------------------------------------------------
# The whole bib file


def test_every_entry_has_title_author_year_venue_and_url(bib):
    for key, entry in bib.entries.items():
        for field in ("title", "year", "url"):
            assert entry.fields.get(field, "").strip(), f"references.bib: {key} has no {field}"
        assert entry.persons.get("author"), f"references.bib: {key} has no author"
        assert any(entry.fields.get(field, "").strip() for field in VENUE_FIELDS), (
            f"references.bib: {key} needs a venue ({' or '.join(VENUE_FIELDS)})")
        assert re.match(r"https?://\S+$", entry.fields["url"].strip()), f"references.bib: {key} url is not a link"


def test_no_duplicate_keys():
    """pybtex would stop at the first repeated key; count them in the text, case-insensitively as BibTeX does."""
    keys = re.findall(r"^\s*@\w+\s*\{\s*([^,\s]+)\s*,", BIB_FILE.read_text(encoding="utf-8"), re.MULTILINE)
    repeated = [key for key, count in Counter(key.lower() for key in keys).items() if count > 1]
    assert keys and not repeated, f"references.bib repeats the keys {repeated}"


def test_every_cited_key_exists(bib):
    known = {key.lower() for key in bib.entries}
    missing = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        prefixes = set(KEYPREFIX_OPTION.findall(text))
        for keys in CITE_ROLE.findall(text):
            for key in (key.strip() for key in keys.split(",")):
                bare = next((key[len(prefix):] for prefix in prefixes if key.startswith(prefix)), key)
                if bare.lower() not in known:
                    missing.append(f"{page.relative_to(REPO_ROOT)}: {key}")
    assert not missing, "cited keys that are not in book/references.bib:\n" + "\n".join(missing)


def test_the_seed_parser_sees_what_it_should():
    """Guard the parser itself on a small sample in the seed's layout."""
    sample = ("x 深度强化学习的核心论文\n 1. 免模型\n\na. 深度 Q-Learning\n \t[4]\tDouble [https://a.org/1], H 2015.\n"
              "2. 探索\n\t[5]\tCounts [http://b.org/2/], T 2016.\n\t[6]\tLast [https://c.org/3], Z 2009.\n 问题集1：x\n")
    assert [(e["number"], e["section"], e["title"]) for e in parse_seed_list(sample)] == [
        (4, "1a", "Double"), (5, "2", "Counts"), (6, "2", "Last")]
    assert normalized_url("https://openreview.net/forum?id=H1Dy\u20140Z") == "openreview.net/forum?id=H1Dy---0Z"
