"""Check the built course website in a real browser (headless Chromium) and crawl its links.

Run after `make book`:  python scripts/book/browser_check.py  (or `make browser-check`).

1. Link crawl (no browser): every internal href/src in _build/html/*.html must point to an existing file
   (and, for links to a page with a #fragment, to an existing id); no page may load a script, stylesheet,
   font or image from another host, since the site must work offline.
2. Browser: serve _build/html on 127.0.0.1 with `python -m http.server`, start Debian's chromium through
   chromedriver (the W3C WebDriver protocol, spoken here with urllib, so no extra Python package), and for
   every chapter in book/en and book/zh check that
   - the page title and the <h1> match the chapter's first heading;
   - every math element has been typeset by MathJax (an <mjx-container> inside, no error: an undefined
     macro is an error too, since _config.yml drops MathJax's noundefined package);
   - the sidebar shows this language's chapters and none of the other language's;
   - an algorithm page (vpg ... sac) shows math, a pseudocode box, a plot and a GIF of the agent;
   - every image produced by a notebook cell has loaded, and twins show the same number of them;
   - the .ipynb download link works and code cells have copy buttons;
   - the page fetched nothing from another host;
   - the site's own interface text (search box, "Contents", previous/next, the hidden-cell toggles, the
     download, full-screen, colour-mode and copy tooltips) is Chinese on a Chinese page and unchanged English
     on an English one;
   - clicking the language link lands on the twin page, in the other language.
   On one chapter per language (GLOSSARY_PAGE) it also checks that the first glossary term shows its
   tooltip on focus (the other language's term: Chinese on the English page, English on the Chinese one),
   that the dark colour mode turns the page and the tooltip dark, and that the search page finds this
   language's chapters for a query in this language (a Chinese query too: book/_ext/bilingual_search.py).
   At least one page per language must have rendered math and a plot, so the check cannot pass vacuously.
   The two languages are checked at the same time, in two Chromium sessions.

Exits 0 when everything holds, otherwise prints every failure and exits 1.
Needs: `apt-get install chromium chromium-driver`.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit

REPO_ROOT = Path(__file__).resolve().parents[2]
SITE = REPO_ROOT / "_build" / "html"
LANGUAGES = {"en": {"twin": "zh", "lang": "en"}, "zh": {"twin": "en", "lang": "zh-CN"}}
# Each of these must show math, a pseudocode box, a plot and a GIF of the trained agent.
ALGORITHM_PAGES = ("vpg", "trpo", "ppo", "ddpg", "td3", "sac")

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-dev-shm-usage",
    "--window-size=1280,1000",
    # Every host but our local server is unreachable, so a page that needs a CDN visibly breaks.
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
]


class CheckFailed(Exception):
    """One failed expectation; the message says which page and what was wrong."""


# --------------------------------------------------------------------------------------------------
# Part 1: crawl the static HTML


class LinkCollector(HTMLParser):
    """Collect link targets (with the tag and rel they come from) and element ids of one HTML page."""

    LINK_ATTRIBUTES = {"a": "href", "link": "href", "script": "src", "img": "src", "iframe": "src", "source": "src"}

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.links: list[tuple[str, str, str]] = []  # (tag, rel, url)
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        attributes = dict(attrs)
        if attributes.get("id"):
            self.ids.add(attributes["id"])
        if tag == "a" and attributes.get("name"):
            self.ids.add(attributes["name"])
        attribute = self.LINK_ATTRIBUTES.get(tag)
        if attribute and attributes.get(attribute):
            self.links.append((tag, (attributes.get("rel") or "").lower(), attributes[attribute]))


def parse_page(path: Path) -> LinkCollector:
    collector = LinkCollector()
    collector.feed(path.read_text(encoding="utf-8", errors="replace"))
    return collector


def is_external(url: str) -> bool:
    parts = urlsplit(url)
    return bool(parts.scheme or parts.netloc)


def site_pages(site: Path) -> list[Path]:
    """The HTML pages of the site (_static/ holds theme assets, including Jinja macro files, not pages)."""
    return sorted(page for page in site.rglob("*.html") if "_static" not in page.relative_to(site).parts)


def crawl_links(site: Path) -> list[str]:
    """Return a list of problems: broken internal links and resources loaded from other hosts."""
    problems = []
    pages = site_pages(site)
    parsed = {page: parse_page(page) for page in pages}
    for page, collector in parsed.items():
        where = page.relative_to(site)
        for tag, rel, url in collector.links:
            if is_external(url):
                scheme = urlsplit(url).scheme
                loads_resource = tag != "a" and not (tag == "link" and rel in {"canonical", "alternate"})
                if loads_resource and scheme in {"http", "https", ""}:
                    problems.append(f"{where}: loads {url} from another host (the site must work offline)")
                continue
            parts = urlsplit(url)
            if not parts.path:  # a fragment on the same page
                target = page
            else:
                target = (page.parent / unquote(parts.path)).resolve()
                if target.is_dir():
                    target = target / "index.html"
            if not target.is_file():
                problems.append(f"{where}: broken link {url!r} (no file {target})")
                continue
            fragment = unquote(parts.fragment)
            if fragment and target.suffix == ".html":
                target_ids = parsed[target].ids if target in parsed else parse_page(target).ids
                if fragment not in target_ids:
                    problems.append(f"{where}: link {url!r} points to a missing anchor #{fragment}")
    if not pages:
        problems.append(f"no HTML pages under {site}: run `make book` first")
    return problems


# --------------------------------------------------------------------------------------------------
# Part 2: a minimal W3C WebDriver client


class WebDriver:
    """Just the WebDriver commands this check needs, sent to chromedriver over HTTP."""

    def __init__(self, base_url: str) -> None:
        self.base_url = base_url
        self.session_id: str | None = None

    def _request(self, method: str, path: str, payload: dict | None = None, timeout: float = 120):
        data = json.dumps(payload).encode() if payload is not None else None
        request = urllib.request.Request(
            self.base_url + path, data=data, method=method, headers={"Content-Type": "application/json"}
        )
        try:
            with urllib.request.urlopen(request, timeout=timeout) as response:
                return json.loads(response.read().decode())["value"]
        except urllib.error.HTTPError as error:
            detail = json.loads(error.read().decode() or "{}").get("value", {})
            raise CheckFailed(f"WebDriver {method} {path}: {detail.get('error')}: {detail.get('message')}") from None

    def start(self, chromium_binary: str, user_data_dir: str) -> None:
        capabilities = {
            "browserName": "chrome",
            "goog:chromeOptions": {"binary": chromium_binary, "args": CHROMIUM_ARGS + [f"--user-data-dir={user_data_dir}"]},
        }
        value = self._request("POST", "/session", {"capabilities": {"alwaysMatch": capabilities}})
        self.session_id = value["sessionId"]

    def quit(self) -> None:
        if self.session_id:
            with contextlib.suppress(Exception):
                self._request("DELETE", f"/session/{self.session_id}", timeout=30)
            self.session_id = None

    def _session(self, method: str, path: str, payload: dict | None = None):
        return self._request(method, f"/session/{self.session_id}{path}", payload)

    def open(self, url: str) -> None:
        self._session("POST", "/url", {"url": url})

    def current_url(self) -> str:
        return self._session("GET", "/url")

    def title(self) -> str:
        return self._session("GET", "/title")

    def run(self, script: str, *args):
        """Run JavaScript in the page (the body of a function) and return its result."""
        return self._session("POST", "/execute/sync", {"script": script, "args": list(args)})

    def click(self, css_selector: str) -> None:
        element = self._session("POST", "/element", {"using": "css selector", "value": css_selector})
        element_id = next(iter(element.values()))
        self._session("POST", f"/element/{element_id}/click", {})

    def wait_for(self, script: str, timeout: float, what: str):
        """Poll a script until it returns something truthy; fail with `what` after `timeout` seconds."""
        deadline = time.monotonic() + timeout
        while True:
            result = self.run(script)
            if result:
                return result
            if time.monotonic() > deadline:
                raise CheckFailed(f"timed out after {timeout:.0f} s waiting for {what}")
            time.sleep(0.25)


# --------------------------------------------------------------------------------------------------
# Part 3: what a chapter page must show

# Returns a summary of the page once it has loaded and MathJax has finished (or null while waiting).
PAGE_STATE_SCRIPT = """
if (document.readyState !== 'complete') return null;
const mathElements = Array.from(document.querySelectorAll('article .math'));
if (mathElements.length > 0) {
  if (!(window.MathJax && MathJax.startup && MathJax.startup.promise)) return null;
  if (mathElements.some(el => !el.querySelector('mjx-container'))) return null;
}
const heading = document.querySelector('article h1');
const outputImages = Array.from(document.querySelectorAll('article .cell_output img'));
const ownOrigin = window.location.origin;
return {
  h1: heading ? heading.textContent.replace(/[#¶\\s]+$/, '').trim() : null,
  lang: document.documentElement.lang,
  math: mathElements.length,
  mathErrors: document.querySelectorAll('mjx-merror').length,
  images: outputImages.length,
  brokenImages: outputImages.filter(img => !(img.complete && img.naturalWidth > 0)).map(img => img.src),
  copyButtons: document.querySelectorAll('button.copybtn').length,
  codeBlocks: document.querySelectorAll('article div.highlight').length,
  notebookLink: (document.querySelector('a[href$=".ipynb"]') || {}).href || null,
  twinLink: (document.querySelector('.twin-language-link a') || {}).href || null,
  algorithmBoxes: document.querySelectorAll('article div.proof.algorithm').length,
  gifs: outputImages.filter(img => /\\.gif$/i.test(img.src) || img.src.startsWith('data:image/gif')).length,
  // Sidebar links a reader can see, by the language folder they lead to (hidden ones have no offsetParent).
  sidebarLanguages: Array.from(document.querySelectorAll('.bd-sidebar-primary a[href]'))
                      .filter(a => a.offsetParent !== null)
                      .map(a => (/\\/book\\/(en|zh)\\//.exec(a.href) || [null, 'shared'])[1]),
  foreignRequests: performance.getEntriesByType('resource').map(e => e.name)
                     .filter(name => !name.startsWith(ownOrigin) && !name.startsWith('data:')),
};
"""


def chapter_title(source: Path) -> str:
    """The text of the first `# ` heading of a chapter's Markdown source."""
    for line in source.read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    raise CheckFailed(f"{source} has no '# ' title")


def check_page(driver: WebDriver, base_url: str, language: str, name: str, timeout: float) -> dict:
    """Open one chapter page, check everything that does not involve navigation, return its state."""
    page = f"book/{language}/{name}.html"
    expected_title = chapter_title(REPO_ROOT / "book" / language / f"{name}.md")
    driver.open(f"{base_url}/{page}")
    state = driver.wait_for(PAGE_STATE_SCRIPT, timeout, f"{page} to load and typeset its math")

    def expect(condition: bool, message: str) -> None:
        if not condition:
            raise CheckFailed(f"{page}: {message}")

    title = driver.title()
    expect(title.startswith(expected_title), f"title {title!r} does not start with {expected_title!r}")
    expect(state["h1"] == expected_title, f"<h1> is {state['h1']!r}, expected {expected_title!r}")
    expect(state["lang"] == LANGUAGES[language]["lang"], f"<html lang> is {state['lang']!r}")
    expect(state["mathErrors"] == 0, f"MathJax reported {state['mathErrors']} error(s)")
    expect(not state["brokenImages"], f"images did not load: {state['brokenImages']}")
    expect(state["codeBlocks"] == 0 or state["copyButtons"] >= state["codeBlocks"],
           f"{state['copyButtons']} copy buttons for {state['codeBlocks']} code blocks")
    expect(not state["foreignRequests"], f"fetched from other hosts: {state['foreignRequests']}")
    expect(state["twinLink"] is not None, "no language link (.twin-language-link a)")
    other = LANGUAGES[language]["twin"]
    expect(language in state["sidebarLanguages"], "the sidebar shows none of this language's chapters")
    expect(other not in state["sidebarLanguages"], f"the sidebar also lists {other} chapters")
    if name in ALGORITHM_PAGES:
        expect(state["math"] > 0, "an algorithm page without rendered math")
        expect(state["algorithmBoxes"] > 0, "no pseudocode box (prf:algorithm)")
        expect(state["images"] > state["gifs"], "no plot")
        expect(state["gifs"] > 0, "no GIF of the trained agent")
    expect(state["notebookLink"] is not None, "no .ipynb download link")
    with urllib.request.urlopen(state["notebookLink"], timeout=30) as response:
        notebook = json.loads(response.read().decode("utf-8"))
    expect("cells" in notebook and notebook["cells"], f"{state['notebookLink']} is not a notebook")
    return state


# The site's own interface text: (what, CSS selector, the English the theme writes). On a Chinese page each of
# these that the page has must be Chinese (book/_ext/zh_interface.py); on an English page, exactly the English.
# Bootstrap moves a tooltip's title to data-bs-original-title once the page runs, so both are read.
INTERFACE_STRINGS = [
    ("search box placeholder", "input[type=search]", "placeholder", "Search this book..."),
    ("search button", ".search-button__default-text", "text", "Search"),
    ("right-hand contents title", ".bd-sidebar-secondary .onthispage", "text", "Contents"),
    ("previous label", ".prev-next-area .left-prev .prev-next-subtitle", "text", "previous"),
    ("next label", ".prev-next-area .right-next .prev-next-subtitle", "text", "next"),
    ("show-code toggle", "details.hide summary .collapsed", "text", "Show code cell source|Show code cell output|"
                                                                    "Show code cell outputs|Show code cell content"),
    ("hide-code toggle", "details.hide summary .expanded", "text", "Hide code cell source|Hide code cell output|"
                                                                  "Hide code cell outputs|Hide code cell content"),
    ("download menu", ".dropdown-download-buttons > button", "aria-label", "Download this page"),
    ("download notebook tooltip", ".btn-download-notebook-button", "tooltip", "Download notebook file"),
    ("download source tooltip", ".btn-download-source-button", "tooltip", "Download source file"),
    ("print tooltip", ".btn-download-pdf-button", "tooltip", "Print to PDF"),
    ("fullscreen tooltip", ".btn-fullscreen-button", "tooltip", "Fullscreen mode"),
    ("colour mode tooltip", ".theme-switch-button", "aria-label", "Color mode"),
    ("primary sidebar toggle", ".primary-toggle.btn", "tooltip", "Toggle primary sidebar"),
    ("copy button tooltip", "button.copybtn", "data-tooltip", "Copy"),
]
# Every page has these (the others only where the page has a hidden cell, a neighbour, a code block).
REQUIRED_INTERFACE_STRINGS = {"search box placeholder", "right-hand contents title", "download menu",
                              "fullscreen tooltip"}

INTERFACE_SCRIPT = """
const found = {};
for (const [what, selector, kind] of arguments[0]) {
  const element = document.querySelector(selector);
  if (!element) continue;
  let value;
  if (kind === 'text') value = element.textContent;
  else if (kind === 'tooltip') value = element.getAttribute('title') || element.getAttribute('data-bs-original-title')
                                       || element.getAttribute('aria-label');
  else value = element.getAttribute(kind);
  found[what] = (value || '').trim();
}
return found;
"""


def check_interface_language(driver: WebDriver, language: str, name: str) -> None:
    """On the page the browser shows: the interface strings are Chinese on a zh page and unchanged on an en one."""
    page = f"book/{language}/{name}.html"
    found = driver.run(INTERFACE_SCRIPT, [[what, selector, kind] for what, selector, kind, _ in INTERFACE_STRINGS])
    problems = [f"no {what}" for what in sorted(REQUIRED_INTERFACE_STRINGS - set(found))]
    for what, _, _, english in INTERFACE_STRINGS:
        if what not in found:
            continue
        value, allowed = found[what], english.split("|")
        if language == "zh" and (value in allowed or not any("\u4e00" <= char <= "\u9fff" for char in value)):
            problems.append(f"{what} is {value!r}, not Chinese")
        elif language == "en" and value not in allowed:
            problems.append(f"{what} is {value!r}, expected {english!r}")
    if problems:
        raise CheckFailed(f"{page}: interface text: " + "; ".join(problems))


def check_twin_link(driver: WebDriver, base_url: str, language: str, name: str, timeout: float) -> None:
    """From a chapter page, click the language link and check we land on its twin. The page is opened only
    if the browser is not on it already (after :func:`check_page`, it is: one page load fewer per page)."""
    twin = LANGUAGES[language]["twin"]
    page, twin_page = f"book/{language}/{name}.html", f"book/{twin}/{name}.html"
    if urlsplit(driver.current_url()).path != f"/{page}":
        driver.open(f"{base_url}/{page}")
    driver.wait_for("return document.readyState === 'complete'", timeout, f"{page} to load")
    driver.click(".twin-language-link a")
    driver.wait_for(
        f"return document.readyState === 'complete' && location.pathname.endsWith({json.dumps('/' + twin_page)})",
        timeout, f"the language link on {page} to open {twin_page}",
    )
    heading = driver.run("const h = document.querySelector('article h1'); "
                         "return h ? h.textContent.replace(/[#¶\\s]+$/, '').trim() : null;")
    expected = chapter_title(REPO_ROOT / "book" / twin / f"{name}.md")
    if heading != expected:
        raise CheckFailed(f"the language link on {page} led to a page titled {heading!r}, expected {expected!r}")
    lang = driver.run("return document.documentElement.lang;")
    if lang != LANGUAGES[twin]["lang"]:
        raise CheckFailed(f"the language link on {page} led to a page with lang={lang!r}")


# One chapter per language gets the glossary, colour-mode and search checks; the search queries are words
# that chapter uses in its language.
GLOSSARY_PAGE = "rl_intro1"
SEARCH_QUERIES = {"en": "policy gradient", "zh": "策略梯度"}

TOOLTIP_SCRIPT = """
const term = document.querySelector('article .glossary-term');
if (!term) return null;
term.focus();
const box = getComputedStyle(term, '::after');
return {gloss: term.dataset.gloss, content: box.content, display: box.display, background: box.backgroundColor,
        terms: document.querySelectorAll('article .glossary-term').length};
"""

COLOURS_SCRIPT = """
const rgb = (css) => (css.match(/[\\d.]+/g) || [0, 0, 0]).slice(0, 3).map(Number);
const luminance = ([r, g, b]) => (0.2126 * r + 0.7152 * g + 0.0722 * b) / 255;
const term = document.querySelector('article .glossary-term');
if (term) term.focus();
return {theme: document.documentElement.dataset.theme,
        background: luminance(rgb(getComputedStyle(document.body).backgroundColor)),
        text: luminance(rgb(getComputedStyle(document.querySelector('article p') || document.body).color)),
        tooltip: term ? luminance(rgb(getComputedStyle(term, '::after').backgroundColor)) : null};
"""


def check_glossary_tooltip(driver: WebDriver, language: str, name: str) -> str:
    """On the page the browser shows: the first glossary term's tooltip appears on focus, in the other language."""
    page = f"book/{language}/{name}.html"
    state = driver.run(TOOLTIP_SCRIPT)
    if state is None:
        raise CheckFailed(f"{page}: no glossary term (book/_ext/glossary.py marks the first use of each term)")
    if state["display"] == "none" or state["content"] in ("none", "normal", '""'):
        raise CheckFailed(f"{page}: the glossary tooltip does not show on focus (::after is {state['content']!r})")
    if json.loads(state["content"]) != state["gloss"]:
        raise CheckFailed(f"{page}: the tooltip shows {state['content']!r}, not the term's gloss {state['gloss']!r}")
    has_chinese = any("\u4e00" <= char <= "\u9fff" for char in state["gloss"])
    has_latin = any("a" <= char.lower() <= "z" for char in state["gloss"])
    if (language == "en" and not has_chinese) or (language == "zh" and not has_latin):
        raise CheckFailed(f"{page}: the tooltip {state['gloss']!r} does not give the term in the other language")
    return f"{state['terms']} glossary terms, tooltip {state['gloss']!r}"


def set_colour_mode(driver: WebDriver, mode: str, page: str) -> None:
    """Click the theme's colour-mode button until the page is in ``mode`` (it cycles through three modes)."""
    for _ in range(4):
        if driver.run("return document.documentElement.dataset.mode || document.documentElement.dataset.theme;") == mode:
            return
        driver.click(".theme-switch-button")
    raise CheckFailed(f"{page}: the colour-mode button never switched to {mode!r}")


def check_dark_mode(driver: WebDriver, language: str, name: str) -> str:
    """Dark mode: a dark page with light text, and a dark tooltip; then back to light for the other pages."""
    page = f"book/{language}/{name}.html"
    light = driver.run(COLOURS_SCRIPT)
    set_colour_mode(driver, "dark", page)
    dark = driver.run(COLOURS_SCRIPT)
    set_colour_mode(driver, "light", page)
    problems = []
    if dark["theme"] != "dark" or dark["background"] > 0.25 or dark["text"] < 0.6:
        problems.append(f"dark mode shows background luminance {dark['background']:.2f} and text {dark['text']:.2f}")
    if dark["tooltip"] is not None and dark["tooltip"] > 0.35:
        problems.append(f"the glossary tooltip stays light in dark mode ({dark['tooltip']:.2f})")
    if light["background"] < 0.75:
        problems.append(f"light mode background luminance is {light['background']:.2f}")
    if problems:
        raise CheckFailed(f"{page}: " + "; ".join(problems))
    return "dark mode dark (tooltip too)"


SEARCH_RESULTS_SCRIPT = """
const summary = document.querySelector('#search-results .search-summary, #search-results p');
if (!summary || !summary.textContent.trim() || document.querySelector('#search-progress:not(:empty)')) return null;
return Array.from(document.querySelectorAll('#search-results ul.search li a')).map(a => a.href);
"""


def check_search(driver: WebDriver, base_url: str, language: str, timeout: float) -> str:
    """The search page finds this language's chapters for a query in this language."""
    query = SEARCH_QUERIES[language]
    driver.open(f"{base_url}/search.html?q={urllib.parse.quote(query)}")
    links = driver.wait_for(SEARCH_RESULTS_SCRIPT, timeout, f"search results for {query!r}")
    own = [link for link in links if f"/book/{language}/" in link]
    if not own:
        raise CheckFailed(f"search for {query!r} found no {language} chapter (results: {links[:5]})")
    return f"search {query!r}: {len(own)} {language} chapter(s)"


# --------------------------------------------------------------------------------------------------
# Processes


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_for_http(url: str, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=5):
                return
        except (urllib.error.URLError, ConnectionError, OSError):
            if time.monotonic() > deadline:
                raise CheckFailed(f"{what} did not answer at {url} within {timeout:.0f} s") from None
            time.sleep(0.2)


def find_program(candidates: list[str], install_hint: str) -> str:
    for candidate in candidates:
        path = shutil.which(candidate)
        if path:
            return path
    raise CheckFailed(f"none of {candidates} found; {install_hint}")


def stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def check_language(driver_url: str, chromium: str, base_url: str, language: str, names: list[str],
                   timeout: float) -> tuple[dict, list[str], list[str]]:
    """Every chapter of one language in a browser session of its own. Returns (the page states by name, the
    problems, the report lines in page order)."""
    driver = WebDriver(driver_url)
    # Removed only after Chromium has quit (it keeps writing to its profile until then).
    profile = tempfile.mkdtemp(prefix=f"browser-check-{language}-")
    states, problems, lines = {}, [], []
    try:
        driver.start(chromium, profile)
        for name in names:
            try:
                states[name] = check_page(driver, base_url, language, name, timeout)
                check_interface_language(driver, language, name)
                if name == GLOSSARY_PAGE:
                    extra = [check_glossary_tooltip(driver, language, name), check_dark_mode(driver, language, name)]
                check_twin_link(driver, base_url, language, name, timeout)
                if name == GLOSSARY_PAGE:
                    lines.append(f"ok   book/{language}/{name}.html: " + "; ".join(extra))
                state = states[name]
                lines.append(f"ok   book/{language}/{name}.html: math {state['math']}, images {state['images']} "
                             f"(GIFs {state['gifs']}), algorithm boxes {state['algorithmBoxes']}, "
                             f"copy buttons {state['copyButtons']}, sidebar in its language, interface in its language, "
                             "language link works")
            except CheckFailed as failure:
                problems.append(str(failure))
                lines.append(f"FAIL {failure}")
        try:
            lines.append(f"ok   {check_search(driver, base_url, language, timeout)}")
        except CheckFailed as failure:
            problems.append(str(failure))
            lines.append(f"FAIL {failure}")
    except CheckFailed as failure:
        problems.append(str(failure))
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
    return states, problems, lines


def browser_checks(site: Path, timeout: float) -> list[str]:
    """The browser part (see the module docstring). The two languages are checked at the same time, each in
    its own Chromium session (a page spends most of its time typesetting math on one core)."""
    chapters = {lang: sorted(p.stem for p in (REPO_ROOT / "book" / lang).glob("*.md")) for lang in LANGUAGES}
    if chapters["en"] != chapters["zh"]:
        return [f"book/en and book/zh hold different chapters: {chapters}"]
    names = chapters["en"]
    chromium = find_program(["chromium", "chromium-browser"], "install it with `apt-get install chromium`")
    chromedriver = find_program(["chromedriver"], "install it with `apt-get install chromium-driver`")

    problems = []
    http_port, driver_port = free_port(), free_port()
    base_url = f"http://127.0.0.1:{http_port}"
    driver_url = f"http://127.0.0.1:{driver_port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    server = subprocess.Popen(   # http.server answers each request in a thread of its own
        [sys.executable, "-m", "http.server", str(http_port), "--bind", "127.0.0.1", "--directory", str(site)], **quiet
    )
    chromedriver_process = subprocess.Popen([chromedriver, f"--port={driver_port}"], **quiet)
    try:
        wait_for_http(f"{base_url}/index.html", 30, "the local web server")
        wait_for_http(f"{driver_url}/status", 30, "chromedriver")
        with ThreadPoolExecutor(max_workers=len(LANGUAGES)) as pool:
            futures = {language: pool.submit(check_language, driver_url, chromium, base_url, language, names, timeout)
                       for language in LANGUAGES}
            results = {language: future.result() for language, future in futures.items()}
        states = {}
        for language, (language_states, language_problems, lines) in results.items():
            print("\n".join(lines))
            problems += language_problems
            states.update({(language, name): state for name, state in language_states.items()})
        for name in names:
            if ("en", name) in states and ("zh", name) in states:
                en_images, zh_images = states["en", name]["images"], states["zh", name]["images"]
                if en_images != zh_images:
                    problems.append(f"{name}: {en_images} plots in English but {zh_images} in Chinese")
        for language in LANGUAGES:
            page_states = [s for (lang, _), s in states.items() if lang == language]
            if not any(s["math"] > 0 for s in page_states):
                problems.append(f"no {language} page showed rendered math")
            if not any(s["images"] > 0 for s in page_states):
                problems.append(f"no {language} page showed a plot image")
    except CheckFailed as failure:
        problems.append(str(failure))
    finally:
        stop(chromedriver_process)
        stop(server)
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Check the built book in headless Chromium.")
    parser.add_argument("--site", type=Path, default=SITE, help="the built HTML (default: _build/html)")
    parser.add_argument("--timeout", type=float, default=60, help="seconds to wait for each page")
    args = parser.parse_args(argv)

    started = time.monotonic()
    problems = crawl_links(args.site)
    print(f"link crawl: {len(site_pages(args.site))} pages, {len(problems)} problem(s)")
    for problem in problems:
        print(f"FAIL {problem}")
    if not problems:  # a broken build would only produce noise in the browser
        problems += browser_checks(args.site, args.timeout)

    elapsed = time.monotonic() - started
    if problems:
        print(f"\nbrowser check FAILED ({len(problems)} problem(s), {elapsed:.0f} s):", file=sys.stderr)
        for problem in problems:
            print(f"  - {problem}", file=sys.stderr)
        return 1
    print(f"\nbrowser check passed in {elapsed:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
