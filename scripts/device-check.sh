#!/usr/bin/env bash
# The GPU device check (docs/gpu.md): on a machine with a GPU, run the bitwise comparisons of the
# GPU kernels and the GPU backend against the CPU, then the GPU benchmark sweep, writing a log and
# the JSON into one folder, in under 5 minutes.
#
#   bash scripts/device-check.sh pack [BUILD_DIR] [PACK_DIR]   # here: binaries + their libraries
#   bash scripts/device-check.sh run  [PACK_DIR]  [OUT_DIR]    # there: the checks (no Debian needed)
#
# pack copies the test and benchmark binaries, the shoal CLI, the scenes the tests read, and every
# shared library they load except the C library and the GPU vendor's driver (glvnd's libEGL,
# libOpenGL and libGLdispatch come along: they find the vendor's EGL through its glvnd JSON file),
# into PACK_DIR (default build/device-check). run sets LD_LIBRARY_PATH to PACK_DIR/lib and runs:
#   test_gpu_kernels and test_gpu_backend with SHOAL_REQUIRE_GPU=1 (JUnit XML), then bench_gpu
#   (JSON; SHOAL_BENCH_FILTER narrows it, e.g. for a smoke run on llvmpipe). OUT_DIR (default $OUT
#   or ./device-check-out) gets check.log, the XML and the JSON.
set -euo pipefail
mode=${1:-}
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

case "$mode" in
  pack)
    build=${2:-$root/build}
    pack=${3:-$build/device-check}
    rm -rf "$pack"
    mkdir -p "$pack/bin" "$pack/lib" "$pack/scenes"
    for b in test_gpu_kernels test_gpu_backend bench_gpu shoal; do
      [ -x "$build/bin/$b" ] || { echo "device-check: $build/bin/$b missing (build it first)" >&2; exit 1; }
      cp "$build/bin/$b" "$pack/bin/"
    done
    cp -r "$root/scenes/." "$pack/scenes/"
    # The test that the shaders embed kernels/agent_math.hpp as it is reads the header; the frame
    # test's overlay needs its font (no Debian fonts there).
    mkdir -p "$pack/kernels" "$pack/fonts"
    cp "$root/kernels/agent_math.hpp" "$pack/kernels/"
    mkdir -p "$pack/tests" && cp "$root/tests/pinned_hashes.txt" "$pack/tests/"  # the GPU's pinned hashes
    font=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
    [ -f "$font" ] && cp "$font" "$pack/fonts/"
    # Every library ldd resolves, but the C runtime (always on the target) and the vendor's GL.
    for b in "$pack"/bin/*; do
      ldd "$b" | awk '/=> \// {print $3}'
    done | sort -u | while read -r lib; do
      case "$(basename "$lib")" in
        libc.so*|libm.so*|libpthread.so*|libdl.so*|librt.so*|libresolv.so*|ld-linux*|libGLX*|libGL.so*) ;;
        *) cp -L "$lib" "$pack/lib/" ;;
      esac
    done
    # The benchmarks find their scenes through the compiled-in source path: record it for run.
    echo "$root" > "$pack/source_dir"
    echo "device-check: packed $(ls "$pack/bin" | wc -l) binaries and $(ls "$pack/lib" | wc -l) libraries into $pack"
    ;;
  run)
    pack=${2:-$root/build/device-check}
    out=${3:-${OUT:-$PWD/device-check-out}}
    mkdir -p "$out"
    export LD_LIBRARY_PATH="$pack/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    export SHOAL_REQUIRE_GPU=1
    # The tests read the scenes and run the CLI from the pack; the benchmarks' scenes path is
    # compiled in, so where the source tree is absent it is made a link to the pack.
    export SHOAL_SOURCE_DIR="$pack" SHOAL_BINARY="$pack/bin/shoal"
    [ -f "$pack/fonts/DejaVuSans.ttf" ] && export SHOAL_FONT="$pack/fonts/DejaVuSans.ttf"
    src=$(cat "$pack/source_dir")
    if [ ! -d "$src/scenes" ]; then mkdir -p "$(dirname "$src")" && ln -sfn "$pack" "$src"; fi
    log="$out/check.log"
    {
      echo "device-check: $(date -u +%FT%TZ) on $(hostname)"
      command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv || true
      status=0
      timeout 60 "$pack/bin/test_gpu_kernels" --gtest_output="xml:$out/test_gpu_kernels.xml" || status=1
      timeout 200 "$pack/bin/test_gpu_backend" --gtest_output="xml:$out/test_gpu_backend.xml" || status=1
      # Every kernel and the whole step (BM_Gpu_Step) from 1e4 to 1e7 agents.
      SHOAL_BENCH_MAX_N=10000000 timeout 120 "$pack/bin/bench_gpu" --benchmark_filter="${SHOAL_BENCH_FILTER:-BM_Gpu_}" --benchmark_repetitions=3 \
        --benchmark_report_aggregates_only=true --benchmark_min_time=0.05 \
        --benchmark_out_format=json --benchmark_out="$out/bench_gpu.json" || status=1
      echo "device-check: status $status"
      exit $status
    } 2>&1 | tee "$log"
    ;;
  *)
    echo "usage: bash scripts/device-check.sh pack [BUILD_DIR] [PACK_DIR] | run [PACK_DIR] [OUT_DIR]" >&2
    exit 2
    ;;
esac
