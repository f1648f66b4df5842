"""The course as offline files, one per language and format: PDF and EPUB, from the same sources as the site.

    python scripts/book/export.py pdf epub            # _build/export/spinup-lite-{en,zh}.{pdf,epub}
    python scripts/book/export.py pdf --language zh   # only the Chinese PDF
    python scripts/book/export.py epub --chapters notation rl_intro1 --out /tmp/x   # a few chapters only

(`make pdf`, `make epub`: scripts/book/export.sh runs the notebooks first, as the site's build does.)

Each language is a book of its own: its chapters in the order of _toc.yml, then the terminology table. The
pages' outputs come from the build's jupyter-cache (scripts/book/execute.py fills it; nothing runs here).

* EPUB: Sphinx's own ``epub`` builder, every equation converted to MathML at build time
  (book/_ext/epub_mathml.py), since most EPUB readers run no scripts and MathJax would leave them the TeX
  source; an equation that cannot be converted is shown as TeX, marked, and listed. An animated GIF stays a GIF (EPUB 3 allows
  it; a reader that does not animate shows its first frame).
* PDF: the book as one HTML page (``singlehtml``), printed by the headless Chromium the browser check
  drives (scripts/book/browser_check.py's WebDriver client), once MathJax has typeset every equation. The
  print shows each GIF's first frame, the page's CJK text in the site's font (Noto Sans CJK SC, embedded),
  and code cells with their outputs. No TeX installation is needed (DESIGN.md says why this route).

``make book`` then links them from the site's landing page (book/_ext/offline_files.py copies them into
the site); the site built without them names the command instead of linking files that do not exist.
"""

from __future__ import annotations

import argparse
import base64
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.error
from pathlib import Path

import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
import browser_check  # noqa: E402  (its WebDriver client, Chromium options and process helpers)

LANGUAGES = ("en", "zh")
FORMATS = ("pdf", "epub")
EXPORT_DIR = REPO_ROOT / "_build" / "export"
TITLES = {"en": "Spinning Up Lite: deep reinforcement learning, step by step",
          "zh": "Spinning Up Lite：循序渐进学深度强化学习"}
FALLBACKS = "mathml-fallbacks.txt"  # book/_ext/epub_mathml.py: the equations it could not convert
BOOK_LANGUAGE = {"en": "en", "zh": "zh_CN"}  # Sphinx's `language`: EPUB metadata and Sphinx's own labels


class ExportError(Exception):
    """Something the user can fix (a missing chapter, no Chromium); the message says what to do."""


def file_name(language: str, extension: str) -> str:
    return f"spinup-lite-{language}.{extension}"


def language_chapters(language: str, only: list[str] | None = None) -> list[tuple[str, list[str]]]:
    """(caption, docnames) of the parts of _toc.yml in this language, restricted to ``only`` when given."""
    toc = yaml.safe_load((REPO_ROOT / "_toc.yml").read_text(encoding="utf-8"))
    parts = []
    for part in toc["parts"]:
        files = [chapter["file"] for chapter in part["chapters"] if chapter["file"].startswith(f"book/{language}/")]
        if only is not None:
            files = [name for name in files if name.rsplit("/", 1)[-1] in only]
        if files:
            parts.append((part["caption"], files))
    if only is not None:
        found = {name.rsplit("/", 1)[-1] for _, files in parts for name in files}
        missing = sorted(set(only) - found)
        if missing:
            raise ExportError(f"no chapter {', '.join(missing)} in _toc.yml (use the names of book/en/*.md)")
    return parts


def write_toc(language: str, parts: list[tuple[str, list[str]]], path: Path) -> None:
    """A table of contents for one language's book: its first chapter is the root, the terminology last."""
    docnames = [name for _, files in parts for name in files]
    root = docnames[0]
    toc = {"format": "jb-book", "root": root, "parts": []}
    for caption, files in parts:
        files = [name for name in files if name != root]
        if files:
            toc["parts"].append({"caption": caption, "chapters": [{"file": name} for name in files]})
    toc["parts"].append({"caption": "Reference · 参考", "chapters": [{"file": "book/terminology"}]})
    path.write_text(yaml.safe_dump(toc, allow_unicode=True, sort_keys=False), encoding="utf-8")


