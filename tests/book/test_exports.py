"""The offline PDF and EPUB files (scripts/book/export.py; `make pdf`, `make epub`).

A small book of two chapters (notation: maths, no code; rl_intro2: a code cell with a printed table) is
exported here as the Chinese PDF and EPUB; the English files go through the same code with the other
language's configuration and table of contents, which are checked without a build. Each file is opened (the PDF's text through pdftotext or tests/book/pdf_text.py,
the EPUB as the zip it is) and must hold a chapter title, an equation's text, Chinese sentences of the page
where the language is Chinese, and the cell's printed output. The PDF's Chinese must be set in the site's CJK
font; the EPUB's maths must be MathML, none of it left as TeX. Files of the whole course that `make pdf` /
`make epub` left in _build/export are checked for every chapter and the same fonts and MathML.
"""

from __future__ import annotations

import html
import re
import subprocess
import sys
import unicodedata
import zipfile
from pathlib import Path

import pytest
import yaml

from myst_pages import CJK, REPO_ROOT, prose
from pdf_text import pdf_text, squeeze

EXPORT = REPO_ROOT / "scripts" / "book" / "export.py"
CHAPTERS = ["notation", "rl_intro2"]
CJK_FONT = b"NotoSansCJKsc"  # the font the site's pages and plots use (Debian's fonts-noto-cjk)
# Chromium's ToUnicode maps some glyphs to the CJK radicals' code points; NFKC maps most of them back, these
# it leaves alone.
RADICALS = str.maketrans("⻚⻅⻓⻔⻢⻛⻜⻥⻋⻉⻆⻄⻝⻦⻩⻬⻮⻰⻳", "页见长门马风飞鱼车贝角西食鸟黄齐齿龙龟")


def title(language: str, name: str) -> str:
    for line in (REPO_ROOT / "book" / language / f"{name}.md").read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    raise AssertionError(f"book/{language}/{name}.md has no title")


def chinese_clauses(name: str) -> list[str]:
    """The clauses of the Chinese page's prose that are Chinese characters only, 8 or more of them."""
    clauses = []
    for piece in prose((REPO_ROOT / "book" / "zh" / f"{name}.md").read_text(encoding="utf-8")):
        for child, _ in piece.children():
            if child.type == "text":
                clauses += [c for c in re.split(r"[^\u4e00-\u9fff]+", child.content) if len(c) >= 8]
    return clauses


def normal(text: str) -> str:
    return squeeze(unicodedata.normalize("NFKC", text)).translate(RADICALS)


def check_contents(text: str, language: str, where: str) -> None:
    """What every exported file must show: titles, maths, Chinese prose (zh), the executed cell's output."""
    text = normal(text)
    for name in CHAPTERS:
        assert normal(title(language, name)) in text, f"{where}: no chapter title {title(language, name)!r}"
    assert "τ=(s0,a0,s1,a1" in text or r"\tau=(s_0,a_0,s_1,a_1" in text, f"{where}: no trajectory equation of notation"
    output_label = {"en": "planningwiththemodel", "zh": "用模型做规划"}[language]
    assert output_label in text, f"{where}: the printed table of rl_intro2's code cell is missing"
    if language == "zh":
        clauses = chinese_clauses("notation")
        found = [clause for clause in clauses if clause in text]
        assert len(clauses) >= 5 and len(found) >= 0.8 * len(clauses), (
            f"{where}: only {len(found)} of the {len(clauses)} Chinese clauses of notation found, e.g. missing "
            f"{[c for c in clauses if c not in found][:3]}")


def epub_text(path: Path) -> str:
    with zipfile.ZipFile(path) as book:
        assert book.read("mimetype") == b"application/epub+zip"
        names = [name for name in book.namelist() if name.endswith((".xhtml", ".html"))]
        markup = " ".join(book.read(name).decode("utf-8") for name in names)
    return html.unescape(re.sub(r"<[^>]+>", " ", markup))


def build_small_book(out):
    """The Chinese PDF and EPUB (one Sphinx environment read for both). The English files differ only by the
    configuration, which test_each_language_gets_its_own_configuration checks without a build."""
    for language, formats in (("zh", ["pdf", "epub"]),):
        result = subprocess.run([sys.executable, str(EXPORT), *formats, "--language", language,
                                 "--chapters", *CHAPTERS, "--out", str(out)],
                                cwd=REPO_ROOT, capture_output=True, text=True, timeout=900)
        assert result.returncode == 0, result.stdout + result.stderr
    return out


def check_chinese_pdf(small_book):
    path = small_book / "spinup-lite-zh.pdf"
    assert path.read_bytes().startswith(b"%PDF")
    check_contents(pdf_text(path), "zh", path.name)
    assert CJK_FONT in path.read_bytes(), "the Chinese text is not set in Noto Sans CJK SC"


def dangling_spine_entries(opf):
    """The reading-order entries (``itemref``) of an EPUB's package file that name no manifest item."""
    items = set(re.findall(r'<item [^>]*id="([^"]+)"', opf))
    return [idref for idref in re.findall(r'<itemref idref="([^"]+)"', opf) if idref not in items]


def test_a_dangling_spine_entry_is_found():
    opf = '<item id="epub-1" href="a.xhtml" /><itemref idref="epub-1" /><itemref idref="epub-9" />'
    assert dangling_spine_entries(opf) == ["epub-9"]


