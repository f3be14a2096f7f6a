find_package(GTest REQUIRED)
include(GoogleTest)

# shoal_add_test(NAME SOURCES a.cpp ... LABELS unit|validation|render [LIBS ...])
function(shoal_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LABELS;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE shoal_run GTest::gtest_main shoal_options ${T_LIBS})
  shoal_include_root(${name} tests)
  target_compile_definitions(${name} PRIVATE SHOAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SHOAL_BINARY="$<TARGET_FILE:shoal>")
  # The fp64 probe caches its verdict: in the build tree, never in the HOME of whoever runs the tests.
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" ENVIRONMENT
    "SHOAL_FP64_PROBE_CACHE=${CMAKE_BINARY_DIR}/fp64-probe-cache" DISCOVERY_TIMEOUT 60)
endfunction()

include(${CMAKE_CURRENT_SOURCE_DIR}/core.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/neighbors.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/fleet.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/robust.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/perf.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/architecture.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/io.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/python.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/sweep.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/gpu.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mpi.cmake)
