# Fast kernels against their references (unit), and the performance gate (label perf): callgrind
# instruction counts of bench/perf_workload.cpp against bench/perf_baseline.json, and a test that
# a deliberate slowdown injected into one family (SHOAL_PERF_INJECT) fails the gate naming it.
shoal_add_test(test_perf_kernels SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_perf_kernels.cpp LABELS unit)
find_program(SHOAL_VALGRIND valgrind)
if(SHOAL_BUILD_BENCH AND SHOAL_VALGRIND)
  set(_gate bash ${PROJECT_SOURCE_DIR}/scripts/perf-gate.sh --bin $<TARGET_FILE:perf_workload>)
  add_test(NAME perf_gate COMMAND ${_gate})
  set_tests_properties(perf_gate PROPERTIES LABELS perf TIMEOUT 300)
  add_test(NAME perf_gate_catches_injected_slowdown COMMAND ${_gate})
  set_tests_properties(perf_gate_catches_injected_slowdown PROPERTIES LABELS perf TIMEOUT 300
    ENVIRONMENT SHOAL_PERF_INJECT=navigation
    PASS_REGULAR_EXPRESSION "perf gate FAILED: kernel 'navigation' costs [0-9]+ instructions against the baseline [0-9]+")
endif()
