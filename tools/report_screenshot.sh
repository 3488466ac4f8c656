#!/usr/bin/env bash
# Render the report's index.html in headless Chromium (Debian package `chromium`), take a
# screenshot, and check that every experiment of summary.json has its section and its plots
# (linked SVG files) in the rendered DOM and that the page logged no console errors.
#
# Usage: tools/report_screenshot.sh [REPORT_DIR]   (default: report)
# Install Chromium first if needed: apt-get install -y chromium
set -euo pipefail
dir="${1:-report}"
page="$(cd "$dir" && pwd)/index.html"
[ -f "$page" ] || { echo "no $page: run 'cargo run --release -- report' first" >&2; exit 2; }
chrome="$(command -v chromium || command -v chromium-browser || true)"
[ -n "$chrome" ] || { echo "chromium not found (apt-get install -y chromium)" >&2; exit 2; }
profile="$(mktemp -d)"
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
       --disable-background-networking --disable-component-update --disable-sync
       --user-data-dir="$profile" --window-size=1280,4000)
"$chrome" "${flags[@]}" --enable-logging=stderr --v=0 --dump-dom "file://$page" \
    > "$dir/rendered-dom.html" 2> "$dir/chromium-console.log" || true
"$chrome" "${flags[@]}" --screenshot="$dir/screenshot.png" "file://$page" 2>/dev/null || true
rm -rf "$profile"
status=0
if grep -E "CONSOLE\(|Uncaught|console.error" "$dir/chromium-console.log" | grep -vi "dbus\|gpu\|sandbox" ; then
  echo "console errors above" >&2; status=1
fi
python3 - "$dir" <<'PY' || status=1
import json, re, sys, os
d = sys.argv[1]
dom = open(os.path.join(d, "rendered-dom.html"), encoding="utf-8").read()
summary = json.load(open(os.path.join(d, "summary.json")))
bad = 0
for name, res in summary["experiments"].items():
    m = re.search(r'<section id="%s" class="experiment">(.*?)</section>' % re.escape(name), dom, re.S)
    if not m:
        print(f"missing section: {name}"); bad += 1; continue
    plots = os.listdir(os.path.join(d, name)) if os.path.isdir(os.path.join(d, name)) else []
    svgs = [p for p in plots if p.endswith(".svg")]
    shown = len(re.findall(r'<img src="%s/[^"]+\.svg"' % re.escape(name), m.group(1)))
    if "error" not in res and shown < len(svgs):
        print(f"{name}: {shown} plots shown, {len(svgs)} SVG files"); bad += 1
print(f"checked {len(summary['experiments'])} sections, {bad} problems")
sys.exit(1 if bad else 0)
PY
[ -s "$dir/screenshot.png" ] || { echo "no screenshot written" >&2; status=1; }
echo "screenshot: $dir/screenshot.png"
exit $status
