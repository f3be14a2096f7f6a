# Pure data-parallel functions over SoA views: no allocation, no I/O, no globals, no exceptions.
add_library(shoal_kernels STATIC
  chained_form.cpp
  control.cpp
  diffusion.cpp
  grid.cpp
  integrate.cpp
  navigation.cpp
  neighbors.cpp
  neighbors_reference.cpp
  zoh_lanes.cpp
)
shoal_include_root(shoal_kernels kernels)
target_link_libraries(shoal_kernels PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen shoal_options)
# GCC's scheduler before register allocation (see zoh_lanes.cpp below); clang, which builds the
# fuzzers and the TSan check, schedules on its own and has no such flags.
set(shoal_schedule "$<$<CXX_COMPILER_ID:GNU>:-fschedule-insns>;$<$<CXX_COMPILER_ID:GNU>:-fsched-pressure>")
# std::sqrt without errno (the results are the same IEEE square roots), so the ATC adapt lane loop
# vectorises; scheduled as zoh_lanes.cpp is (below).
set_source_files_properties(diffusion.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;${shoal_schedule}")
# The control substeps' lane loop (about 200 instructions a vector of 8 lanes, four vectors a
# block) runs latency-bound in the order GCC emits it: x86 GCC skips the pre-register-allocation
# scheduler by default, and the out-of-order window cannot reach the next vector's independent
# chain. Scheduling interleaves them: 2.89e8 -> 3.2e8 agent-substeps/s a thread (bench_control),
# the same bits (the order of independent operations only). The ATC adapt's lane loop (diffusion.cpp,
# above) gains the same way, 8.2 -> 7.4 ms at 10^6. It slows the kNN query (bench_neighbors 98 ->
# 115 ms at 10^6) and leaves navigation as it was, so it is set for these files alone (integrate.cpp,
# where the lane loop was until it moved to zoh_lanes.cpp, keeps it for its RK4 loop as it was).
set_source_files_properties(integrate.cpp zoh_lanes.cpp PROPERTIES COMPILE_OPTIONS "${shoal_schedule}")
