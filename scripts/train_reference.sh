#!/usr/bin/env bash
# Reproduce the shipped policy assets/checkpoints/td3_grid40.pt (see docs/learning.md, and
# docs/learning-log.md, thirty-third session): seed 0 of the route-compass recipe with the
# clock in the observation (--stall-clock 100) and a small CNN of 8 channels over the map
# crops (--map-conv-channels 8), 700k steps in one go, its checkpoint at 600k:
#   OUT=runs/td3-cnn8-s0 SEED=0 MAPS=6 STEPS=700000 PICK=600000 EXPORT=1 \
#     scripts/train_reference.sh --compass --compass-route --stall-clock 100 \
#     --map-conv-channels 8 --no-progress
# The shipped run is that command at commit 638e0ff with mujoco 4.1.0 and torch
# 2.13.0+cpu, AMD EPYC, float32 (given as OUT=runs/td3-cnn16w8-s0 with --map-conv-channels
# 16 --map-conv-channels 8: the later flag wins, the same settings). Wall time on 2 shared
# vCPUs: 1 h 24 min to 600k (5044 s), 1 h 45 min to 700k (6305 s), with another training
# run, evaluations and test suites beside it throughout. Picked as the best of its 600k,
# 650k and 700k checkpoints on the 20 validation maps (seeds 2000-2019): 90.8%, 90.1%,
# 85.7%, against 88.8% for the policy it replaced; on the 50 test maps 90.6% against 89.1%.
#
# TD3 (Fujimoto's defaults, 256x256 MLPs) on MjCoverage-v0 at grid 40 with the shaped
# reward (new floor per m², a time penalty, a per-contact-onset penalty; equation (1)'s
# coverage term off), one update per 4 env steps, 1000-step training episodes (time limit
# factor 1) that also end after 100 steps without new floor (--stall-limit 100),
# egocentric maps of five 8x8 crops (MAPS=8, the default here: --map-size 8 --map-scales
# 1 2 4 8 16, 662 numbers of observation, not the env default's 2070; the shipped policy
# uses MAPS=6, five 6x6 crops, the compass and the clock: 387), evaluated every 25k steps
# on the held-out seeds 10000-10004, every evaluation's checkpoint kept (--keep-checkpoints).
#
# RESUME_AT lists the steps where the run stops and resumes from its latest.pt, as the
# shipped run did: a resume starts a new episode, so a run with stops is reproducible
# (tested) but not the same run as one without them. Stops should be multiples of 25000
# (the evaluation period): a run's final step is always evaluated, and such an extra
# evaluation can become its best.pt.
# (EXPORT=1 writes checkpoints/step-$PICK.pt over the shipped file; it needs PICK.)
#
# Runs reproduce bit for bit only on a CPU like the one that made them (the shipped run:
# AMD EPYC, float32; the seventh session's: a Xeon with AMX, where --obs-matmul auto runs
# the first layers in bfloat16; the same library versions). On another CPU this trains a
# policy of the same kind, not the same one
# (ninth session, AMD EPYC, float32: seed 2 covers 55.9% of the test maps at 200k
# against 49.4%, 66.7% at 700k against 79.9%, and 74.9% at 900k; 1M steps took 91 min,
# two runs side by side).
# A run's first N steps do not depend on STEPS: the 200k checkpoints of STEPS=500000 are
# bit-identical to those of STEPS=200000 (checked).
# The commands of the policies shipped before, and of the ablations, are in
# docs/learning-log.md ("The commands behind the shipped policies and the ablations").
# Every run keeps its replay buffer beside latest.pt (at exit and every 100k steps,
# --replay-every), so an interrupted run continues with
# `mjcov-train --resume $OUT/latest.pt --total-steps $STEPS --no-progress`.
# Further arguments go to mjcov-train after these (a later flag wins), e.g.
#   OUT=runs/td3-ou-s0 scripts/train_reference.sh --exploration-noise 0.3 --noise-correlation 0.9
# The body is one { ...; exit; } block: bash reads all of it before it runs any, so an
# edit to this file while a run is going does not change what that run does (bash reads
# a plain script as it goes; an edit during a run once ended one in a syntax error).
{
set -euo pipefail
cd "$(dirname "$0")/.."
ALGO=${ALGO:-td3}
SEED=${SEED:-0}
STALL=${STALL:-100}
STEPS=${STEPS:-200000}
OUT=${OUT:-runs/$ALGO-stall$STALL-s$SEED}
EXPORT=${EXPORT:-0}
RESUME_AT=${RESUME_AT:-}  # steps where the run stops and resumes, as the shipped run did
PICK=${PICK:-}  # the step whose checkpoint EXPORT=1 exports: no default, so a bare
# EXPORT=1 cannot put another run's checkpoint over the shipped one
if [ "$EXPORT" = 1 ] && [ -z "$PICK" ]; then
  echo "train_reference.sh: EXPORT=1 needs PICK=<step> (the shipped policy: PICK=600000)" >&2
  exit 2
fi
MAPS=${MAPS:-8}
case "$MAPS" in
  4) MAP_ARGS=(--map-size 4 --map-scales 1 2 4 8 16 32) ;;  # six scales: the same reach
  6) MAP_ARGS=(--map-size 6 --map-scales 1 2 4 8 16) ;;
  8) MAP_ARGS=(--map-size 8 --map-scales 1 2 4 8 16) ;;
  16) MAP_ARGS=() ;;  # the env defaults: --map-size 16 --map-scales 1 2 4 8
  *) echo "train_reference.sh: MAPS=$MAPS must be 4, 6, 8 or 16" >&2; exit 2 ;;
