#!/usr/bin/env bash
# From bench/results/bench_*.json: bench/results/throughput.png (agent-steps per second of the
# full step against N, log-log, 1 and 2 threads, with the neighbour query and its peers), and
# bench/results/summary.md (the medians as a table). Needs python3 and gnuplot.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
res="$root/bench/results"
python3 - "$res" <<'PY'
import json, sys, glob, os, collections
res = sys.argv[1]
rows = collections.defaultdict(dict)  # name -> {(n, t): items/s}
for f in sorted(glob.glob(os.path.join(res, "bench_*.json"))):
    for b in json.load(open(f))["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        parts = b["run_name"].split("/")
        kv = dict(p.split(":") for p in parts[1:] if ":" in p)
        n, t = int(kv.get("n", 0)), int(kv.get("threads", 1))
        v = b.get("bytes_per_second") if parts[0] == "BM_PeerTriad" else b.get("items_per_second")
        rows[parts[0]][(n, t)] = (v, b["real_time"], b["time_unit"])
series = ["BM_Step", "BM_StepWithMetrics", "BM_NeighborsWithBuild", "BM_PeerNanoflannNeighbors",
          "BM_PeerBruteForceNeighbors"]
with open(os.path.join(res, "throughput.dat"), "w") as d:
    for s in series:
        for t in (1, 2):
            d.write(f"# {s} threads={t}\n")
            for (n, tt), (v, _, _) in sorted(rows[s].items()):
                if tt == t:
                    d.write(f"{n} {v}\n")
            d.write("\n\n")
with open(os.path.join(res, "summary.md"), "w") as m:
    sizes = [49, 1000, 10000, 100000, 1000000]
    m.write("| benchmark (median items/s) | threads | " + " | ".join(f"N={n:,}" for n in sizes) + " |\n")
    m.write("|---|---|" + "---|" * len(sizes) + "\n")
    for s in sorted(rows):
        if s == "BM_PeerTriad":
            continue
        for t in (1, 2):
            cells = [f"{rows[s][(n, t)][0]:.3g}" if (n, t) in rows[s] else "" for n in sizes]
            m.write(f"| {s} | {t} | " + " | ".join(cells) + " |\n")
    for t in (1, 2):
        if (16777216, t) in rows["BM_PeerTriad"]:
            m.write(f"\nTriad, {t} thread(s): {rows['BM_PeerTriad'][(16777216, t)][0] / 1e9:.2f} GB/s\n")
PY
gnuplot <<GP
set terminal pngcairo size 1100,700 font ",11"
set output "$res/throughput.png"
set logscale xy
set yrange [1e3:3e7]
set grid
set key outside right
set xlabel "agents N"
set ylabel "items per second (agent-steps/s for the step, agents/s for queries)"
set title "shoal throughput against N (median of 3; shared 2-core machine)"
f = "$res/throughput.dat"
plot f index 0 w lp lw 2 pt 7 title "full step, 1 thread", \
     f index 1 w lp lw 2 pt 5 title "full step, 2 threads", \
     f index 2 w lp dt 2 pt 7 title "step + metrics, 1 thread", \
     f index 3 w lp dt 2 pt 5 title "step + metrics, 2 threads", \
     f index 4 w lp pt 6 title "neighbours + grid, 1 thread", \
     f index 5 w lp pt 4 title "neighbours + grid, 2 threads", \
     f index 6 w lp pt 8 title "nanoflann peer, 1 thread", \
     f index 7 w lp pt 10 title "nanoflann peer, 2 threads", \
     f index 8 w lp pt 12 title "brute force O(N^2), 1 thread", \
     f index 9 w lp pt 14 title "brute force O(N^2), 2 threads", \
     1e7 w l lc rgb "red" dt 3 title "target 1e7 agent-steps/s"
GP
echo "bench-plot: $res/throughput.png, $res/summary.md"
