#!/usr/bin/env bash
# Reproduce the shipped policy assets/checkpoints/td3_grid40.pt (see docs/learning.md).
#
# TD3 (Fujimoto's defaults, 256x256 MLPs) on MjCoverage-v0 at grid 40 with the shaped
# reward (new floor per m², a time penalty, a per-contact-onset penalty; equation (1)'s
# coverage term off), one update per 4 env steps, 1000-step training episodes (time limit
# factor 1) that also end after 100 steps without new floor (--stall-limit 100),
# evaluated every 25k steps on the held-out seeds 10000-10004.
#
# The shipped file is best.pt (step 200,000) of the second session's run `td3-stall-s0`:
# this command with --total-steps 300000, stopped by SIGTERM right after its evaluation
# at step 200,000 (--total-steps 200000 should give the same run: seeded, one torch
# thread; not re-run to check). Wall time 49 min on 2 shared vCPUs with two or three
# other jobs beside it. The ablations of docs/learning.md: STALL=none (td3-s0, 300k
# steps, 77 min) and ALGO=ddpg STALL=none STEPS=300000 (ddpg-s0, 73 min).
# Further arguments go to mjcov-train after these (a later flag wins), e.g.
#   OUT=runs/td3-ou-s0 scripts/train_reference.sh --exploration-noise 0.3 --noise-correlation 0.9
set -euo pipefail
cd "$(dirname "$0")/.."
ALGO=${ALGO:-td3}
SEED=${SEED:-0}
STALL=${STALL:-100}
STEPS=${STEPS:-200000}
OUT=${OUT:-runs/$ALGO-stall$STALL-s$SEED}
mjcov-train --algo "$ALGO" --seed "$SEED" --out "$OUT" --total-steps "$STEPS" \
  --learning-starts 5000 --utd-ratio 0.25 --eval-every 25000 --eval-episodes 5 \
  --buffer-size 300000 --time-limit-factor 1.0 --num-threads 1 \
  --alpha 0 --area-weight 50 --time-penalty 0.05 --collision-penalty 0.1 \
  --collision-onset-penalty 1.0 --stall-limit "$STALL" "$@"
# Only the reference run itself (no extra flags, the default folder) replaces the shipped file.
if [ "$ALGO" = td3 ] && [ "$SEED" = 0 ] && [ "$STALL" = 100 ] && [ $# -eq 0 ] \
    && [ "$OUT" = "runs/td3-stall100-s0" ]; then
  python scripts/export_policy.py "$OUT/best.pt" assets/checkpoints/td3_grid40.pt
fi
