#!/usr/bin/env bash
# `fmeanet report` opened in a real browser: headless Chromium loads the HTML file from disk (no
# network), and the test checks that the page's script ran without errors (it sets data-rendered
# on <body> as its last statement), that the graph's SVG and the tables are in the rendered DOM,
# and that a screenshot is drawn. Usage: report_browser_test.sh BUILD_DIR SOURCE_DIR
# Exits 77 (ctest: skipped) only when chromium is not installed; scripts/install-deps.sh, which
# `make test` runs first, installs it.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/browser.sh"
ex=$src/examples/worksheets

check import 0 "wrote" -- "$fmeanet" worksheet import "$ex/cooling-pump.csv" --out "$work/pump.json"
check calibrate 0 "intervals" -- "$fmeanet" calibrate --prior "$work/pump.json" \
  --events "$ex/pump-events.jsonl" --out "$work/cal.json" --intervals 0.95
check report 0 "wrote .*report.html" -- "$fmeanet" report --prior "$work/pump.json" \
  --calibrated "$work/cal.json" --events "$ex/pump-events.jsonl" --out "$work/report.html"

# Self-contained: no URL the page would fetch (the SVG's xmlns/xlink namespaces are not fetched).
check no_external_resources 1 "" -- grep -Eq '(src|href)="(https?:)?//' "$work/report.html"

flags+=(--window-size=1280,2400)
"$browser" "${flags[@]}" --dump-dom "file://$work/report.html" >"$work/dom.html" 2>"$work/dom.log"
rc=$?
check chromium_loads_the_page 0 "" -- test $rc -eq 0
# A script error is logged as an uncaught exception on the console.
check no_script_errors 1 "" -- grep -Eiq 'Uncaught|SyntaxError|ReferenceError|TypeError' "$work/dom.log"
check script_ran 0 "" -- grep -q 'data-rendered="yes"' "$work/dom.html"
check svg_in_dom 0 "" -- grep -q 'data-svg="yes"' "$work/dom.html"
check graph_has_nodes 0 "" -- grep -q 'class="node"' "$work/dom.html"
for id in w_cm w_me ranking-before ranking-after; do
  check "table_$id" 0 "" -- grep -q "id=\"$id\"" "$work/dom.html"
done
check events_table 0 "" -- grep -q 'class="events"' "$work/dom.html"

"$browser" "${flags[@]}" --screenshot="$work/shot.png" "file://$work/report.html" \
  >"$work/shot.log" 2>&1
check screenshot_written 0 "" -- test -s "$work/shot.png"
# PNG signature, then the IHDR width and height (big-endian) at bytes 16-23.
png_size() {
  local b
  b=($(od -An -tu1 -N24 "$1"))
  [[ ${b[1]} -eq 80 && ${b[2]} -eq 78 && ${b[3]} -eq 71 ]] || { echo "not a PNG"; return 1; }
  echo "$(( (b[16] << 24) | (b[17] << 16) | (b[18] << 8) | b[19] )) x $(( (b[20] << 24) | (b[21] << 16) | (b[22] << 8) | b[23] ))"
}
check screenshot_is_png 0 "^1280 x 2400$" -- png_size "$work/shot.png"
# A blank page compresses to a few kB; the drawn graph and tables make it much larger.
size=$(stat -c %s "$work/shot.png" 2>/dev/null || echo 0)
check screenshot_not_blank 0 "" -- test "$size" -gt 50000

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
