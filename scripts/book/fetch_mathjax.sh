#!/usr/bin/env bash
# Put MathJax 3 where Sphinx can serve it from the built site (book/_vendor/static/mathjax/).
#
# The book's pages must render math without reaching a CDN, so we take MathJax from the npm
# registry (the only network the build may use) and let Sphinx copy it into _build/html/_static/.
# Running it again is a no-op once the pinned version is in place.
set -euo pipefail

MATHJAX_VERSION="3.2.2"
cd "$(dirname "$0")/../.."
vendor_dir="book/_vendor"
target_dir="$vendor_dir/static/mathjax"
stamp_file="$target_dir/.version"

if [[ -f "$stamp_file" && "$(cat "$stamp_file")" == "$MATHJAX_VERSION" && -f "$target_dir/tex-chtml.js" ]]; then
    echo "MathJax $MATHJAX_VERSION already in $target_dir"
    exit 0
fi

if ! command -v npm >/dev/null; then
    echo "error: npm is needed to fetch MathJax (Debian: apt-get install npm)" >&2
    exit 1
fi

echo "Fetching mathjax@$MATHJAX_VERSION from the npm registry"
npm install --no-save --no-audit --no-fund --loglevel=error \
    --prefix "$vendor_dir/npm" "mathjax@$MATHJAX_VERSION"

# Keep only what the pages load: the tex-chtml.js bundle and what it fetches on demand
# (TeX extensions, CHTML fonts, the context menu and its accessibility parts).
es5_dir="$vendor_dir/npm/node_modules/mathjax/es5"
rm -rf "$target_dir"
mkdir -p "$target_dir"
cp "$es5_dir/tex-chtml.js" "$target_dir/"
for part in input output ui a11y sre; do
    cp -r "$es5_dir/$part" "$target_dir/$part"
done
echo "$MATHJAX_VERSION" > "$stamp_file"
echo "MathJax $MATHJAX_VERSION copied to $target_dir"
