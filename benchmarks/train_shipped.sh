#!/usr/bin/env bash
# Trains the shipped time-field models for the manipulator scenes, one after another (never two
# at once: two torch processes on two cores slow each other down many times). METHODS picks the
# methods (pc, ntfields, pntfields; default pc), PLAN the scenes as scene:minutes[:steps]
# (a wall-clock budget and an optional step count), THREADS the torch threads (default 2).
# Each run checkpoints every 2 minutes, resumes with RESUME=1, and writes
# models/<scene>/<method>.{pt,json} (the manifest holds SR/CSR on 100 held-out pairs).
#   nohup bash benchmarks/train_shipped.sh > runs/train_shipped.log 2>&1 &
#   METHODS="ntfields pntfields" PLAN="arm4_crafted:12" nohup bash benchmarks/train_shipped.sh ...
set -euo pipefail
cd "$(dirname "$0")/.."
PLAN=${PLAN:-"arm4_crafted:10 arm6_crafted:15 ur5_single_cabinet:17 ur5_dual_cabinet:17"}
extra=()
[ "${RESUME:-0}" = "1" ] && extra+=(--resume)

for item in $PLAN; do
  IFS=: read -r scene minutes steps <<< "$item"
  step_args=()
  [ -n "$steps" ] && step_args+=(--steps "$steps")
  for method in ${METHODS:-pc}; do
    echo "=== $scene $method ($minutes min) $(date)"
    .venv/bin/pc-drake train "$scene" --method "$method" --minutes "$minutes" \
      --pairs "${PAIRS:-150000}" --threads "${THREADS:-2}" "${step_args[@]}" "${extra[@]}"
  done
done
