#!/usr/bin/env bash
# Retrain pc on rigid scenes with a changed network design, then re-benchmark what depends on the
# model: plain descent on 1,000 pairs, pc and pc_noadapt on the 100-pair table (the sampling
# baselines and FMM are reused from runs/bench_rigid/<scene>-100: they do not depend on the model),
# and pc with adaptive replanning on 1,000 pairs. PLAN = scene:minutes ...; SET = the design
# (pc-drake train --set ...). Several copies can run at once (one per core): a scene is taken by
# one copy only (lock folder runs/bench_rigid/<scene>-retrain.lock).
#   SET="model.fourier_scale=6" PLAN="se2_line_cluttered:14" nohup bash benchmarks/retrain_rigid.sh > runs/retrain.log 2>&1 &
set -uo pipefail
cd "$(dirname "$0")/.."
SET=${SET:-model.fourier_scale=6}
mkdir -p runs/bench_rigid
for item in ${PLAN:?PLAN=scene:minutes ...}; do
  IFS=: read -r scene minutes <<< "$item"
  mkdir "runs/bench_rigid/$scene-retrain.lock" 2> /dev/null || continue
  echo "=== train $scene $minutes min, --set $SET $(date)"
  sets=(); for s in $SET; do sets+=(--set "$s"); done
  .venv/bin/pc-drake train "$scene" --method pc --minutes "$minutes" --pairs 100000 --threads 1 "${sets[@]}" \
    || { echo "FAILED train $scene"; continue; }
  # the suites' run folders notice the new model (its hash) and plan its methods again
  .venv/bin/pc-drake bench-suite rigid --scenes "$scene" --methods pc_noadapt,pc_paper,pc
  .venv/bin/pc-drake bench-suite rigid1000 --scenes "$scene" --methods pc_noadapt,pc_paper,pc
done
echo "=== retrain done $(date)"
