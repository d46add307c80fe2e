#!/usr/bin/env bash
# pc with adaptive replanning on 1,000 pairs per rigid scene (the test-set size of the paper's
# rigid tables; run_rigid_bench.sh runs it on 100 pairs and plain descent on 1,000). About
# 0.4 s per query on one core (7 min per scene). Several copies can run at once (one per core):
# a scene is taken by one copy only (lock folder). Resumable: rerun, finished pairs are skipped
# (remove runs/bench_rigid/<scene>-pc1000.lock first).
#   nohup bash benchmarks/run_rigid_pc1000.sh > runs/rigid_pc1000.log 2>&1 &
set -uo pipefail
cd "$(dirname "$0")/.."
PAIRS=${PAIRS:-1000}
SCENES=${SCENES:-"se2_line_fixed se2_triangle_fixed se2_apartment_mobile_base se2_house_piano se3_house_drone se2_apartment_bear se2_house_toy_car se3_apartment_bird se2_line_cluttered se2_triangle_cluttered"}
out=benchmarks/results/rigid
mkdir -p "$out" runs/bench_rigid
for scene in $SCENES; do
  mkdir "runs/bench_rigid/$scene-pc$PAIRS.lock" 2> /dev/null || continue
  echo "=== $scene $(date)"
  OMP_NUM_THREADS=1 .venv/bin/pc-drake bench "$scene" --methods pc --pairs "$PAIRS" --time-limit 10 \
    --run-dir "runs/bench_rigid/$scene-pc$PAIRS" --json "$out/${scene}_pc$PAIRS.json" \
    --markdown "$out/${scene}_pc$PAIRS.md" > /dev/null || echo "FAILED pc $scene"
  echo "--- $scene done $(date)"
done
echo "=== rigid pc done $(date)"
