#!/usr/bin/env bash
# The planners' frontier of the quick rooms world with mismatch doorways (issue 27, part 1), on
# the episodes the rooms tables and the demo evaluate, and a longer set of episodes.
# Usage: docs/results/frontier/frontier.sh [OUT] (default /tmp/frontier); about a minute on 2 cores.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
fmeanet=${FMEANET:-$here/../../../build/cli/fmeanet}
out=${1:-/tmp/frontier}
config=$here/quick_rooms_mismatch.json
# The demo's PM episodes: 10 training maps, one episode each, seed 2024.
"$fmeanet" frontier --config "$config" --suite PM --maps 10 --episodes-per-map 1 \
    --out "$out/pm-10x1" | tee "$out-pm-10x1.txt"
# The rooms tables' PM episodes (quick preset: 5 maps x 2 episodes).
"$fmeanet" frontier --config "$config" --suite PM --maps 5 --episodes-per-map 2 \
    --out "$out/pm-5x2" | tee "$out-pm-5x2.txt"
# 20 maps x 10 episodes: the frontier with less noise.
"$fmeanet" frontier --config "$config" --suite ID --maps 20 --episodes-per-map 10 \
    --out "$out/id-20x10" | tee "$out-id-20x10.txt"
