#!/usr/bin/env bash
# Reproduce the shipped policy assets/checkpoints/td3_grid40.pt (see docs/learning.md).
#
# This session's run: the command below, stopped by SIGTERM to free the shared 2 cores
# for benchmarks and continued with `mjcov-train --resume runs/td3-a/latest.pt` twice
# (resume restores the step count, networks, optimisers, RNG states and the replay
# buffer), then stopped for good at step 56,311 after about 55 minutes of wall time on
# 2 busy vCPUs. Its best.pt (step 20,000) is the shipped file. The policy is weak (see
# docs/learning.md): it exists so that mjcov-render works out of the box.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/td3-a}
mjcov-train --total-steps 150000 --learning-starts 5000 --eval-every 10000 \
  --eval-episodes 3 --eval-max-steps 1000 --buffer-size 150000 --time-limit-factor 1.0 \
  --seed 0 --out "$OUT"
python scripts/export_policy.py "$OUT/best.pt" assets/checkpoints/td3_grid40.pt
