#!/usr/bin/env bash
# `fmeanet report` and Graphviz (issue 30, class 6): a valid graph too large to draw (1 cause x
# 100,000 modes x 1 effect; dot would take hours) is not handed to dot: the command ends at once
# with the graph's size and the limit, and leaves no temporary file (the DOT text and the SVG go
# through pipes). A graph within the limit is still drawn.
# Usage: report_limits_test.sh BUILD_DIR
set -uo pipefail
bin="$1/cli/fmeanet"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/check.sh"
mkdir -p "$work/tmp"
export TMPDIR="$work/tmp"

# fan N: the graph JSON of one cause leading to N modes (p = 1/N each), each into one effect.
fan() {
  awk -v n="$1" 'BEGIN {
    printf "{\"name\": \"fan\", \"causes\": [{\"id\": \"c\"}], \"effects\": [{\"id\": \"e\", \"severity\": 1}],\n \"modes\": [";
    for (i = 0; i < n; i++) printf "%s{\"id\": \"m%d\"}", (i ? ", " : ""), i;
    printf "],\n \"links\": [";
    for (i = 0; i < n; i++) printf "%s{\"from\": \"c\", \"to\": \"m%d\", \"p\": %.17g}", (i ? ", " : ""), i, 1 / n;
    for (i = 0; i < n; i++) printf ", {\"from\": \"m%d\", \"to\": \"e\", \"p\": 1}", i;
    printf "]}\n";
  }'
}
fan 100000 >"$work/big.json"
check big-is-valid 0 "ok \(1 causes?, 100000 modes, 1 effects?, 200000 links\)" -- \
  "$bin" graph validate "$work/big.json"
# fmeanet report draws through report::dot_to_svg, which refuses before dot starts. (Once the
# command draws through report::draw_graph it writes the report with the reason in its graph
# section instead: then expect exit 0 and "Not drawn: the graph has 100,002 nodes (1 cause,
# 100,000 modes, 1 effect) and 200,000 links, more than the 2,500" in big.html.)
check big-not-drawn 1 "not drawn: the DOT text has 300,00[0-9] statements \(nodes and links\), more than the 2,500 Graphviz lays out in reasonable time" -- \
  "$bin" report --prior "$work/big.json" --calibrated "$work/big.json" --out "$work/big.html"
check no-temporary-file 0 "" -- test -z "$(ls -A "$work/tmp")"

fan 50 >"$work/small.json"
check small-drawn 0 "wrote $work/small.html" -- \
  "$bin" report --prior "$work/small.json" --calibrated "$work/small.json" --out "$work/small.html"
check small-has-svg 0 "<svg" -- cat "$work/small.html"
check small-no-temporary-file 0 "" -- test -z "$(ls -A "$work/tmp")"

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
