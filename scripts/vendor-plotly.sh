#!/usr/bin/env bash
# Rebuilds the plotting library the dashboard embeds: a partial bundle of plotly.js with only the
# trace types the dashboard draws (scatter, scattergl, scatter3d), about 2 MB instead of the full
# bundle's 4.8 MB, so a page has less to fetch, parse and run before its first plot.
# It installs plotly.js from npm with esbuild in a scratch directory, bundles
# lib/core + the traces as the global `Plotly` (the way plotly.js's own build does), and writes
# src/http/dashboard/vendor/plotly.min.js with its licence and VENDORED.md.
#   scripts/vendor-plotly.sh            # the version pinned below
#   scripts/vendor-plotly.sh 4.1.2      # another version
# A trace type the dashboard starts to use must be added to TRACES (Plotly otherwise draws
# nothing and logs a warning).
set -euo pipefail
version="${1:-4.1.2}"
esbuild_version=0.28.2
TRACES=(scatter scattergl scatter3d)
root="$(cd "$(dirname "$0")/.." && pwd)"
vendor="$root/src/http/dashboard/vendor"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
echo '{"name":"beamopt-plotly-bundle","private":true}' >package.json
# buffer and stream-browserify stand in for Node built-ins that gl-text's dependencies require.
npm install --silent --no-audit --no-fund "plotly.js@$version" "esbuild@$esbuild_version" buffer@6 stream-browserify@3 >/dev/null
{
  echo "'use strict';"
  echo "var Plotly = require('plotly.js/lib/core');"
  echo "Plotly.register(["
  for trace in "${TRACES[@]}"; do
    if [ "$trace" != scatter ]; then echo "  require('plotly.js/lib/$trace'),"; fi
  done
  echo "]);"
  echo "module.exports = Plotly;"
} >entry.js
# The same esbuild settings as plotly.js's esbuild-config.js; CSS (maplibre's, for map traces the
# bundle does not have) is dropped.
npx --no-install esbuild entry.js --bundle --minify --format=iife --global-name=Plotly \
  --target=es2016 --define:global=window --define:define.amd=false \
  --alias:regl=@plotly/regl --alias:stream=stream-browserify --loader:.css=empty \
  --banner:js="/* plotly.js v$version, partial bundle: ${TRACES[*]} (scripts/vendor-plotly.sh). MIT licence, see plotly.LICENSE. */" \
  --log-level=warning --outfile=plotly.min.js
mkdir -p "$vendor"
cp plotly.min.js "$vendor/plotly.min.js"
cp node_modules/plotly.js/LICENSE "$vendor/plotly.LICENSE"
sha="$(sha256sum "$vendor/plotly.min.js" | cut -d' ' -f1)"
bytes="$(wc -c <"$vendor/plotly.min.js")"
license="$(node -p "require('./node_modules/plotly.js/package.json').license")"
cat >"$vendor/VENDORED.md" <<MD
# Vendored files

The dashboard embeds these files in the binary; nothing is fetched from the internet at run time.
Rebuild them with \`scripts/vendor-plotly.sh [VERSION]\`.

| file | package | version | licence | sha256 |
|---|---|---|---|---|
| plotly.min.js | [plotly.js](https://www.npmjs.com/package/plotly.js), partial bundle: ${TRACES[*]} (esbuild $esbuild_version) | $version | $license (see plotly.LICENSE; the licences of the bundled dependencies are kept in the file) | \`$sha\` |

The bundle is $bytes bytes. Another trace type needs adding to \`TRACES\` in the script.
MD
echo "plotly.js $version ($license), traces ${TRACES[*]}: $bytes bytes -> $vendor"
