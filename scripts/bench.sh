#!/usr/bin/env bash
# Runs every scaling benchmark (bench/bench_*.cpp but the renderer's) with 3 repetitions and
# writes their JSON into bench/results/ (medians, means and stddevs as aggregates), then the
# memory probe and the plot. Usage: bash scripts/bench.sh [BUILD_DIR] (default build).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
out="$root/bench/results"
mkdir -p "$out"
for b in grid neighbors diffusion navigation control integrate step peers; do
  "$build/bin/bench_$b" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
    --benchmark_min_time=0.1 --benchmark_out_format=json --benchmark_out="$out/bench_$b.json"
done
"$build/bin/perf_memory" 1000000 2 2 | tee "$out/memory_1m.json"
bash "$root/scripts/bench-plot.sh"
