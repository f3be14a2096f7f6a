#!/usr/bin/env bash
# The GPU device check (docs/gpu.md): on a machine with a GPU, first the facts (the EGL vendor
# files, `shoal devices --json` with the fp64 probe's verdict), then the GPU test binaries, then
# bench_gpu at 1e6 and 1e7 agents; every stage time-boxed, so the whole run ends inside 8 minutes
# and leaves its log and JSON behind even when a stage fails or hangs.
#
#   bash scripts/device-check.sh pack [BUILD_DIR] [PACK_DIR]   # here: binaries, libraries, GL loaders
#   bash scripts/device-check.sh run  [PACK_DIR]  [OUT_DIR]    # there: the checks (no Debian needed)
#
# pack writes PACK_DIR (default .device/ in the source tree: ignored by git but not under build/,
# so it can travel as a carried folder, e.g. the device tool's `carry: [".device"]`): the test and
# benchmark binaries, the shoal CLI, the scenes and files the tests read, every shared library they
# load but the C runtime and the GPU vendor's driver, and the .debs of glvnd's GL/EGL loaders
# (apt-get download; unpacked at run time into the pack, never into /). It stays under 64 MiB.
# run sets LD_LIBRARY_PATH to the pack's libraries (then the loaders', then NVIDIA's folders where
# present) and __EGL_VENDOR_LIBRARY_FILENAMES to NVIDIA's EGL vendor file where one is found, and
# writes into OUT_DIR (default $OUT, else ./device-check-out) at most eight files: check.log,
# devices.json, summary.json (each stage's exit code and seconds), the three tests' JUnit XML and
# bench_gpu_1e6.json / bench_gpu_1e7.json.
set -uo pipefail
mode=${1:-}
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
loader_debs="libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2"

