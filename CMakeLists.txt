cmake_minimum_required(VERSION 3.25)
project(shoal VERSION 0.1.0 LANGUAGES CXX)

# Layout: docs/architecture.md. Tests and benchmarks may use any layer.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SHOAL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SHOAL_BUILD_BENCH "Build the Google Benchmark suites" ON)
option(SHOAL_BUILD_RENDER "Build the EGL renderer, video and plots" ON)
option(SHOAL_WITH_MPI "Use MPI (Open MPI) for shoal sweep when it is installed" ON)
# The GPU compute layer (gpu/): OpenGL 4.3 compute shaders in fp64 through EGL. On by default where
# the EGL and desktop GL headers and libraries are found (Debian: libegl-dev, libopengl-dev, libgl-dev).
find_path(SHOAL_GLCOREARB_INCLUDE_DIR GL/glcorearb.h)
find_path(SHOAL_EGL_INCLUDE_DIR EGL/egl.h)
find_library(SHOAL_OPENGL_LIBRARY NAMES OpenGL)
find_library(SHOAL_EGL_LIBRARY NAMES EGL)
if(SHOAL_GLCOREARB_INCLUDE_DIR AND SHOAL_EGL_INCLUDE_DIR AND SHOAL_OPENGL_LIBRARY AND SHOAL_EGL_LIBRARY)
  set(SHOAL_GPU_DEFAULT ON)
else()
  set(SHOAL_GPU_DEFAULT OFF)
endif()
option(SHOAL_BUILD_GPU "Build the GPU compute layer (EGL + OpenGL 4.3 fp64 compute shaders)" ${SHOAL_GPU_DEFAULT})
option(SHOAL_NATIVE "Compile for the host CPU (-march=native)" OFF)

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

# Determinism by construction: no fused multiply-add contraction, no fast-math: the same bits on every
# thread count and machine (docs/robustness.md, "Pinned determinism").
add_library(shoal_options INTERFACE)
target_compile_options(shoal_options INTERFACE
  -ffp-contract=off -fno-fast-math -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(SHOAL_NATIVE)
  target_compile_options(shoal_options INTERFACE -march=native)
endif()

# The git revision goes into run.json.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
  OUTPUT_VARIABLE SHOAL_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT SHOAL_GIT_REVISION)
  set(SHOAL_GIT_REVISION "unknown")
endif()
configure_file(cmake/version.hpp.in ${CMAKE_BINARY_DIR}/generated/shoal/version.hpp @ONLY)

# The layers, bottom up; each folder is one library whose headers only the layers above it see
# (cmake/layers.cmake, docs/architecture.md).
include(cmake/layers.cmake)
add_subdirectory(core)     # files you can trust, SHA-256, locks: nothing about agents
add_subdirectory(kernels)  # pure data-parallel functions over SoA views
add_subdirectory(scene)    # scenes and their schema
add_subdirectory(sim)      # the state, the seam, the CPU backend, the step, the metrics
add_subdirectory(io)       # trajectories, their reader, the output thread, checkpoints
add_subdirectory(run)      # one run: the loop, its outputs, its folder and run.json
add_subdirectory(mpi)      # only with MPI: one run over ranks
if(SHOAL_BUILD_GPU)
  add_subdirectory(gpu)    # the EGL/GL 4.3 context and the GPU backend
endif()
if(SHOAL_BUILD_RENDER)
  add_subdirectory(render) # drawing, readback, video, plots
endif()
add_subdirectory(sweep)    # ensembles of runs
add_subdirectory(app)      # build/bin/shoal

if(SHOAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SHOAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
