#!/usr/bin/env bash
# Two builds side by side on one machine: the step (with and without metrics), neighbour, control
# and navigation benchmarks at 10^6 agents (and the step at 10^4 and 10^5), each binary of BEFORE
# then of AFTER, alternated ROUNDS times, medians of 3 repetitions. On a shared machine the
# alternation is what makes the two columns comparable: both see the same load. Prints one line
# per benchmark and round.
# Usage: bash scripts/bench-compare.sh BEFORE_BUILD_DIR AFTER_BUILD_DIR [ROUNDS] (default 2).
# A BEFORE build of an older commit: git worktree add /tmp/before REV && cmake --preset release
# there, then build its bench_step bench_neighbors bench_control bench_navigation.
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: bash scripts/bench-compare.sh BEFORE_BUILD_DIR AFTER_BUILD_DIR [ROUNDS]" >&2
  exit 2
fi
before="$1/bin"
after="$2/bin"
rounds="${3:-2}"
for dir in "$before" "$after"; do
  for b in bench_step bench_neighbors bench_control bench_navigation; do
    [[ -x "$dir/$b" ]] || { echo "bench-compare: $dir/$b is missing (build it first)" >&2; exit 1; }
  done
done
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

run() {  # label binary filter
  "$2" --benchmark_filter="$3" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
    --benchmark_out="$out/run.json" --benchmark_out_format=json >/dev/null 2>"$out/err" ||
    { cat "$out/err" >&2; exit 1; }
  python3 - "$out/run.json" "$1" <<'PY'
import json, sys
for b in json.load(open(sys.argv[1]))["benchmarks"]:
    if b.get("aggregate_name") == "median":
        rate = b.get("items_per_second", 0.0)
        print(f'{sys.argv[2]:8s} {b["run_name"]:55s} {b["real_time"]:10.3f} {b["time_unit"]}  {rate:.4g}/s')
PY
}

echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
for ((r = 1; r <= rounds; ++r)); do
  for side in before after; do
    dir="$before"
    [[ $side == after ]] && dir="$after"
    run "$side" "$dir/bench_step" 'BM_Step/n:(10000|100000|1000000)/|BM_(Metrics|StepWithMetrics)/n:1000000/'
    run "$side" "$dir/bench_neighbors" \
      'BM_NeighborsWithBuild/n:1000000/|BM_NeighborsQueryOnly(Avx2)?/n:1000000/threads:1'
    run "$side" "$dir/bench_control" 'BM_ControlFused30/n:1000000/'
    run "$side" "$dir/bench_navigation" 'BM_Navigation/n:1000000/'
  done
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
