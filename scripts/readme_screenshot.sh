#!/usr/bin/env bash
# Refreshes docs/report-nagoya.png, the README's screenshot: renders the built-in Nagoya report
# with the release binary and photographs the top of the page in headless Chromium at 1280 px.
# Needs chromium (apt-get install chromium).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin="$(cargo build --release --message-format=json 2>/dev/null \
  | sed -n 's/.*"executable":"\([^"]*routes2report\)".*/\1/p' | tail -n 1)"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
# Run inside the temporary folder with relative paths: the page's header shows the command line.
(cd "$out" && "$bin" routes/nagoya.gpx --out out >/dev/null)
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1280,1900 \
  --user-data-dir="$out/profile" --screenshot="$PWD/docs/report-nagoya.png" "file://$out/out/nagoya/index.html" 2>/dev/null
echo "docs/report-nagoya.png: $(stat -c %s docs/report-nagoya.png) bytes"
