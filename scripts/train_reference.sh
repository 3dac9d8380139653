#!/usr/bin/env bash
# Reproduce the shipped policy assets/checkpoints/td3_grid40.pt (see docs/learning.md):
#   EXPORT=1 scripts/train_reference.sh   (EXPORT=1 writes the run's best.pt over it)
#
# TD3 (Fujimoto's defaults, 256x256 MLPs) on MjCoverage-v0 at grid 40 with the shaped
# reward (new floor per m², a time penalty, a per-contact-onset penalty; equation (1)'s
# coverage term off), one update per 4 env steps, 1000-step training episodes (time limit
# factor 1) that also end after 100 steps without new floor (--stall-limit 100),
# evaluated every 25k steps on the held-out seeds 10000-10004.
#
# The shipped file is best.pt (step 225,000) of the run `td3-stall-s0`: this command
# with STEPS=300000, stopped by SIGTERM at step 200,000 (second session) and continued to
# 300,000 with `mjcov-train --resume runs/td3-stall-s0-300k/latest.pt` (third session,
# on a copy of the run folder). A run without the stop is the same up to step 200,000
# (seeded, one torch thread) and differs after it: the episode in flight at the stop was
# dropped. Not re-run uninterrupted to check. Wall time to the shipped step 225,000:
# 57 min on 2 shared vCPUs with two to five other jobs beside it (71 min to 300,000).
# The ablations of docs/learning.md: SEED=1, SEED=2; ALGO=ddpg SEED=0|1|2 (TD3 against
# DDPG, three seeds each, STEPS=200000); STALL=none; and the extra flags below.
# Further arguments go to mjcov-train after these (a later flag wins), e.g.
#   OUT=runs/td3-ou-s0 scripts/train_reference.sh --exploration-noise 0.3 --noise-correlation 0.9
set -euo pipefail
cd "$(dirname "$0")/.."
ALGO=${ALGO:-td3}
SEED=${SEED:-0}
STALL=${STALL:-100}
STEPS=${STEPS:-300000}
OUT=${OUT:-runs/$ALGO-stall$STALL-s$SEED}
EXPORT=${EXPORT:-0}
mjcov-train --algo "$ALGO" --seed "$SEED" --out "$OUT" --total-steps "$STEPS" \
  --learning-starts 5000 --utd-ratio 0.25 --eval-every 25000 --eval-episodes 5 \
  --buffer-size 300000 --time-limit-factor 1.0 --num-threads 1 \
  --alpha 0 --area-weight 50 --time-penalty 0.05 --collision-penalty 0.1 \
  --collision-onset-penalty 1.0 --stall-limit "$STALL" "$@"
if [ "$EXPORT" = 1 ]; then  # only when asked: ablations must not replace the shipped file
  python scripts/export_policy.py "$OUT/best.pt" assets/checkpoints/td3_grid40.pt
fi
