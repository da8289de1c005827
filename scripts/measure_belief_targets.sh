#!/usr/bin/env bash
# The cause belief per action target (per_target_belief=true, the default) against the paper's
# single belief about the agent's own cell (false), with scripts/compare_settings.sh: fmea-net in
# the demo's setting, trained per seed, evaluated frozen on the ID and PM suites. Writes
# OUT/comparison.md.
#
#   scripts/measure_belief_targets.sh [BUILD_DIR] [OUT] [SEEDS] [STEPS]
#   (defaults: build, belief-targets, "1 2 3", 300000)
set -euo pipefail
here=$(dirname "$0")
exec "$here/compare_settings.sh" -b "${1:-build}" -o "${2:-belief-targets}" -s "${3:-1 2 3}" \
  -n "${4:-300000}" per_target_true "per_target_belief=true" \
  per_target_false "per_target_belief=false"
