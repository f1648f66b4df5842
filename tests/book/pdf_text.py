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

OBJECT = re.compile(rb"(\d+) 0 obj(.*?)endobj", re.S)
REFERENCE = rb"(\d+) 0 R"


def squeeze(text: str) -> str:
    """Text without any whitespace (PDF text extraction places spaces unreliably) and ligatures (ﬁ -> fi)."""
    return re.sub(r"\s+", "", unicodedata.normalize("NFKC", text))


def pdf_text(path: Path) -> str:
    """All the text of a PDF file, page after page."""
    if shutil.which("pdftotext"):
        return subprocess.run(["pdftotext", "-enc", "UTF-8", str(path), "-"], capture_output=True, text=True,
                              check=True, timeout=120).stdout
    return ChromiumPdf(path.read_bytes()).text()


class ChromiumPdf:
    def __init__(self, data: bytes) -> None:
        self.objects = {int(number): body for number, body in OBJECT.findall(data)}

    def stream(self, number: int) -> bytes:
        body = self.objects[number]
        start = body.find(b"stream")
        if start < 0:
            return b""
        start += len(b"stream")
        start += 2 if body[start:start + 2] == b"\r\n" else 1
        raw = body[start:body.rfind(b"endstream")].rstrip(b"\r\n")
        return zlib.decompress(raw) if b"/FlateDecode" in body[:start] else raw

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
        for number in numbers:
            stream = self.stream(number)
            for token in re.finditer(rb"/([\w.+-]+)\s+[\d.]+\s+Tf|<([0-9a-fA-F]*)>|(T\*|ET|Td|TD|')", stream):
                if token.group(1) is not None:
                    mapping, width = fonts.get(token.group(1), ({}, 1))
                elif token.group(2) is not None:
                    codes = bytes.fromhex(token.group(2).decode())
                    pieces.append("".join(mapping.get(codes[i:i + width], "") for i in range(0, len(codes), width)))
                else:
                    pieces.append(" ")
        return "".join(pieces)

    def text(self) -> str:
        pages = [body for body in self.objects.values() if re.search(rb"/Type\s*/Page\b(?!s)", body)]
        return "\n".join(self.page_text(page) for page in pages)
