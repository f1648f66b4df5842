"""Check or renew what each Chinese page records of its English twin's prose (the translation-drift guard).

    python scripts/book/drift.py                          # list the Chinese pages whose English twin changed
    python scripts/book/drift.py --renew book/zh/ppo.md   # the Chinese page follows book/en/ppo.md again
    python scripts/book/drift.py --renew                  # renew every Chinese page's record

Renew a page once its Chinese text says again what the English page says: the record (``en_prose_sha256``
in the front matter) is a hash of the English prose without code cells and with whitespace folded
(book/_ext/translation_drift.py). Exit status: 0 when every record matches, 1 when some page lags,
2 for a page that is not a Chinese chapter.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
import translation_drift  # noqa: E402  (the Sphinx extension holds the one definition of the record)

CHINESE_PAGES = REPO_ROOT / "book" / "zh"


def chinese_pages(names: list[str]) -> list[Path]:
    """The named pages (paths, or bare chapter names like ``ppo``), or every book/zh/*.md when none."""
    if not names:
        return sorted(CHINESE_PAGES.glob("*.md"))
    pages = []
    for name in names:
        path = Path(name) if name.endswith(".md") else CHINESE_PAGES / f"{name}.md"
        path = path if path.is_absolute() else (Path.cwd() / path)
        if path.resolve().parent != CHINESE_PAGES.resolve() or not path.is_file():
            raise translation_drift.DriftError(f"{name} is not a Chinese chapter (book/zh/NAME.md); name one that exists")
        pages.append(path.resolve())
    return pages


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--renew", action="store_true", help="record the English twin's current prose hash")
    parser.add_argument("pages", nargs="*", help="book/zh/NAME.md or NAME (default: every Chinese page)")
    args = parser.parse_args(argv)
    lagging = 0
    try:
        pages = chinese_pages(args.pages)
        for page in pages:
            shown = str(page.relative_to(REPO_ROOT))
            if args.renew:
                if translation_drift.renew(page):
                    print(f"renewed {shown}")
                continue
            message = translation_drift.problem(page, shown_as=shown)
            if message:
                lagging += 1
                print(message)
    except translation_drift.DriftError as error:
        print(f"drift.py: error: {error}", file=sys.stderr)
        return 2
    if not args.renew and not lagging:
        print(f"all {len(pages)} Chinese page(s) follow their English twin")
    return 1 if lagging else 0


if __name__ == "__main__":
    sys.exit(main())
