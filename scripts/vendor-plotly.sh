#!/usr/bin/env bash
# Refreshes the plotting library the dashboard embeds: plotly.js-dist-min from npm, unpacked into
# src/http/dashboard/vendor/ with its licence, and its version recorded in VENDORED.md.
#   scripts/vendor-plotly.sh            # the version pinned below
#   scripts/vendor-plotly.sh 4.1.2      # another version
set -euo pipefail
version="${1:-4.1.2}"
root="$(cd "$(dirname "$0")/.." && pwd)"
vendor="$root/src/http/dashboard/vendor"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
npm pack --silent "plotly.js-dist-min@$version" >/dev/null
tar -xzf plotly.js-dist-min-"$version".tgz
mkdir -p "$vendor"
cp package/plotly.min.js "$vendor/plotly.min.js"
if [ -f package/LICENSE ]; then cp package/LICENSE "$vendor/plotly.LICENSE"; fi
sha="$(sha256sum "$vendor/plotly.min.js" | cut -d' ' -f1)"
license="$(node -p "require('./package/package.json').license")"
cat > "$vendor/VENDORED.md" <<MD
# Vendored files

The dashboard embeds these files in the binary; nothing is fetched from the internet at run time.
Refresh them with \`scripts/vendor-plotly.sh [VERSION]\`.

| file | package | version | licence | sha256 |
|---|---|---|---|---|
| plotly.min.js | [plotly.js-dist-min](https://www.npmjs.com/package/plotly.js-dist-min) | $version | $license (see plotly.LICENSE) | \`$sha\` |
MD
echo "plotly.js-dist-min $version ($license) -> $vendor"
