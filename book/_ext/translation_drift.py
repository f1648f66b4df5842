"""Translation-drift guard: each Chinese page records which version of its English twin's prose it follows.

A Chinese page's front matter holds one line::

    en_prose_sha256: 3f1c0a9d2b7e4c55

the first 16 hex digits of the SHA-256 of its English twin's *prose*: the Markdown without the front matter
and without the code cells (those are byte-identical in both languages, tests/book/test_bilingual.py), with
every run of whitespace made one space (re-wrapping an English paragraph changes nothing a translator must
redo). When the English prose changes, the record no longer matches: ``tests/book/test_translation_drift.py``
fails naming the page and the command that renews the record, ``scripts/book/drift.py --renew PAGE``, which
a translator runs once the Chinese page says again what the English one says.

As a Sphinx extension (``_config.yml``: ``local_extensions``), it looks at every Chinese page while the book
is read. A normal build warns (and ``-W`` makes that an error); a draft build (``SPINUP_LITE_DRAFT=1``, e.g.
``SPINUP_LITE_DRAFT=1 scripts/book/build_pages.sh ppo``) builds anyway and puts a small note at the top of
every page whose English twin has changed since its translation, so a reviewer sees which pages lag.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

#: The front-matter key of a Chinese page.
KEY = "en_prose_sha256"
#: The command that renews a page's record (``--renew`` with no page renews every page).
RENEW_COMMAND = "python scripts/book/drift.py --renew"
#: Environment variable that turns a build into a draft build (the note instead of a warning).
DRAFT_VARIABLE = "SPINUP_LITE_DRAFT"

_FRONT_MATTER = re.compile(r"\A---\n(.*?\n)---\n", re.S)
_FENCE_OPEN = re.compile(r"^(`{3,}|~{3,})\s*\{code-cell\}")
_RECORD_LINE = re.compile(rf"^{KEY}:.*\n", re.M)


class DriftError(ValueError):
    """A page the guard cannot handle (no twin, no front matter); the message says what to do."""


def split_front_matter(text: str) -> tuple[str, str]:
    """(front matter without its ``---`` lines, the rest of the page); ("", text) when there is none."""
    match = _FRONT_MATTER.match(text)
    if not match:
        return "", text
    return match.group(1), text[match.end():]


def without_code_cells(body: str) -> str:
    """The Markdown body with every ``{code-cell}`` fence (opening line to closing fence) left out."""
    kept, fence = [], None
    for line in body.split("\n"):
        if fence is None:
            opening = _FENCE_OPEN.match(line)
            if opening:
                fence = opening.group(1)
                continue
            kept.append(line)
        elif line.strip() and set(line.strip()) == {fence[0]} and len(line.strip()) >= len(fence):
            fence = None  # the closing fence of the code cell
    return "\n".join(kept)


def prose_hash(text: str) -> str:
    """The record for an English page's text: 16 hex digits of the SHA-256 of its whitespace-folded prose."""
    _, body = split_front_matter(text)
    prose = " ".join(without_code_cells(body).split())
    return hashlib.sha256(prose.encode("utf-8")).hexdigest()[:16]


def recorded_hash(text: str) -> str | None:
    """The ``en_prose_sha256`` a Chinese page's front matter records, or None."""
    front, _ = split_front_matter(text)
    match = re.search(rf"^{KEY}:\s*['\"]?([0-9a-f]+)['\"]?\s*$", front, re.M)
    return match.group(1) if match else None


def with_record(text: str, digest: str) -> str:
    """A Chinese page's text with its record set to ``digest`` (the rest of the file untouched)."""
    front, body = split_front_matter(text)
    if not front:
        raise DriftError("the page has no front matter (--- ... ---) to hold the record")
    line = f"{KEY}: {digest}\n"
    front = _RECORD_LINE.sub(line, front, count=1) if _RECORD_LINE.search(front) else front + line
    return f"---\n{front}---\n{body}"


def english_twin(chinese_page: Path) -> Path:
    """book/zh/NAME.md -> book/en/NAME.md."""
    return chinese_page.parent.parent / "en" / chinese_page.name


def drift(chinese_page: Path) -> tuple[str | None, str]:
    """(what the Chinese page records, the hash of its English twin's prose now)."""
    twin = english_twin(chinese_page)
    if not twin.is_file():
        raise DriftError(f"{chinese_page} has no English twin {twin}")
    return recorded_hash(chinese_page.read_text(encoding="utf-8")), prose_hash(twin.read_text(encoding="utf-8"))


def renew(chinese_page: Path) -> bool:
    """Record the English twin's current prose hash in the Chinese page; True when the file changed."""
    recorded, current = drift(chinese_page)
    if recorded == current:
        return False
    text = chinese_page.read_text(encoding="utf-8")
    chinese_page.write_text(with_record(text, current), encoding="utf-8")
    return True


def problem(chinese_page: Path, shown_as: str | None = None) -> str | None:
    """One line saying what is wrong with a Chinese page's record, or None when it matches its twin."""
    recorded, current = drift(chinese_page)
    name = shown_as or str(chinese_page)
    if recorded is None:
        return f"{name} records no {KEY} of its English twin: run `{RENEW_COMMAND} {name}` once it is translated"
    if recorded != current:
        return (f"{name}: the English page {english_twin(Path(name))} has changed since this translation; bring "
                f"the Chinese page in line, then run `{RENEW_COMMAND} {name}`")
    return None


# ----------------------------------------------------------------------------------------------------------
# Sphinx: a warning in a normal build, a note on the page in a draft build.

NOTE_ZH = "英文版页面在这篇译文之后有过改动，本页可能尚未同步。"
NOTE_EN = "The English page has changed since this translation."


def is_draft_build() -> bool:
    return os.environ.get(DRAFT_VARIABLE, "") not in ("", "0")


def check_page(app, doctree) -> None:
    """``doctree-read``: compare a Chinese page's record with its twin; warn, or add the draft note."""
    from docutils import nodes
    from sphinx.util import logging

    docname = app.env.docname
    if not docname.startswith("book/zh/"):
        return
    source = Path(app.srcdir) / f"{docname}.md"
    if not source.is_file() or not english_twin(source).is_file():
        return  # not a MyST page, or a missing twin (twin_links reports that)
    message = problem(source, shown_as=f"{docname}.md")
    if message is None:
        return
    if not is_draft_build():
        logging.getLogger(__name__).warning(message, location=docname)
        return
    note = nodes.admonition(classes=["translation-drift", "warning"])
    note += nodes.title(text="译文待同步")
    note += nodes.paragraph(text=f"{NOTE_ZH}（{NOTE_EN}）")
    section = next(iter(doctree.findall(nodes.section)), None)
    if section is not None:  # right under the page title
        title_index = next((i for i, child in enumerate(section.children) if isinstance(child, nodes.title)), -1)
        section.insert(title_index + 1, note)
    else:
        doctree.insert(0, note)


def setup(app) -> dict:
    app.connect("doctree-read", check_page)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
