# Scaling benchmarks, one per kernel family plus the full step and the peers (docs/performance.md).
# Run them all: bash scripts/bench.sh (JSON into bench/results/).
shoal_add_bench(bench_grid SOURCES bench_grid.cpp)
shoal_add_bench(bench_neighbors SOURCES bench_neighbors.cpp)
shoal_add_bench(bench_diffusion SOURCES bench_diffusion.cpp)
shoal_add_bench(bench_navigation SOURCES bench_navigation.cpp)
shoal_add_bench(bench_control SOURCES bench_control.cpp)
shoal_add_bench(bench_integrate SOURCES bench_integrate.cpp)
shoal_add_bench(bench_step SOURCES bench_step.cpp)
shoal_add_bench(bench_peers SOURCES bench_peers.cpp)
# Resident memory per agent (VmHWM) of a run at N agents: perf_memory N [steps].
add_executable(perf_memory perf_memory.cpp)
target_link_libraries(perf_memory PRIVATE shoal_run shoal_options)
target_compile_definitions(perf_memory PRIVATE SHOAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Fixed single-threaded workload per kernel family, run under callgrind by scripts/perf-gate.sh.
# Built with -g so that callgrind names the gate functions; -O as the release build.
add_executable(perf_workload perf_workload.cpp)
target_link_libraries(perf_workload PRIVATE shoal_run shoal_options)
target_compile_definitions(perf_workload PRIVATE SHOAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
shoal_add_bench(bench_soft_fp64 SOURCES bench_soft_fp64.cpp)  # kernels/soft_fp64.hpp against / and sqrt