def write_config(language: str, path: Path) -> None:
    """_config.yml with this language's title, Sphinx language, EPUB metadata and the print stylesheet."""
    config = yaml.safe_load((REPO_ROOT / "_config.yml").read_text(encoding="utf-8"))
    config["title"] = TITLES[language]
    # Jupyter Book finds the local extensions relative to the configuration file, which lives elsewhere here.
    local = config["sphinx"].get("local_extensions", {})
    config["sphinx"]["local_extensions"] = {name: str(REPO_ROOT / folder) for name, folder in local.items()}
    sphinx = config.setdefault("sphinx", {}).setdefault("config", {})
    sphinx["language"] = BOOK_LANGUAGE[language]
    sphinx["html_css_files"] = [*sphinx.get("html_css_files", []), "export.css"]
    # The EPUB's maths as MathML (book/_ext/epub_mathml.py), the PDF's typeset by MathJax.
    config["sphinx"]["local_extensions"]["epub_mathml"] = str(REPO_ROOT / "book" / "_ext")
    # The EPUB's reading order under the pages' real names (book/_ext/epub_spine.py says what Sphinx gets wrong).
    config["sphinx"]["local_extensions"]["epub_spine"] = str(REPO_ROOT / "book" / "_ext")
    sphinx["html_math_renderer"] = "mathjax"
    sphinx["epub_math_renderer"] = "mathml"
    sphinx.update({
        "epub_basename": f"spinup-lite-{language}",
        "epub_title": TITLES[language],
        "epub_author": config.get("author", ""),
        "epub_publisher": config.get("author", ""),
        "epub_copyright": str(config.get("copyright", "")),
        "epub_language": "zh-CN" if language == "zh" else "en",
        "epub_show_urls": "no",
        "epub_exclude_files": ["search.html", "genindex.html"],
        # The .ipynb downloads are not book content (the epub builder warns about
        # files it has no media type for); a book of one language has no twin pages.
        "suppress_warnings": [*sphinx.get("suppress_warnings", []), "epub.unknown_project_files", "twin_links.missing"],
    })
    path.write_text(yaml.safe_dump(config, allow_unicode=True, sort_keys=False), encoding="utf-8")


def sphinx_build(language: str, builder: str, work: Path, parts) -> Path:
    """Build one language with one Sphinx builder; return the output folder."""
    work.mkdir(parents=True, exist_ok=True)
    toc, config = work / "_toc.yml", work / "_config.yml"
    write_toc(language, parts, toc)
    write_config(language, config)
    builder_args = ["--builder", "singlehtml"] if builder == "singlehtml" else ["--builder", "custom",
                                                                              "--custom-builder", builder]
    # The jupyter-book beside this interpreter (the venv's), so the script also runs with the venv not activated.
    beside = Path(sys.executable).with_name("jupyter-book")
    command = [str(beside) if beside.exists() else "jupyter-book", "build", ".", "--toc", str(toc),
               "--config", str(config), "--path-output", str(work), *builder_args, "--keep-going"]
    log = work / f"{builder}.log"
    with log.open("w", encoding="utf-8") as out:
        result = subprocess.run(command, cwd=REPO_ROOT, stdout=out, stderr=subprocess.STDOUT)
    if result.returncode != 0:
        tail = "\n".join(log.read_text(encoding="utf-8").splitlines()[-30:])
        raise ExportError(f"the {builder} build of the {language} book failed (log: {log}):\n{tail}")
    return work / "_build" / builder


# Once the book page has loaded: every equation typeset (or MathJax failed), every image decoded.
PRINT_READY_SCRIPT = """
if (document.readyState !== 'complete') return null;
const maths = Array.from(document.querySelectorAll('.math'));
if (maths.length && !(window.MathJax && MathJax.startup && MathJax.startup.promise)) return null;
if (maths.some(el => !el.querySelector('mjx-container'))) return null;
if (Array.from(document.images).some(img => !img.complete)) return null;
return {maths: maths.length, errors: document.querySelectorAll('mjx-merror').length};
"""


