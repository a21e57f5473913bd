#!/usr/bin/env bash
# Runs every Google Benchmark program in BUILD/bin and keeps JSON results in BUILD/bench/.
# Baselines (PCL, nanoflann, Embree built-ins) run inside the same programs, side by side.
set -euo pipefail
build=${1:-build}
out="$build/bench"
mkdir -p "$out"
shopt -s nullglob
for b in "$build"/bin/*_bench; do
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="$out/$name.json" --benchmark_out_format=json \
       --benchmark_counters_tabular=true
done
echo "bench: results in $out/"
