#!/usr/bin/env bash
# Trains the shipped PC-Planner models (method pc) for the four manipulator scenes, one after
# another, in the background-friendly way: each run checkpoints every 2 minutes, resumes with
# RESUME=1, and writes models/<scene>/pc.{pt,json} (the manifest holds SR/CSR on 200 pairs).
#   MINUTES=9 nohup bash benchmarks/train_shipped.sh > runs/train_shipped.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
MINUTES=${MINUTES:-15}
SCENES=${SCENES:-"arm4_crafted arm6_crafted ur5_single_cabinet ur5_dual_cabinet"}
extra=()
[ "${RESUME:-0}" = "1" ] && extra+=(--resume)
for scene in $SCENES; do
  echo "=== $scene ($MINUTES min) $(date)"
  .venv/bin/pc-drake train "$scene" --method pc --minutes "$MINUTES" --pairs "${PAIRS:-150000}" "${extra[@]}"
done
