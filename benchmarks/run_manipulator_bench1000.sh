#!/usr/bin/env bash
# The manipulator comparison on 1,000 pairs per scene (the issues' test-set size), for the methods
# that fit the time of one session on one core: the neural planners (pc, pc_noadapt, ntfields,
# pntfields; add METHODS="... lazy_prm_star rrt_connect" for more: about 13 and 15 min per scene).
# RRT* (5 s per query, always: 83 min per scene) and the other sampling planners keep their
# 100-pair tables (benchmarks/run_manipulator_bench.sh). Single-threaded, resumable (rerun to continue), merged
# into benchmarks/results/bench1000_<scene>.{json,md,png}.
#   nohup bash benchmarks/run_manipulator_bench1000.sh > runs/bench1000.log 2>&1 &
set -uo pipefail
cd "$(dirname "$0")/.."
SCENES=${SCENES:-"arm4_crafted arm6_crafted ur5_single_cabinet ur5_dual_cabinet"}
METHODS=${METHODS:-"ntfields,pntfields,pc_noadapt,pc"}
out=benchmarks/results
for m in $METHODS; do
  for scene in $SCENES; do
    OMP_NUM_THREADS=1 .venv/bin/pc-drake bench "$scene" --methods "$m" --pairs 1000 --run-dir "runs/bench1000/$scene" \
      > /dev/null || echo "FAILED $m $scene"
  done
done
# The merged table holds every method whose 1,000 records are complete in the run folder (not
# only this call's METHODS), so adding one method never drops the others from the table.
for scene in $SCENES; do
  all=$(.venv/bin/python - "runs/bench1000/$scene" <<'PY'
import json, sys
from pathlib import Path
order = "rrt_star rrt_connect lazy_prm_star fmm ntfields pntfields pc_noadapt pc".split()
done = []
for m in order:
    f = Path(sys.argv[1]) / f"{m}.json"
    if f.exists():
        d = json.loads(f.read_text())
        if d.get("unavailable") or len(d.get("records", [])) >= 1000:
            done.append(m)
print(",".join(done))
PY
)
  echo "merging $scene: $all"
  .venv/bin/pc-drake bench "$scene" --methods "$all" --pairs 1000 --run-dir "runs/bench1000/$scene" \
    --json "$out/bench1000_$scene.json" --markdown "$out/bench1000_$scene.md" --plot "$out/bench1000_$scene.png"
done
