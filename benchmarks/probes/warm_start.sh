#!/usr/bin/env bash
# Warm start on a changed cell: arm4_crafted with its left pillar and beam moved
# (benchmarks/probes/warm_start/arm4_moved.yaml), trained 3 minutes from the shipped arm4 model, 3 minutes
# from scratch and 12 minutes from scratch (the shipped recipe's budget); each manifest holds SR / CSR
# on 100 held-out pairs and the final speed loss. Results: benchmarks/results/warm_start.md.
set -euo pipefail
cd "$(dirname "$0")/../.."
S=benchmarks/probes/warm_start/arm4_moved.yaml
for v in "warm3 --minutes 3 --init models/arm4_crafted/pc.pt" "scratch3 --minutes 3" "scratch12 --minutes 12"; do
  set -- $v; label=$1; shift
  .venv/bin/pc-drake train $S "$@" --out runs/warm/models/$label/pc.pt --run-dir runs/warm/runs/$label
done