esac
if ! [[ "$STEPS" =~ ^[0-9]+$ ]] || [ "$STEPS" -le 0 ]; then
  echo "train_reference.sh: STEPS=$STEPS must be a positive step count" >&2
  exit 2
fi
prev=0
for stop in $RESUME_AT "$STEPS"; do  # each stop must be past the one before
  if ! [[ "$stop" =~ ^[0-9]+$ ]] || [ "$stop" -le "$prev" ]; then
    echo "train_reference.sh: RESUME_AT='$RESUME_AT' must be increasing step counts below STEPS=$STEPS" >&2
    exit 2
  fi
  prev=$stop
done
resume=()  # after "$@": a --resume given here starts the first segment only
for stop in $RESUME_AT "$STEPS"; do
  status=0
  mjcov-train --algo "$ALGO" --seed "$SEED" --out "$OUT" --total-steps "$stop" \
    --learning-starts 5000 --utd-ratio 0.25 --eval-every 25000 --eval-episodes 5 \
    --buffer-size 300000 --time-limit-factor 1.0 --num-threads 1 \
    --alpha 0 --area-weight 50 --time-penalty 0.05 --collision-penalty 0.1 \
    --collision-onset-penalty 1.0 --stall-limit "$STALL" --keep-checkpoints \
    ${MAP_ARGS[@]+"${MAP_ARGS[@]}"} "$@" ${resume[@]+"${resume[@]}"} || status=$?
  if [ "$status" -ne 0 ] && [ "$status" -lt 128 ]; then exit "$status"; fi  # not a signal
  if [ ! -f "$OUT/latest.pt" ]; then  # killed, or stopped twice, before its first save
    echo "train_reference.sh: mjcov-train stopped (status $status) before it saved $OUT/latest.pt" >&2
    exit $((status ? status : 1))
  fi
  reached=$(python -c 'import sys; from mjcov import checkpoint
print(checkpoint.load(sys.argv[1])["counters"]["step"])' "$OUT/latest.pt")
  if [ "$status" -ne 0 ] || [ "$reached" -lt "$stop" ]; then  # stopped early
    echo "train_reference.sh: the run stopped at step $reached before $stop; continue it with --resume $OUT/latest.pt" >&2
    exit $((status ? status : 1))
  fi
  resume=(--resume "$OUT/latest.pt")  # the next segment continues this one
done
if [ "$EXPORT" = 1 ]; then  # only when asked: ablations must not replace the shipped file
  python scripts/export_policy.py "$OUT/checkpoints/step-$PICK.pt" assets/checkpoints/td3_grid40.pt
fi
exit
}
