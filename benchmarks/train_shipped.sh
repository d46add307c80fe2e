#!/usr/bin/env bash
# Trains the shipped PC-Planner models (method pc) for the four manipulator scenes, one after
# another (never two at once: two torch processes on two cores slow each other down many times).
# Each run checkpoints every 2 minutes, resumes with RESUME=1, and writes
# models/<scene>/pc.{pt,json} (the manifest holds SR/CSR on 100 held-out pairs).
#   nohup bash benchmarks/train_shipped.sh > runs/train_shipped.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
PLAN=${PLAN:-"arm4_crafted:10 arm6_crafted:15 ur5_single_cabinet:17 ur5_dual_cabinet:17"}
extra=()
[ "${RESUME:-0}" = "1" ] && extra+=(--resume)
for item in $PLAN; do
  scene=${item%%:*}; minutes=${item##*:}
  echo "=== $scene ($minutes min) $(date)"
  .venv/bin/pc-drake train "$scene" --method pc --minutes "$minutes" --pairs "${PAIRS:-150000}" "${extra[@]}"
done