case "$mode" in
  pack)
    set -e
    build=${2:-$root/build}
    pack=${3:-$root/.device}
    case "$(cd "$(dirname "$pack")" 2>/dev/null && pwd)/$(basename "$pack")" in
      "$root"/build|"$root"/build/*) echo "device-check: the pack must not live under build/ (it would not travel)" >&2; exit 1 ;;
    esac
    rm -rf "$pack"
    mkdir -p "$pack/bin" "$pack/lib" "$pack/scenes" "$pack/debs"
    for b in test_gpu_kernels test_gpu_backend test_gpu_limits bench_gpu shoal; do
      [ -x "$build/bin/$b" ] || { echo "device-check: $build/bin/$b missing (build it first)" >&2; exit 1; }
      cp "$build/bin/$b" "$pack/bin/"
      strip --strip-debug "$pack/bin/$b" 2>/dev/null || true
    done
    cp -r "$root/scenes/." "$pack/scenes/"
    # The test that the shaders embed kernels/agent_math.hpp as it is reads the header; the frame
    # test's overlay needs its font (no Debian fonts there).
    mkdir -p "$pack/kernels" "$pack/fonts" "$pack/tests"
    cp "$root/kernels/agent_math.hpp" "$pack/kernels/"
    cp "$root/tests/pinned_hashes.txt" "$pack/tests/"  # the GPU's pinned hashes
    font=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
    [ -f "$font" ] && cp "$font" "$pack/fonts/"
    # Every library ldd resolves, but the C runtime (always on the target) and the vendor's GL.
    for b in "$pack"/bin/*; do
      ldd "$b" | awk '/=> \// {print $3}'
    done | sort -u | while read -r lib; do
      case "$(basename "$lib")" in
        libc.so*|libm.so*|libpthread.so*|libdl.so*|librt.so*|libresolv.so*|ld-linux*|libGLX*|libGL.so*|libEGL_mesa*|libGLX_mesa*) ;;
        *) cp -L "$lib" "$pack/lib/" && strip --strip-unneeded "$pack/lib/$(basename "$lib")" 2>/dev/null || true ;;
      esac
    done
    # glvnd's loaders as Debian packages (the device machine may have none): fetched for amd64.
    lists=$(mktemp -d)
    o="-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=$lists"
    mkdir -p "$lists/partial"
    if apt-get $o update >/dev/null 2>&1 && (cd "$pack/debs" && apt-get $o download $loader_debs >/dev/null 2>&1); then
      :
    else
      echo "device-check: warning: apt-get download of the GL loaders failed; the pack relies on the target's" >&2
    fi
    rm -rf "$lists"
    # The benchmarks find their scenes through the compiled-in source path: record it for run.
    echo "$root" > "$pack/source_dir"
    size=$(du -sm "$pack" | cut -f1)
    echo "device-check: packed $(ls "$pack/bin" | wc -l) binaries, $(ls "$pack/lib" | wc -l) libraries and $(ls "$pack/debs" | wc -l) loader packages into $pack ($size MiB)"
    if [ "$size" -ge 64 ]; then echo "device-check: the pack is $size MiB, over the 64 MiB that can travel" >&2; exit 1; fi
    ;;
  run)
    pack=${2:-$root/.device}
    pack=$(cd "$pack" && pwd) || { echo "device-check: no pack at ${2:-$root/.device} (run pack first)" >&2; exit 1; }
    out=${3:-${OUT:-$PWD/device-check-out}}
    mkdir -p "$out"
    log="$out/check.log"
    summary="$out/summary.json"
    : > "$log"
    stages=()
    status=0
    started=$(date +%s)
    say() { echo "$*" | tee -a "$log"; }
    # stage NAME SECONDS COMMAND...: runs the command with a time box, its output into the log.
    stage() {
      local name=$1 limit=$2 t0 rc
      shift 2
      t0=$(date +%s)
      say "== $name (limit ${limit}s): $*"
      timeout --kill-after=5 "$limit" "$@" >>"$log" 2>&1
      rc=$?
      [ $rc -eq 124 ] && say "== $name: timed out after ${limit}s"
      say "== $name: exit $rc in $(( $(date +%s) - t0 ))s"
      stages+=("{\"stage\": \"$name\", \"exit\": $rc, \"seconds\": $(( $(date +%s) - t0 ))}")
      [ $rc -eq 0 ] || status=1
      return 0
    }
    write_summary() {
      local IFS=,
      printf '{"status": %d, "seconds": %d, "stages": [%s]}\n' "$status" "$(( $(date +%s) - started ))" "${stages[*]}" > "$summary"
    }
    trap write_summary EXIT
    say "device-check: $(date -u +%FT%TZ) on $(hostname)"
    # The GL loaders: unpacked into the pack (never into /), after the pack's own libraries.
    sysroot="$pack/.sysroot"
    if ls "$pack"/debs/*.deb >/dev/null 2>&1 && [ ! -d "$sysroot" ]; then
      mkdir -p "$sysroot"
      for f in "$pack"/debs/*.deb; do
        if command -v dpkg >/dev/null; then dpkg -x "$f" "$sysroot"; else (cd "$sysroot" && ar p "$f" "$(ar t "$f" | grep '^data\.tar')" | tar x --auto-compress 2>/dev/null || ar p "$f" data.tar.xz | tar xJ); fi
      done
    fi
    libs="$pack/lib"
    for d in "$sysroot/usr/lib/x86_64-linux-gnu" /usr/local/nvidia/lib64 /usr/local/nvidia/lib; do
      [ -d "$d" ] && libs="$libs:$d"
    done
    export LD_LIBRARY_PATH="$libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    # glvnd finds a vendor's EGL through its JSON file; NVIDIA's may be outside glvnd's default folders.
    say "EGL vendor files:"
    vendor_files=$(ls /usr/local/nvidia/share/glvnd/egl_vendor.d/*.json /usr/share/glvnd/egl_vendor.d/*.json \
      /etc/glvnd/egl_vendor.d/*.json 2>/dev/null)
    for f in $vendor_files; do say "  $f: $(tr -d '\n' < "$f" | tr -s ' ')"; done
    [ -z "$vendor_files" ] && say "  (none found)"
    for f in $vendor_files; do
      case "$f" in *nvidia*) export __EGL_VENDOR_LIBRARY_FILENAMES="$f"; say "__EGL_VENDOR_LIBRARY_FILENAMES=$f"; break ;; esac
    done
    command -v nvidia-smi >/dev/null && stage nvidia-smi 10 nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv
    export SHOAL_REQUIRE_GPU=1
    # The tests read the scenes and run the CLI from the pack; the benchmarks' scenes path is
    # compiled in, so where the source tree is absent it is made a link to the pack.
    export SHOAL_SOURCE_DIR="$pack" SHOAL_BINARY="$pack/bin/shoal" SHOAL_FP64_PROBE_CACHE="$pack/.cache"
    [ -f "$pack/fonts/DejaVuSans.ttf" ] && export SHOAL_FONT="$pack/fonts/DejaVuSans.ttf"
    src=$(cat "$pack/source_dir")
    if [ ! -d "$src/scenes" ]; then mkdir -p "$(dirname "$src")" && ln -sfn "$pack" "$src"; fi
    # The facts first (the fp64 probe's verdict included), so they arrive even if a test hangs.
    t0=$(date +%s)
    timeout --kill-after=5 25 "$pack/bin/shoal" devices --json > "$out/devices.json" 2>>"$log"
    rc=$?
    stages+=("{\"stage\": \"devices\", \"exit\": $rc, \"seconds\": $(( $(date +%s) - t0 ))}")
    [ $rc -eq 0 ] || status=1
    say "== devices: exit $rc in $(( $(date +%s) - t0 ))s"
    cat "$out/devices.json" >> "$log"
    timeout 20 "$pack/bin/shoal" devices 2>&1 | grep -E '^\[|GL:|fp64 probe|GPU backend' | tee -a "$log"
    write_summary
    # Then the bitwise checks, then the benchmark, one process per size (its JSON is written at
    # the end, so a size cut off by its time box leaves the other's).
    stage test_gpu_limits 30 "$pack/bin/test_gpu_limits" --gtest_output="xml:$out/test_gpu_limits.xml"
    stage test_gpu_kernels 60 "$pack/bin/test_gpu_kernels" --gtest_output="xml:$out/test_gpu_kernels.xml"
    stage test_gpu_backend 150 "$pack/bin/test_gpu_backend" --gtest_output="xml:$out/test_gpu_backend.xml"
    bench() {  # bench NAME SECONDS N
      stage "$1" "$2" env SHOAL_BENCH_MAX_N=10000000 "$pack/bin/bench_gpu" \
        --benchmark_filter="${SHOAL_BENCH_FILTER:-BM_Gpu_}.*/n:$3/" --benchmark_repetitions=3 \
        --benchmark_report_aggregates_only=true --benchmark_min_time=0.05 \
        --benchmark_out_format=json --benchmark_out="$out/$1.json"
    }
    bench bench_gpu_1e6 45 1000000
    bench bench_gpu_1e7 90 10000000
    say "device-check: status $status after $(( $(date +%s) - started ))s"
    exit $status
    ;;
  *)
    echo "usage: bash scripts/device-check.sh pack [BUILD_DIR] [PACK_DIR] | run [PACK_DIR] [OUT_DIR]" >&2
    exit 2
    ;;
esac
