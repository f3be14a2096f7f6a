#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the thesis scene predator_q1_49 to a
# video, plots and metrics in one folder (runs/predator_q1_49 unless given another).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/predator_q1_49}"
bash scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build build -j"$(nproc)" --target shoal
build/bin/shoal run scenes/thesis/predator_q1_49.toml --out "$out" --force --video "$out/video.mp4"
echo "main job: video, plots, metrics.csv, agents.csv and run.json are in $out/"
