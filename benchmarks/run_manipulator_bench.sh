#!/usr/bin/env bash
# The manipulator comparison (paper: "Comparison of motion planning for manipulators"): every
# method on the same PAIRS pairs per scene, 5 s per query for the sampling planners.
# RRT* always spends its full time limit, so it runs as a second process beside the others
# (each process is single-threaded: torch and OMPL use one core each), and the two are merged
# through the shared run folder. Resumable: rerun the script and finished pairs are skipped.
#   nohup bash benchmarks/run_manipulator_bench.sh > runs/bench.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
PAIRS=${PAIRS:-100}
SCENES=${SCENES:-"arm4_crafted arm6_crafted ur5_single_cabinet ur5_dual_cabinet"}
OTHERS=${OTHERS:-"rrt_connect,lazy_prm_star,fmm,ntfields,pntfields,pc_noadapt,pc"}
out=benchmarks/results
(
  for scene in $SCENES; do
    .venv/bin/pc-drake bench "$scene" --methods rrt_star --pairs "$PAIRS" --run-dir "runs/bench/$scene" > /dev/null
  done
) &
star=$!
for scene in $SCENES; do
  .venv/bin/pc-drake bench "$scene" --methods "$OTHERS" --pairs "$PAIRS" --run-dir "runs/bench/$scene" > /dev/null
done
wait $star
for scene in $SCENES; do  # merge: all methods of the run folder, same pairs
  .venv/bin/pc-drake bench "$scene" --methods "rrt_star,$OTHERS" --pairs "$PAIRS" --run-dir "runs/bench/$scene" \
    --json "$out/bench_$scene.json" --markdown "$out/bench_$scene.md" --plot "$out/bench_$scene.png"
done
for scene in $SCENES; do cat "$out/bench_$scene.md"; done > $out/bench_manipulators.md  # not bench_summary.md
