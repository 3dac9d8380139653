#!/usr/bin/env bash
# Reproduce the shipped policy assets/checkpoints/td3_grid40.pt (see docs/learning.md,
# thirtieth session): seed 0 of the route-compass recipe with the clock in the observation
# (--stall-clock 100) and a small CNN over the map crops (--map-conv-channels 16), 700k
# steps in one go, its checkpoint at 600k:
#   OUT=runs/td3-cnn16-s0 SEED=0 MAPS=6 STEPS=700000 PICK=600000 EXPORT=1 \
#     scripts/train_reference.sh --compass --compass-route --stall-clock 100 \
#     --map-conv-channels 16 --no-progress
# The shipped run is that command at commit 300b432 with mujoco 4.1.0 and torch
# 2.13.0+cpu, AMD EPYC, float32. Wall time on 2 shared vCPUs: 2 h 6 min to 700k (7553 s),
# with another training run and evaluations beside it throughout (alone it would be
# faster: about 170 steps/s against the 90-160 it made). Picked as the best of its 600k,
# 650k and 700k checkpoints on the 20 validation maps (seeds 2000-2019): 88.8%, 86.6%,
# 86.2%, against 83.9% for the policy it replaced; on the 50 test maps 89.1% against 85.4%.
# The policy shipped in the eighteenth to twenty-ninth sessions (td3-clock-s0) is the
# same command without --map-conv-channels 16 and with PICK=700000:
#   OUT=runs/td3-clock-s0 SEED=0 MAPS=6 STEPS=700000 PICK=700000 EXPORT=1 \
#     scripts/train_reference.sh --compass --compass-route --stall-clock 100 --no-progress
# That run is the command at commit e92c48f with mujoco 4.2.0 (pip's choice then;
# pyproject.toml now pins 4.1.0, with which every shipped policy is evaluated), so with
# 4.1.0 the command trains a policy of the same kind, not the same one. Wall time: 82 min,
# its control run beside it; picked on the validation maps (83.9% at 700k); 85.4% on the
# test maps.
# The policy shipped in the fourteenth to seventeenth sessions (td3-bctl-s2, the route
# compass without the clock, 1.1M steps, with mujoco 4.1.0) is
#   OUT=runs/td3-route-s2 SEED=2 MAPS=6 STEPS=1100000 RESUME_AT="700000 900000" \
#     PICK=1100000 EXPORT=1 scripts/train_reference.sh --compass --compass-route
# on a commit of the same kind: its first 700k steps ran at commit cf271c2, whose route
# compass review then changed (commit 69f888d: a slack of 1 cell around the robot instead
# of 2, and the arena's edge blocked). Exactly: a worktree at cf271c2 (`git worktree add
# ../mjcov-cf271c2 cf271c2`, a venv there), `OUT=runs/td3-route-s2 SEED=2 MAPS=6
# STEPS=700000 scripts/train_reference.sh --compass --compass-route` there, then on main
# `mjcov-train --resume ../mjcov-cf271c2/runs/td3-route-s2/latest.pt --out runs/td3-rcont-s2
# --total-steps 900000 --no-progress` and `mjcov-train --resume runs/td3-rcont-s2/latest.pt
# --out runs/td3-bctl-s2 --total-steps 1100000 --no-progress` (61 + 22 + 42 min).
# The policy shipped from the seventh to the thirteenth session (td3-map6xl-s2, no
# compass) is
#   OUT=runs/td3-map6xl-s2 SEED=2 MAPS=6 STEPS=700000 RESUME_AT="200000 400000" \
#     PICK=700000 EXPORT=1 scripts/train_reference.sh
# RESUME_AT lists the steps where the run stops and resumes from its latest.pt, as the
# shipped run did: a resume starts a new episode, so a run with stops is reproducible
# (tested) but not the same run as one without them. Stops should be multiples of 25000
# (the evaluation period): a run's final step is always evaluated, and such an extra
# evaluation can become its best.pt.
# (EXPORT=1 writes checkpoints/step-$PICK.pt over the shipped file; it needs PICK.)
#
# TD3 (Fujimoto's defaults, 256x256 MLPs) on MjCoverage-v0 at grid 40 with the shaped
# reward (new floor per m², a time penalty, a per-contact-onset penalty; equation (1)'s
# coverage term off), one update per 4 env steps, 1000-step training episodes (time limit
# factor 1) that also end after 100 steps without new floor (--stall-limit 100),
# egocentric maps of five 8x8 crops (MAPS=8, the default here: --map-size 8 --map-scales
# 1 2 4 8 16, 662 numbers of observation, not the env default's 2070; the shipped policy
# uses MAPS=6, five 6x6 crops, the compass and the clock: 387), evaluated every 25k steps on the held-out seeds
# 10000-10004, every evaluation's checkpoint kept (--keep-checkpoints).
#
# The seventh session's file is checkpoints/step-700000.pt of the run `td3-map6xl-s2`:
# of the final checkpoints of that session's seven runs, the best on 20
# validation maps (seeds 2000-2019, disjoint from the 50 test maps). Wall time: about
# 2 h 10 min on 2 shared vCPUs with two to six other jobs beside it (23 min to 200k, 28
# more to 400k, 77 more to 700k). The policy shipped in the sixth session is
# `OUT=runs/td3-map6long-s1 SEED=1 MAPS=6 STEPS=400000 RESUME_AT=200000 PICK=400000`.
# Runs reproduce bit for bit only on a CPU like the one that made them (the shipped run:
# AMD EPYC, float32; the seventh session's: a Xeon with AMX, where --obs-matmul auto runs the first layers in bfloat16; the same library
# versions). On another CPU this trains a policy of the same kind, not the same one
# (ninth session, AMD EPYC, float32: seed 2 covers 55.9% of the test maps at 200k
# against 49.4%, 66.7% at 700k against 79.9%, and 74.9% at 900k; 1M steps took 91 min,
# two runs side by side).
# A run's first N steps do not depend on STEPS: the 200k checkpoints of STEPS=500000 are
# bit-identical to those of STEPS=200000 (checked), so the policy shipped in the fifth
# session is `STEPS=200000 PICK=200000` (seed 0), and the sixth session's 8x8 runner-up
# `SEED=2 STEPS=500000 PICK=475000`.
# MAPS=16 gives the env default maps (four 16x16 crops, scales 1 2 4 8): every run of the
# first four sessions used them, so their commands in docs/learning.md need MAPS=16
# (the policy shipped in the third session, td3-stall-s0's best.pt at step 225k, is
# `MAPS=16 STEPS=300000`, stopped at 200k and resumed to 300k).
# The ablations of docs/learning.md: SEED=1, SEED=2; ALGO=ddpg SEED=0|1|2 (TD3 against
# DDPG, three seeds each, STEPS=200000, with MAPS=16 and with MAPS=6); STALL=none; MAPS=4;
# and the extra flags below (fifth session: --preact-penalty 1.0 --preact-margin 1.5
# with MAPS=16; --utd-ratio 0.5; seventh: --change-task --time-limit-factor 3 with
# --resume from a 400k checkpoint; eighth: --open-map with MAPS=6, RESUME_AT=200000;
# tenth: --gamma 0.995 with MAPS=6, STEPS=200000; eleventh: --compass with MAPS=6,
# STEPS=700000; twelfth: --compass --border-weight 4.0 with MAPS=6, STEPS=700000;
# thirteenth: --compass --compass-route with MAPS=6, STEPS=700000; fourteenth: --change-task
# --beta 0 and --change-task --stop-penalty 0.1 with --resume from the route runs at 900k;
# sixteenth: --compass --compass-route --stall-clock 100 with MAPS=6, STEPS=700000;
# nineteenth: --train-grid-sizes 40 40 100 with --resume from the shipped run at 700k;
# --compass --compass-route --stall-clock 100 with SEED=1 MAPS=6, and that with
# --n-step 3 (STEPS=700000) or --collision-onset-penalty 3.0 (STEPS=300000, resumed to 500k);
# twenty-fourth: --handover-share 0.5 with --resume from the clock runs at 700k to 900k;
# twenty-fifth, each the same resume: --handover-share 0.5 --handover-planner policy;
# --change-task --frontier-weight 2.0; --actor-lr 1e-4 --critic-lr 1e-4).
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
