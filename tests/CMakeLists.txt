find_package(GTest REQUIRED)
include(GoogleTest)

# shoal_add_test(NAME SOURCES a.cpp ... LABELS unit|validation|render [LIBS ...])
function(shoal_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LABELS;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE shoal_sim GTest::gtest_main shoal_options ${T_LIBS})
  target_compile_definitions(${name} PRIVATE SHOAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SHOAL_BINARY="$<TARGET_FILE:shoal>")
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

include(${CMAKE_CURRENT_SOURCE_DIR}/core.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/neighbors.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/fleet.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/robust.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/perf.cmake OPTIONAL)
