#!/usr/bin/env bash
# Re-makes fuzz/checkpoint_corpus/*.ckp: real checkpoints of three scenes, each stopped by SIGINT
# half a second in. Run after any change to the checkpoint format or the scene schema (a
# checkpoint records the resolved parameters; RobustInput.CheckpointFuzzSeedsAreAccepted fails
# on stale seeds). Needs build/bin/shoal.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for pair in forage:thesis/forage_49 predator_q1:thesis/predator_q1_49 single_q1:thesis/single_q1; do
  name=${pair%%:*} scene=scenes/${pair#*:}.toml
  timeout -s INT 0.5 build/bin/shoal run "$scene" --out "$tmp/$name" --quiet --no-plots --threads 1 \
    --set scene.duration=300000 --set output.agents=false || true
  [ -f "$tmp/$name/checkpoint.bin" ] || { echo "regen-checkpoint-corpus: $scene left no checkpoint" >&2; exit 1; }
  cp "$tmp/$name/checkpoint.bin" "fuzz/checkpoint_corpus/$name.ckp"
done
echo "fuzz/checkpoint_corpus: 3 checkpoints re-made"
