#!/usr/bin/env bash
# Build only some chapters (both languages) into a separate folder, to check a page while writing it:
#   scripts/book/build_pages.sh ppo sac            -> _build/pages/ppo-sac/_build/html/
# Same settings as the full build (-W -n: warnings and cell errors fail), but a table of contents with
# just the landing page, the named chapters and the terminology page, so several writers can build at
# once without touching the real _build/. Links to chapters that are not part of this build are the
# only warnings it tolerates (their targets exist in the full book, built by scripts/book/build.sh).
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 1 ] || { echo "usage: scripts/book/build_pages.sh CHAPTER [CHAPTER ...]   (names of book/en/*.md)" >&2; exit 2; }
for name in "$@"; do
    for lang in en zh; do
        [ -f "book/$lang/$name.md" ] || { echo "error: book/$lang/$name.md does not exist" >&2; exit 2; }
    done
done
scripts/book/fetch_mathjax.sh >/dev/null
out="_build/pages/$(IFS=-; echo "$*")"
mkdir -p "$out"
toc="$out/_toc.yml"
{
    echo "format: jb-book"
    echo "root: book/index"
    echo "parts:"
    for lang in en zh; do
        echo "  - caption: $lang"
        echo "    chapters:"
        for name in "$@"; do echo "      - file: book/$lang/$name"; done
    done
    echo "  - caption: Reference"
    echo "    chapters:"
    echo "      - file: book/terminology"
} > "$toc"
if [[ -z "${XDG_RUNTIME_DIR:-}" || ! -d "${XDG_RUNTIME_DIR}" ]]; then
    export XDG_RUNTIME_DIR="$PWD/_build/xdg-runtime"; mkdir -p "$XDG_RUNTIME_DIR"; chmod 700 "$XDG_RUNTIME_DIR"
fi
export MUJOCO_GL="${MUJOCO_GL:-egl}"
log="$out/build.log"
set +e
jupyter-book build . --toc "$toc" --path-output "$out" -n --keep-going 2>&1 | tee "$log" | grep -v "^\s*$" | tail -n 40
status=${PIPESTATUS[0]}
set -e
[ "$status" -eq 0 ] || { echo; echo "==== jupyter-book failed (exit $status): see $log"; exit 1; }
# Every warning except a link to a chapter outside this partial build is an error.
problems=$(grep -E "WARNING|ERROR" "$log" | grep -v -E "unknown document|Unknown source document|toctree contains reference to|undefined label|IPKernelApp" || true)
if [ -n "$problems" ]; then
    echo; echo "==== problems (would fail the full build):"; echo "$problems"; exit 1
fi
echo; echo "OK: open $out/_build/html/book/en/$1.html"
