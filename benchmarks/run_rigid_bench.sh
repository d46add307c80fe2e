#!/usr/bin/env bash
# The rigid-robot comparison (paper: 2D SE(2) table and 3D rigid-robot table) on our scenes:
#  - plain descent (pc_noadapt) on PAIRS (default 1,000) pairs per scene: cheap, the test-set size;
#  - every available method on SMALL (default 100) pairs with the paper's 10 s limit for the
#    sampling planners. RRT* is left out unless WITH_RRT_STAR=1: it always spends its full 10 s
#    (1,000 s per scene at 100 pairs). pc with adaptive replanning runs on the SMALL set only:
#    with the shipped rigid models many queries need replanning (about 1 s each when it fails).
# Waits for each scene's shipped model (models/<scene>/pc.pt), so it can run beside training;
# several copies can run at once (one per core): a scene is taken by one copy only (lock folder).
# Resumable: rerun and finished pairs are skipped (remove runs/bench_rigid/<scene>.lock first).
#   nohup bash benchmarks/run_rigid_bench.sh > runs/rigid_bench.log 2>&1 &
set -uo pipefail
cd "$(dirname "$0")/.."
PAIRS=${PAIRS:-1000}
SMALL=${SMALL:-100}
SCENES=${SCENES:-"se2_line_fixed se2_triangle_fixed se2_apartment_mobile_base se2_house_piano se3_house_drone se2_apartment_bear se2_house_toy_car se3_apartment_bird se2_line_cluttered se2_triangle_cluttered"}
BASELINES="rrt_connect,lazy_prm_star,fmm"
[ "${WITH_RRT_STAR:-0}" = "1" ] && BASELINES="rrt_star,$BASELINES"
out=benchmarks/results/rigid
mkdir -p "$out" runs/bench_rigid
for scene in $SCENES; do
  mkdir "runs/bench_rigid/$scene.lock" 2> /dev/null || continue
  while [ ! -f "models/$scene/pc.pt" ] || pgrep -f "pc-drake train $scene " > /dev/null; do sleep 20; done
  echo "=== $scene $(date)"
  OMP_NUM_THREADS=1 .venv/bin/pc-drake bench "$scene" --methods pc_noadapt --pairs "$PAIRS" --time-limit 10 \
    --run-dir "runs/bench_rigid/$scene-$PAIRS" --json "$out/${scene}_descent$PAIRS.json" \
    --markdown "$out/${scene}_descent$PAIRS.md" > /dev/null || echo "FAILED descent $scene"
  OMP_NUM_THREADS=1 .venv/bin/pc-drake bench "$scene" --methods "$BASELINES,pc_noadapt,pc" --pairs "$SMALL" --time-limit 10 \
    --run-dir "runs/bench_rigid/$scene-$SMALL" --json "$out/${scene}_all.json" --markdown "$out/${scene}_all.md" \
    --plot "$out/${scene}_all.png" > /dev/null || echo "FAILED all $scene"
  echo "--- $scene done $(date)"
done
echo "=== rigid done $(date)"