def test_toc_links_are_normalised_for_the_epub_spine():
    sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
    try:
        import epub_spine
    finally:
        sys.path.pop(0)
    assert epub_spine.normalised("book/zh/../terminology.xhtml#x") == "book/terminology.xhtml#x"
    assert epub_spine.normalised("book/zh/ppo.xhtml") == "book/zh/ppo.xhtml"


def check_epub(small_book, language):
    path = small_book / f"spinup-lite-{language}.epub"
    check_contents(epub_text(path), language, path.name)
    with zipfile.ZipFile(path) as book:
        opf = next(book.read(name).decode() for name in book.namelist() if name.endswith(".opf"))
    # Every page of the reading order is a file of the book (book/_ext/epub_spine.py: Sphinx left one dangling).
    assert not dangling_spine_entries(opf), f"spine entries without a file: {dangling_spine_entries(opf)}"
    # ... and the terminology page (outside the language's folder) is in it once, in the reading order.
    terminology = re.search(r'<item id="([^"]+)" href="book/terminology.xhtml"', opf).group(1)
    assert re.findall(rf'<itemref idref="{terminology}"( linear="no")? />', opf) == [""], opf
    assert f"<dc:language>{'zh-CN' if language == 'zh' else 'en'}</dc:language>" in opf
    # The maths as MathML (book/_ext/epub_mathml.py), declared as EPUB 3 wants, none of it left as TeX.
    page = f"book/{language}/notation.xhtml"
    assert re.search(rf'href="{page}" media-type="application/xhtml\+xml" properties="mathml"', opf), opf
    with zipfile.ZipFile(path) as book:
        notation = book.read(page).decode("utf-8")
        assert not [name for name in book.namelist() if "mathjax" in name.lower()], "MathJax packed in the EPUB"
    assert notation.count('<math xmlns="http://www.w3.org/1998/Math/MathML"') >= 20
    assert "math-tex-fallback" not in notation and "\\tau" not in notation
    fallbacks = small_book / f"work-{language}" / "_build" / "epub" / "mathml-fallbacks.txt"
    assert fallbacks.read_text(encoding="utf-8") == "", f"equations shown as TeX:\n{fallbacks.read_text()}"


def test_pdf_and_epubs_of_a_small_book(tmp_path):
    """One test, not three sharing a fixture: pytest-xdist spreads a module's tests over its workers, and each
    worker then built the same small book again (twice the cost of the slowest test of the suite)."""
    small_book = build_small_book(tmp_path)
    check_chinese_pdf(small_book)
    check_epub(small_book, "zh")


def test_each_language_gets_its_own_configuration(tmp_path):
    """What the English book's build differs by: its title, Sphinx and EPUB language, and its chapters."""
    sys.path.insert(0, str(EXPORT.parent))
    import export

    for language, epub_language in (("en", "en"), ("zh", "zh-CN")):
        export.write_config(language, tmp_path / f"{language}.yml")
        config = yaml.safe_load((tmp_path / f"{language}.yml").read_text(encoding="utf-8"))
        sphinx = config["sphinx"]["config"]
        assert config["title"] == export.TITLES[language] == sphinx["epub_title"]
        assert sphinx["epub_language"] == epub_language and sphinx["language"] == export.BOOK_LANGUAGE[language]
        assert sphinx["epub_math_renderer"] == "mathml" and sphinx["html_math_renderer"] == "mathjax"
        export.write_toc(language, export.language_chapters(language), tmp_path / f"{language}-toc.yml")
        toc = yaml.safe_load((tmp_path / f"{language}-toc.yml").read_text(encoding="utf-8"))
        files = [toc["root"]] + [chapter["file"] for part in toc["parts"] for chapter in part["chapters"]]
        assert files[0] == f"book/{language}/about" and files[-1] == "book/terminology"
        chapters = len(list((REPO_ROOT / "book" / language).glob("*.md")))
        assert len(files) == chapters + 1 and all(name.startswith(f"book/{language}/") for name in files[:-1])


def test_an_unknown_chapter_is_refused_in_one_line():
    result = subprocess.run([sys.executable, str(EXPORT), "pdf", "--chapters", "no_such_page"],
                            cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and "no_such_page" in result.stderr


BUILT = sorted((REPO_ROOT / "_build" / "export").glob("spinup-lite-*.*"))


@pytest.mark.parametrize("path", BUILT, ids=lambda path: path.name)
def test_the_whole_course_files_that_make_built(path):
    """`make pdf` / `make epub` files: every chapter title of the language, Chinese in the zh files, and in
    the EPUBs all the maths as MathML."""
    language = path.stem.rsplit("-", 1)[-1]
    text = normal(pdf_text(path, poppler_if_installed=True) if path.suffix == ".pdf" else epub_text(path))
    missing = [name for name in sorted(p.stem for p in (REPO_ROOT / "book" / language).glob("*.md"))
               if normal(title(language, name)) not in text]
    assert not missing, f"{path.name} lacks the chapters {missing}"
    if language == "zh":
        assert CJK.search(text)
        if path.suffix == ".pdf":
            assert CJK_FONT in path.read_bytes()
    if path.suffix == ".epub":
        with zipfile.ZipFile(path) as book:
            markup = " ".join(book.read(name).decode("utf-8") for name in book.namelist() if name.endswith(".xhtml"))
            opf = next(book.read(name).decode() for name in book.namelist() if name.endswith(".opf"))
        assert markup.count("<math ") > 1000 and "math-tex-fallback" not in markup, "maths not all MathML"
        assert not dangling_spine_entries(opf), f"spine entries without a file: {dangling_spine_entries(opf)}"
