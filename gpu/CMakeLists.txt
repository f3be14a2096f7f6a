# The GPU compute layer: an EGL desktop-GL 4.3 core context, compute shaders in double precision
# (gpu/shaders/*.comp, shared code in *.glsl), device buffers and one driver per kernel family.
# The shaders are embedded in the library at build time, so a binary needs no source tree.
set(SHOAL_GPU_SHADERS
  shaders/common.glsl
  shaders/random.glsl
  shaders/zoh_substeps.comp
  shaders/adapt.comp
  shaders/combine.comp
  shaders/group_adapt.comp
  shaders/grid.glsl
  shaders/grid_window.glsl
  shaders/grid_histogram.comp
  shaders/grid_scan.comp
  shaders/grid_scatter.comp
  shaders/grid_order.comp
  shaders/knn.comp
  shaders/nearest.comp
  shaders/frame_instances.comp
  shaders/fleet_summary.comp
  shaders/metrics.comp
  shaders/density_splat.comp
  shaders/navigation.comp
  shaders/active.comp
  shaders/predator_velocity.comp
  shaders/captures.comp
  shaders/first_non_finite.comp
  shaders/first_flag.comp
  shaders/fp64_probe.comp
)
list(TRANSFORM SHOAL_GPU_SHADERS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE SHOAL_GPU_SHADER_PATHS)
# C++ headers in the common subset of C++ and GLSL, included by the shaders as they are.
list(APPEND SHOAL_GPU_SHADER_PATHS ${PROJECT_SOURCE_DIR}/kernels/agent_math.hpp
     ${PROJECT_SOURCE_DIR}/kernels/navigation_agent.hpp ${PROJECT_SOURCE_DIR}/kernels/fleet_summary.hpp
     ${PROJECT_SOURCE_DIR}/kernels/metrics_agent.hpp ${PROJECT_SOURCE_DIR}/kernels/density_splat.hpp
     ${PROJECT_SOURCE_DIR}/kernels/zoh_agent.hpp ${PROJECT_SOURCE_DIR}/kernels/capture_agent.hpp
     ${PROJECT_SOURCE_DIR}/kernels/soft_fp64.hpp)
set(SHOAL_GPU_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/shaders_embedded.cpp)
add_custom_command(
  OUTPUT ${SHOAL_GPU_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SHOAL_GPU_EMBEDDED} -DROOT=${PROJECT_SOURCE_DIR}
          "-DFILES=${SHOAL_GPU_SHADER_PATHS}" -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${SHOAL_GPU_SHADER_PATHS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding the GPU compute shaders"
  VERBATIM)

add_library(shoal_gpu STATIC
  buffer.cpp
  devices.cpp
  diffusion.cpp
  fp64_probe.cpp
  gl_context.cpp
  limits.cpp
  gpu_backend.cpp
  preflight.cpp
  grid.cpp
  navigation.cpp
  shader.cpp
  zoh_substeps.cpp
  ${SHOAL_GPU_EMBEDDED}
)
shoal_include_root(shoal_gpu gpu)
target_include_directories(shoal_gpu SYSTEM PRIVATE ${SHOAL_GLCOREARB_INCLUDE_DIR} ${SHOAL_EGL_INCLUDE_DIR})
# libOpenGL (glvnd) exports the GL 4.5 core entry points; libEGL makes the context. No GLX, no X11.
target_link_libraries(shoal_gpu PUBLIC shoal_sim PRIVATE ${SHOAL_EGL_LIBRARY} ${SHOAL_OPENGL_LIBRARY} nlohmann_json::nlohmann_json shoal_options)
