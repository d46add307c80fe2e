#!/usr/bin/env bash
# Add or rerun some methods in committed benchmark tables without rerunning the others
# (`pc-drake bench --reuse`: the table's other methods are carried over, same pairs checked).
# JOBS: one job per line, "scene pairs time_limit methods table [first [out_table]]":
#   table: benchmarks/results/<table>.json is reused and rewritten (.json, .md, .png);
#   first: plan only the first K pairs (for RRT*, which spends its whole limit on every query),
#   written to out_table instead.
# Several copies can run at once (one per core): a job is taken by one copy only (lock folder
# under runs/rebench); each job waits until no training started by benchmarks/train_rigid.sh runs.
# Resumable: remove the job's lock folder and rerun; finished pairs are skipped (run folders).
# The committed refresh (NTFields / P-NTFields for the rigid scenes, pc with the global
# replanning round, RRT* on the first 20 of the rigid 100-pair sets):
#   JOBS="$(cat benchmarks/rebench_jobs.txt)" nohup bash benchmarks/rebench.sh > runs/rebench_a.log 2>&1 &
#   JOBS="$(cat benchmarks/rebench_jobs.txt)" nohup bash benchmarks/rebench.sh > runs/rebench_b.log 2>&1 &
set -uo pipefail
cd "$(dirname "$0")/.."
mkdir -p runs/rebench
while read -r scene pairs limit methods table first out_table; do
  [ -z "${scene:-}" ] && continue
  case "$scene" in \#*) continue ;; esac
  [ "${first:--}" = "-" ] && first=""
  if [ -n "$first" ] && [ -z "${out_table:-}" ]; then  # never overwrite a full table with K pairs
    echo "FAILED $scene: a job with 'first' needs its own out_table"; continue
  fi
  out=benchmarks/results/${out_table:-$table}
  lock="runs/rebench/$(echo "$scene-$pairs-t$limit-$methods-${first:-all}-${out_table:-$table}" | tr '/,' '__').lock"
  mkdir "$lock" 2> /dev/null || continue
  while pgrep -f "^bash benchmarks/train_rigid\.sh" > /dev/null; do sleep 30; done  # no training beside it
  extra=()
  [ -n "$first" ] && extra=(--first "$first")
  echo "=== $scene $pairs pairs ${first:+first $first} $methods -> $out $(date)"
  OMP_NUM_THREADS=1 .venv/bin/pc-drake bench "$scene" --methods "$methods" --pairs "$pairs" --time-limit "$limit" \
    ${extra[@]+"${extra[@]}"} --reuse "benchmarks/results/$table.json" --run-dir "runs/rebench/$scene-$pairs-t$limit" \
    --json "$out.json" --markdown "$out.md" --plot "$out.png" < /dev/null > /dev/null || echo "FAILED $scene $pairs $methods"
  echo "--- done $(date)"
done <<< "${JOBS:?set JOBS}"
echo "=== rebench done $(date)"
