#!/usr/bin/env bash
# Performance gate: instruction counts (valgrind --tool=callgrind) of the fixed single-threaded
# workload bench/perf_workload.cpp, one per kernel family and one for the full step, compared
# with the committed baseline bench/perf_baseline.json. Instruction counts do not depend on the
# machine's load, so the gate does not flake on shared CI runners; they do depend on the
# compiler and flags (the baseline is for Debian 12's GCC 12, Release).
#
#   bash scripts/perf-gate.sh [--bin PATH] [--update] [--limit PCT]
#
# Fails (exit 1) when a family costs more than +LIMIT% (default 5) over its baseline, with one
# line per family naming both counts. --update rewrites the baseline from this build: the one
# command to run, and commit, when a slowdown is deliberate (or a speed-up should be locked in).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$root/build/bin/perf_workload"
baseline="$root/bench/perf_baseline.json"
update=0
limit=5
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --update) update=1; shift ;;
    --limit) limit="$2"; shift 2 ;;
    --baseline) baseline="$2"; shift 2 ;;
    *) echo "perf-gate: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ -x "$bin" ]] || { echo "perf-gate: no workload binary at $bin (build target perf_workload)" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "perf-gate: valgrind not found" >&2; exit 2; }

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
OMP_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" \
  --toggle-collect='shoal_gate_*' --separate-threads=no "$bin" >"$work/log" 2>&1 ||
  { cat "$work/log" >&2; echo "perf-gate: workload failed" >&2; exit 2; }
# Inclusive Ir of every shoal_gate_<family> function (collection is on only inside them).
callgrind_annotate --inclusive=yes --threshold=100 "$work/cg.out" 2>/dev/null |
  sed -n 's/^ *\([0-9,]*\) ([^)]*) .*[^a-z_]shoal_gate_\([a-z]*\)[^a-z_]*.*$/\2 \1/p; s/^ *\([0-9,]*\) .*[^a-z_]shoal_gate_\([a-z]*\)$/\2 \1/p' |
  tr -d ',' | sort -u -k1,1 >"$work/counts"
families="grid neighbors diffusion navigation control integrate step metrics"
for f in $families; do
  grep -q "^$f " "$work/counts" || { echo "perf-gate: no count for $f in the callgrind output" >&2; cat "$work/counts" >&2; exit 2; }
done

if [[ $update -eq 1 ]]; then
  {
    echo "{"
    echo "  \"what\": \"callgrind Ir of bench/perf_workload.cpp per kernel family (fleet_10k, 1 thread); update: bash scripts/perf-gate.sh --update\","
    echo "  \"counts\": {"
    first=1
    for f in $families; do
      c="$(awk -v f="$f" '$1 == f {print $2}' "$work/counts")"
      [[ $first -eq 1 ]] || echo ","
      printf '    "%s": %s' "$f" "$c"
      first=0
    done
    echo ""
    echo "  }"
    echo "}"
  } >"$baseline.tmp"
  mv "$baseline.tmp" "$baseline"
  echo "perf-gate: baseline written to $baseline"
  cat "$baseline"
  exit 0
fi

[[ -f "$baseline" ]] || { echo "perf-gate: no baseline $baseline (run with --update)" >&2; exit 2; }
failed=0
for f in $families; do
  now="$(awk -v f="$f" '$1 == f {print $2}' "$work/counts")"
  base="$(sed -n "s/^ *\"$f\": *\([0-9]*\).*/\1/p" "$baseline")"
  [[ -n "$base" ]] || { echo "perf-gate: $f missing from $baseline" >&2; exit 2; }
  verdict="$(awk -v n="$now" -v b="$base" -v l="$limit" 'BEGIN {
    d = 100.0 * (n - b) / b; printf "%+.2f%% %s", d, (d > l ? "FAIL" : "ok") }')"
  printf 'perf-gate: %-10s baseline %14s  now %14s  %s\n' "$f" "$base" "$now" "$verdict"
  if [[ "$verdict" == *FAIL ]]; then
    echo "perf gate FAILED: kernel '$f' costs $now instructions against the baseline $base (${verdict% FAIL}, limit +$limit%)"
    failed=1
  fi
done
[[ $failed -eq 0 ]] && echo "perf-gate: passed (limit +$limit% per family)"
exit $failed