def print_pdf(page: Path, target: Path, timeout: float) -> None:
    """Open a built page in headless Chromium (through chromedriver) and print it to ``target``."""
    chromium = browser_check.find_program(["chromium", "chromium-browser"], "install it with `apt-get install chromium`")
    chromedriver = browser_check.find_program(["chromedriver"], "install it with `apt-get install chromium-driver`")
    http_port, driver_port = browser_check.free_port(), browser_check.free_port()
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    server = subprocess.Popen([sys.executable, "-m", "http.server", str(http_port), "--bind", "127.0.0.1",
                               "--directory", str(page.parent)], **quiet)
    driver_process = subprocess.Popen([chromedriver, f"--port={driver_port}"], **quiet)
    driver = browser_check.WebDriver(f"http://127.0.0.1:{driver_port}")
    profile = tempfile.mkdtemp(prefix="export-pdf-")
    try:
        base = f"http://127.0.0.1:{http_port}"
        browser_check.wait_for_http(f"{base}/{page.name}", 30, "the local web server")
        browser_check.wait_for_http(f"http://127.0.0.1:{driver_port}/status", 30, "chromedriver")
        driver.start(chromium, profile)

        def command(path: str, payload: dict):
            """A WebDriver command that may take up to ``timeout``: loading and printing the whole book
            outlast the client's default of 120 s on a busy machine (the load took longer on a fresh clone)."""
            return driver._request("POST", f"/session/{driver.session_id}{path}", payload, timeout=timeout + 60)

        command("/timeouts", {"script": timeout * 1000, "pageLoad": timeout * 1000})
        command("/url", {"url": f"{base}/{page.name}"})
        state = driver.wait_for(PRINT_READY_SCRIPT, timeout, f"{page} to load and typeset its math")
        if state["errors"]:
            raise ExportError(f"MathJax reported {state['errors']} error(s) in {page}")
        # DevTools' own print command: WebDriver's /print gives up after 10 s on a long book with many equations.
        pdf = command("/goog/cdp/execute", {"cmd": "Page.printToPDF", "params": {
            "printBackground": True, "paperWidth": 8.27, "paperHeight": 11.69,  # A4, in inches
            "marginTop": 0.6, "marginBottom": 0.6, "marginLeft": 0.6, "marginRight": 0.6}})["data"]
        target.write_bytes(base64.b64decode(pdf))
    except browser_check.CheckFailed as failure:
        raise ExportError(f"printing {page} failed: {failure}") from None
    except (TimeoutError, urllib.error.URLError) as failure:
        raise ExportError(f"printing {page} failed: Chromium did not answer within {timeout:.0f} s ({failure}); "
                          f"on a busy machine, try --timeout {2 * timeout:.0f}") from None
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
        browser_check.stop(driver_process)
        browser_check.stop(server)


def export(language: str, formats: list[str], out: Path, chapters: list[str] | None, timeout: float) -> list[Path]:
    parts = language_chapters(language, chapters)
    work = out / f"work-{language}"
    written = []
    if "pdf" in formats:
        started = time.monotonic()
        # The printed pages typeset their maths with the MathJax the site serves from book/_vendor; without it
        # the wait for typesetting below would last until its timeout (a fresh clone has no book/_vendor yet).
        # A no-op when the pinned version is there.
        if subprocess.run([str(REPO_ROOT / "scripts" / "book" / "fetch_mathjax.sh")], cwd=REPO_ROOT,
                          stdout=subprocess.DEVNULL).returncode != 0:
            raise ExportError("MathJax could not be fetched into book/_vendor (see the line above); the PDF "
                              "needs it to typeset its maths: run scripts/book/fetch_mathjax.sh")
        site = sphinx_build(language, "singlehtml", work, parts)
        # singlehtml writes the book under the root chapter's name (book/en/about.html) but with links relative
        # to its output folder: the copy at the top of that folder is the one whose links work.
        page = site / "book.html"
        shutil.copy2(site / f"{parts[0][1][0]}.html", page)
        target = out / file_name(language, "pdf")
        print_pdf(page, target, timeout)
        written.append(target)
        print(f"{target.relative_to(REPO_ROOT) if target.is_relative_to(REPO_ROOT) else target}: "
              f"{target.stat().st_size / 1e6:.1f} MB in {time.monotonic() - started:.0f} s")
    if "epub" in formats:
        started = time.monotonic()
        built = sphinx_build(language, "epub", work, parts)
        target = out / file_name(language, "epub")
        shutil.copy2(built / file_name(language, "epub"), target)
        written.append(target)
        print(f"{target.relative_to(REPO_ROOT) if target.is_relative_to(REPO_ROOT) else target}: "
              f"{target.stat().st_size / 1e6:.1f} MB in {time.monotonic() - started:.0f} s")
        fallbacks = (built / FALLBACKS).read_text(encoding="utf-8").splitlines()
        if fallbacks:
            print(f"  {len(fallbacks)} equation(s) shown as TeX, not MathML (list: {built / FALLBACKS}):",
                  *fallbacks[:10], sep="\n    ")
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Build the course as PDF and/or EPUB, one file per language.")
    parser.add_argument("formats", nargs="+", choices=FORMATS)
    parser.add_argument("--language", choices=LANGUAGES, action="append", help="default: both")
    parser.add_argument("--chapters", nargs="+", help="only these chapters (names of book/en/*.md)")
    parser.add_argument("--out", type=Path, default=EXPORT_DIR, help=f"default: {EXPORT_DIR.relative_to(REPO_ROOT)}")
    parser.add_argument("--timeout", type=float, default=900, help="seconds to wait for MathJax before printing")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("XDG_RUNTIME_DIR", str(out))
    try:
        written = [path for language in (args.language or LANGUAGES)
                   for path in export(language, args.formats, out, args.chapters, args.timeout)]
    except ExportError as error:
        print(f"export.py: error: {error}", file=sys.stderr)
        return 2
    if out == EXPORT_DIR and args.chapters is None:
        print("`make book` links them from the site's landing page (book/_ext/offline_files.py)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
