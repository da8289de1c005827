#!/usr/bin/env bash
# Session 13's screen of learner candidates (issue 27, part 2): each alone against the default,
# 1.5M agent-steps, seeds 1-2, FMEA-Net and Static-FMEA, quick rooms world with mismatch doorways.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
pilot=$here/session13_pilot.sh
m="fmea-net static-fmea"
s="1 2"
"$pilot" default-1.5M 1500000 "$m" "$s"
"$pilot" warmup1M-1.5M 1500000 "$m" "$s" --set shaping_warmup=1000000
"$pilot" entropy0.03-1.5M 1500000 "$m" "$s" --set entropy_coef=0.03
"$pilot" envs16-1.5M 1500000 "$m" "$s" --set num_envs=16
"$pilot" gamma0.995-1.5M 1500000 "$m" "$s" --set gamma=0.995 --set gae_lambda=0.98
