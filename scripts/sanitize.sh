#!/usr/bin/env bash
# Sanitizer and fuzzing builds (docs/robustness.md). Each mode builds into its own folder.
#   bash scripts/sanitize.sh asan          # unit tests under AddressSanitizer + UBSan (GCC, preset asan)
#   bash scripts/sanitize.sh tsan          # clang-14 ThreadSanitizer + libomp + Archer: determinism test, fleet run
#   bash scripts/sanitize.sh fuzz [SECS]   # clang-14 libFuzzer: scene loader, checkpoint reader, font loader, SECS s (60)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
mode=${1:-}

case "$mode" in
  asan)
    cmake --preset asan >/dev/null
    cmake --build build-asan -j"$jobs" --target test_sim_scene test_sim_tracking test_kernels_control \
      test_kernels_integrate test_kernels_chained_form test_robust_checkpoint test_robust_hashes fuzz_replay \
      fuzz_checkpoint_replay fuzz_font_replay
    # The unit tests that run in-process (the CLI tests run the release binary and would not check it).
    export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
    for t in test_sim_scene test_sim_tracking test_kernels_control test_kernels_integrate test_kernels_chained_form \
             test_robust_checkpoint test_robust_hashes; do
      build-asan/bin/$t --gtest_brief=1
    done
    build-asan/bin/fuzz_replay fuzz/corpus fuzz/regressions tests/corpus scenes
    build-asan/bin/fuzz_checkpoint_replay fuzz/checkpoint_corpus
    build-asan/bin/fuzz_font_replay fuzz/font_corpus /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
    echo "sanitize asan: clean"
    ;;
  tsan)
    archer=/usr/lib/llvm-14/lib/libarcher.so
    [ -f "$archer" ] || { echo "sanitize tsan: $archer missing (apt-get install libomp-14-dev)" >&2; exit 1; }
    # GCC's TSan does not understand libgomp's synchronisation and reports false races: build with
    # clang and libomp, and let Archer (an OMPT tool) tell TSan about OpenMP's barriers and tasks.
    cmake --preset tsan >/dev/null
    cmake --build build-tsan -j"$jobs" --target test_robust_hashes test_sim_output_worker shoal
    export OMP_TOOL_LIBRARIES=$archer TSAN_OPTIONS="halt_on_error=1 ignore_noninstrumented_modules=1"
    export ARCHER_OPTIONS="verbose=1"
    build-tsan/bin/test_robust_hashes --gtest_brief=1
    build-tsan/bin/test_sim_output_worker --gtest_brief=1  # the output thread
    out=$(mktemp -d)
    # Rows every substep through the output thread, as agents.csv and as agents.h5 (whose chunks
    # the thread deflates on its own OpenMP team), beside the stepping team.
    for format in csv hdf5; do
      OMP_NUM_THREADS=4 build-tsan/bin/shoal run scenes/thesis/predator_q1_49.toml --out "$out/run-$format" --quiet \
        --no-plots --force --set scene.duration=6 --set fleet.count=400 --set output.format=$format
    done
    rm -rf "$out"
    echo "sanitize tsan: clean"
    ;;
  fuzz)
    secs=${2:-60}
    cmake --preset fuzz >/dev/null
    cmake --build build-fuzz -j"$jobs" --target fuzz_scene fuzz_checkpoint fuzz_font
    # Three targets share the session: the scene parser half of it, the checkpoint reader and the
    # font loader a quarter each. New inputs go to scratch corpora; the seeds (real scenes,
    # malformed scenes, checkpoints, fonts, regressions) stay read-only. A crash is written to
    # build-fuzz/<target>-crash-*: add it to fuzz/regressions/ (scene), fuzz/checkpoint_corpus/ or
    # fuzz/font_corpus/.
    scene_secs=$(( secs / 2 > 1 ? secs / 2 : 1 ))
    other_secs=$(( secs / 4 > 1 ? secs / 4 : 1 ))
    : > build-fuzz/last-session.log
    session() {  # target seconds max_len corpora...
      local target=$1 t=$2 len=$3
      shift 3
      mkdir -p "build-fuzz/corpus-$target"
      build-fuzz/bin/"$target" -max_total_time="$t" -timeout=10 -rss_limit_mb=2048 -max_len="$len" \
        -print_final_stats=1 -artifact_prefix="build-fuzz/$target-" "$@" 2>&1 | \
        tee -a build-fuzz/last-session.log | \
        grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|stat::peak_rss|==[0-9]+==ERROR|SUMMARY)" || true
    }
    session fuzz_scene "$scene_secs" 8192 -dict=fuzz/toml.dict build-fuzz/corpus-fuzz_scene \
      fuzz/corpus fuzz/regressions tests/corpus
    session fuzz_checkpoint "$other_secs" 65536 build-fuzz/corpus-fuzz_checkpoint fuzz/checkpoint_corpus
    # The font seeds: the repository's (empty, text, truncated) and the system's DejaVu Sans.
    mkdir -p build-fuzz/corpus-fuzz_font
    [ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] && \
      cp -n /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf build-fuzz/corpus-fuzz_font/ 2>/dev/null || true
    session fuzz_font "$other_secs" 1048576 build-fuzz/corpus-fuzz_font fuzz/font_corpus
    if grep -q "ERROR\|deadly signal\|SUMMARY: " build-fuzz/last-session.log; then
      echo "sanitize fuzz: the fuzzer found a crash (build-fuzz/last-session.log)" >&2
      exit 1
    fi
    echo "sanitize fuzz: $secs s over fuzz_scene, fuzz_checkpoint and fuzz_font, no crash"
    ;;
  *)
    echo "usage: bash scripts/sanitize.sh asan|tsan|fuzz [seconds]" >&2
    exit 2
    ;;
esac
