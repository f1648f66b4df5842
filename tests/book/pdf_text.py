"""The text of a PDF, for the tests of the course's PDF files: poppler's ``pdftotext`` when installed, else a
small reader of what Chromium writes (enough for Chromium's PDFs, not a general PDF parser).

Chromium (Skia) writes each page's text as glyph codes in hex strings (``<0012003a> Tj``, ``[...] TJ``) in a
Flate-compressed content stream, with the font chosen by ``/F5 12 Tf`` from the page's resources; each font
carries a ``/ToUnicode`` CMap from glyph codes to Unicode. We read exactly that. Word spaces are not
reliable either way, so callers compare text with the whitespace taken out (``squeeze``).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import unicodedata
import zlib
from pathlib import Path

OBJECT_START = re.compile(rb"(?:^|[\r\n])(\d+) 0 obj")
REFERENCE = rb"(\d+) 0 R"


def squeeze(text: str) -> str:
    """Text without any whitespace (PDF text extraction places spaces unreliably) and ligatures (ﬁ -> fi)."""
    return re.sub(r"\s+", "", unicodedata.normalize("NFKC", text))


def pdf_text(path: Path, poppler_if_installed: bool = False) -> str:
    """All the text of a PDF file, page after page.

    By default always the reader below, so a check gives the same text on every machine (poppler writes
    MathJax's typeset equations differently, so the small book's equation check is written against this
    reader). ``poppler_if_installed=True`` uses ``pdftotext`` when present: the whole course's PDFs (400+
    pages) take this reader over ten minutes each, pdftotext seconds, and their check needs only the titles.
    """
    if poppler_if_installed and shutil.which("pdftotext"):
        return subprocess.run(["pdftotext", "-enc", "UTF-8", str(path), "-"], capture_output=True, text=True,
                              check=True, timeout=120).stdout
    return ChromiumPdf(path.read_bytes()).text()


# The content-stream tokens that matter for text, in the order Chromium writes them. ActualText is how Skia
# gives the text of a glyph whose ToUnicode entry is ambiguous (用 and the radical ⽤ share a glyph).
TEXT_TOKENS = re.compile(
    rb"/Span\s*<<\s*/ActualText\s*<(?P<actual>[0-9a-fA-F]*)>\s*>>\s*BDC"
    rb"|(?P<emc>\bEMC\b)"
    rb"|/(?P<font>[\w.+-]+)\s+[\d.]+\s+Tf"
    rb"|<(?P<glyphs>[0-9a-fA-F]*)>"
    rb"|(?P<move>\bT\*|\bET\b|\bTD\b|')"
)


class ChromiumPdf:
    def __init__(self, data: bytes) -> None:
        self.data = data
        self.starts = {int(match.group(1)): match.end() for match in OBJECT_START.finditer(data)}
        self.objects = {number: self.head(start) for number, start in self.starts.items()}

    def head(self, start: int) -> bytes:
        """An object's dictionary (or value): up to its stream's data, or to ``endobj``."""
        ends = [index for index in (self.data.find(b"stream", start), self.data.find(b"endobj", start)) if index >= 0]
        return self.data[start:min(ends)] if ends else self.data[start:]

    def stream(self, number: int) -> bytes:
        """An object's stream data, inflated when the stream says /FlateDecode; its /Length says where it ends."""
        head, start = self.objects[number], self.starts[number]
        begin = start + len(head)
        if not self.data.startswith(b"stream", begin):
            return b""
        begin += len(b"stream")
        begin += 2 if self.data[begin:begin + 2] == b"\r\n" else 1
        length = re.search(rb"/Length\s+(?:" + REFERENCE + rb"|(\d+))", head)
        if length is None:
            return b""
        size = int(length.group(2)) if length.group(2) else int(self.objects[int(length.group(1))].strip())
        raw = self.data[begin:begin + size]
        return zlib.decompress(raw) if b"/FlateDecode" in head else raw

    def dictionary(self, body: bytes, key: bytes) -> bytes:
        """The value of ``/key`` in a dictionary: a nested << >> dictionary, or the object a reference names."""
        match = re.search(rb"/" + key + rb"\s*(" + REFERENCE + rb"|<<)", body)
        if not match:
            return b""
        if match.group(2):
            return self.objects.get(int(match.group(2)), b"")
        depth, index = 0, match.start(1)
        while index < len(body):
            if body.startswith(b"<<", index):
                depth, index = depth + 1, index + 2
            elif body.startswith(b">>", index):
                depth, index = depth - 1, index + 2
                if depth == 0:
                    return body[match.start(1):index]
            else:
                index += 1
        return b""

    def cmap(self, font: bytes) -> tuple[dict[bytes, str], int]:
        """A font's glyph-code -> text map and its code length in bytes (2 for Type0 fonts)."""
        width = 2 if b"/Type0" in font else 1
        match = re.search(rb"/ToUnicode\s+" + REFERENCE, font)
        mapping: dict[bytes, str] = {}
        if not match:
            return mapping, width
        text = self.stream(int(match.group(1)))

        def unicode(hex_string: bytes) -> str:
            return bytes.fromhex(hex_string.decode()).decode("utf-16-be", errors="replace")

        for block in re.findall(rb"beginbfchar(.*?)endbfchar", text, re.S):
            for source, target in re.findall(rb"<([0-9a-fA-F]+)>\s*<([0-9a-fA-F]*)>", block):
                mapping[bytes.fromhex(source.decode())] = unicode(target)
        for block in re.findall(rb"beginbfrange(.*?)endbfrange", text, re.S):
            for first, last, target in re.findall(rb"<([0-9a-fA-F]+)>\s*<([0-9a-fA-F]+)>\s*(<[0-9a-fA-F]*>|\[[^\]]*\])", block):
                low, high = int(first, 16), int(last, 16)
                size = len(first) // 2
                targets = re.findall(rb"<([0-9a-fA-F]*)>", target)
                for offset, code in enumerate(range(low, high + 1)):
                    if target.startswith(b"["):
                        value = unicode(targets[offset]) if offset < len(targets) else ""
                    else:
                        base = bytes.fromhex(targets[0].decode())
                        value = (int.from_bytes(base, "big") + offset).to_bytes(len(base), "big").decode(
                            "utf-16-be", errors="replace")
                    mapping[code.to_bytes(size, "big")] = value
        return mapping, width

    def page_text(self, page: bytes) -> str:
        resources = self.dictionary(page, b"Resources")
        fonts_dictionary = self.dictionary(resources, b"Font")
        fonts = {name: self.cmap(self.objects.get(int(number), b""))
                 for name, number in re.findall(rb"/([\w.+-]+)\s+" + REFERENCE, fonts_dictionary)}
        contents = re.search(rb"/Contents\s*(\[[^\]]*\]|" + REFERENCE + rb")", page)
        numbers = [int(n) for n in re.findall(REFERENCE, contents.group(1))] if contents else []
        pieces: list[str] = []
        mapping, width = {}, 1
        actual_text = None  # inside a /Span with /ActualText: its text stands for the glyphs drawn there
        for number in numbers:
            stream = self.stream(number)
            for token in TEXT_TOKENS.finditer(stream):
                kind = token.lastgroup
                if kind == "actual":
                    actual_text = bytes.fromhex(token.group("actual").decode()).decode("utf-16", errors="replace")
                    pieces.append(actual_text)
                elif kind == "emc":
                    actual_text = None
                elif kind == "font":
                    mapping, width = fonts.get(token.group("font"), ({}, 1))
                elif kind == "glyphs" and actual_text is None:
                    codes = bytes.fromhex(token.group("glyphs").decode())
                    pieces.append("".join(mapping.get(codes[i:i + width], "") for i in range(0, len(codes), width)))
                elif kind == "move":
                    pieces.append(" ")
        return "".join(pieces)

    def text(self) -> str:
        pages = [body for body in self.objects.values() if re.search(rb"/Type\s*/Page\b(?!s)", body)]
        return "\n".join(self.page_text(page) for page in pages)
