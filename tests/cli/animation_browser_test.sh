#!/usr/bin/env bash
# An episode's HTML animation (`fmeanet render --animation FILE.html`) opened in a real browser:
# headless Chromium loads the page from disk, the address's #t=N picks the frame, and the test
# checks the script ran without errors and showed that frame (slider, label, picture: the N-th
# PNG of the page's frames), clamped past the last one. Usage: animation_browser_test.sh
# BUILD_DIR SOURCE_DIR. Exits 77 (ctest: skipped) only when chromium is not installed;
# scripts/install-deps.sh, which `make test` runs first, installs it.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/browser.sh"

check render 0 "wrote .*walk.html \(21 frames\)" -- "$fmeanet" render --width 10 --height 10 \
  --agents 3 --density high --policy random --seed 4 --steps 20 --animation "$work/walk.html"
check no_external_resources 1 "" -- grep -Eq '(src|href)="(https?:)?//' "$work/walk.html"

# The frame's base64 PNG as the page holds it (the N-th string of `const frames = [...]`).
frame() {
  /usr/bin/python3 -c '
import json, re, sys
page = open(sys.argv[1]).read()
frames = json.loads(re.search(r"const frames = (\[.*?\]);", page).group(1))
print(frames[int(sys.argv[2])])' "$work/walk.html" "$1"
}
for want in 0 7 20; do
  "$browser" "${flags[@]}" --dump-dom "file://$work/walk.html#t=$want" >"$work/dom$want.html" \
    2>"$work/dom$want.log"
  check "loads_t$want" 0 "" -- test -s "$work/dom$want.html"
  check "no_script_errors_t$want" 1 "" -- \
    grep -Eiq 'Uncaught|SyntaxError|ReferenceError|TypeError' "$work/dom$want.log"
  check "shows_frame_t$want" 0 "data-frame=\"$want\"" -- cat "$work/dom$want.html"
  check "label_t$want" 0 "<span id=\"label\">t = $want / 20</span>" -- cat "$work/dom$want.html"
  check "picture_t$want" 0 "" -- grep -qF "src=\"data:image/png;base64,$(frame "$want")\"" \
    "$work/dom$want.html"
done
# Past the last frame: the last one.
"$browser" "${flags[@]}" --dump-dom "file://$work/walk.html#t=999" >"$work/dom999.html" 2>/dev/null
check clamps_past_the_end 0 "<span id=\"label\">t = 20 / 20</span>" -- cat "$work/dom999.html"
check failures_table_or_none 0 "(<tr data-t=|None in this episode)" -- cat "$work/walk.html"

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
