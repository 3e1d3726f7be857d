#!/usr/bin/env bash
# Render a report's index.html in headless Chromium to a PNG screenshot, to check by eye that the
# page (inline SVG figures, embedded font, tables) looks right offline.
#
#   bench/render_report.sh path/to/index.html [OUT.png] [WIDTHxHEIGHT]
#
# Defaults: OUT = <html dir>/index.render.png, size 1400x4000. Installs Debian's `chromium`
# with apt-get when no chromium is on PATH (needs root, as in the project's CI containers).
# Network access is switched off for the page itself: the report must hold no external
# reference, so a missing font or figure shows up in the screenshot.
set -euo pipefail

html=${1:?usage: render_report.sh INDEX.html [OUT.png] [WIDTHxHEIGHT]}
[ -f "$html" ] || { echo "render_report.sh: no such file: $html" >&2; exit 2; }
html_abs=$(cd "$(dirname "$html")" && pwd)/$(basename "$html")
out=${2:-$(dirname "$html_abs")/index.render.png}
size=${3:-1400x4000}
w=${size%x*}
h=${size#*x}

browser=""
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then browser=$b; break; fi
done
if [ -z "$browser" ]; then
  echo "render_report.sh: installing chromium with apt-get" >&2
  if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi
  $sudo apt-get install -y chromium >/dev/null || { $sudo apt-get update >/dev/null && $sudo apt-get install -y chromium >/dev/null; }
  browser=chromium
fi

profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --disable-background-networking \
  --disable-component-update --disable-sync --no-first-run --hide-scrollbars \
  --user-data-dir="$profile" --screenshot="$out" --window-size="$w,$h" \
  "file://$html_abs" 2>"$profile/stderr.log" || { cat "$profile/stderr.log" >&2; exit 1; }
[ -s "$out" ] || { echo "render_report.sh: chromium wrote no screenshot" >&2; cat "$profile/stderr.log" >&2; exit 1; }
echo "$out"
