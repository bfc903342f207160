#!/usr/bin/env bash
# exac explain's report.html in headless Chromium (tests/browser/report_test.mjs).
# usage: browser_test.sh EXAC SOURCE_DIR TMP_DIR   (exit 77: skipped, with the reason)
set -u
EXAC=$1
SRC=$2
TMP=$3
if ! command -v node >/dev/null || [ ! -d "$SRC/tests/browser/node_modules/playwright-core" ]; then
  echo "browser test skipped: node or playwright-core is missing (bash tools/setup.sh installs them)"
  exit 77
fi
major=$(node -p 'process.versions.node.split(".")[0]' 2>/dev/null || echo 0)
if [ "$major" -lt 20 ]; then
  echo "browser test skipped: playwright-core needs Node.js 20 or later, this is $(node --version 2>/dev/null || echo none)"
  exit 77
fi
rm -rf "$TMP" && mkdir -p "$TMP"
"$EXAC" explain --checkpoint "$SRC/weights/model4-challenging.pt" --episodes 2 --out "$TMP/why" >"$TMP/explain.log" 2>&1 ||
  { echo "exac explain failed:"; cat "$TMP/explain.log"; exit 1; }
node "$SRC/tests/browser/report_test.mjs" "$TMP/why"
