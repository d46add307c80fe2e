#!/usr/bin/env bash
# Sequential pc training of the rigid-robot and manifold scenes, one torch thread each (the other
# core ran the benchmarks), PLAN = scene:minutes ..., 100,000 training pairs. The shipped models
# were trained with this plan (se2_line_fixed first, 8 min; manifold_bunny last, 8 min).
# METHOD picks the field (pc, ntfields, pntfields; default pc). The shipped NTFields / P-NTFields
# baselines of the rigid scenes were trained 8 min each, one copy per method side by side:
#   METHOD=ntfields PLAN="se2_triangle_fixed:8 ..." nohup bash benchmarks/train_rigid.sh > runs/train_nt.log 2>&1 &
#   nohup bash benchmarks/train_rigid.sh > runs/train_rigid.log 2>&1 &
cd "$(dirname "$0")/.."
for item in ${PLAN:-se2_line_fixed:8 se2_triangle_fixed:8 se2_line_cluttered:8 se2_triangle_cluttered:8 se2_apartment_mobile_base:10 se2_house_piano:10 se3_house_drone:10 se2_apartment_bear:10 se2_house_toy_car:10 se3_apartment_bird:10 manifold_bunny:8}; do
  IFS=: read -r scene minutes <<< "$item"
  echo "=== $scene ${METHOD:-pc} $minutes min $(date)"
  .venv/bin/pc-drake train "$scene" --method "${METHOD:-pc}" --minutes "$minutes" --pairs 100000 --threads 1 ${EXTRA:-} || echo "FAILED $scene"
done
echo "=== done $(date)"
