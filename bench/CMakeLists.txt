find_package(benchmark REQUIRED)

# shoal_add_bench(NAME SOURCES a.cpp ... [LIBS ...])
function(shoal_add_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE shoal_run benchmark::benchmark shoal_options ${B_LIBS})
  target_compile_definitions(${name} PRIVATE SHOAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

include(${CMAKE_CURRENT_SOURCE_DIR}/kernels.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/gpu.cmake)
