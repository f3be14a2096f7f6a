# GPU compute kernels against their CPU kernels, bitwise, and the GPU backend against the CPU
# backend (label unit). Without a usable GL 4.3 fp64 context the tests skip with the reason;
# SHOAL_REQUIRE_GPU=1 turns a skip into a failure (scripts/test.sh sets it).
if(TARGET shoal_gpu)
  shoal_add_test(test_gpu_kernels SOURCES test_gpu_kernels.cpp LABELS unit LIBS shoal_gpu)
  # The shader sources as text (no context): one copy of each shared function and constant.
  shoal_add_test(test_gpu_shader_sources SOURCES test_gpu_shader_sources.cpp LABELS unit LIBS shoal_gpu)
  shoal_add_test(test_gpu_backend SOURCES test_gpu_backend.cpp LABELS unit LIBS shoal_gpu nlohmann_json::nlohmann_json)
  add_dependencies(test_gpu_backend shoal)
  if(TARGET shoal_render)  # the density field's sums on the device against render's splat_sums
    target_link_libraries(test_gpu_backend PRIVATE shoal_render)
    target_compile_definitions(test_gpu_backend PRIVATE SHOAL_TEST_RENDER=1)
  endif()
endif()
# The fp64 probe, the limits preflight and `shoal devices` (tests/test_gpu_limits.cpp).
if(TARGET shoal_gpu)
  shoal_add_test(test_gpu_limits SOURCES test_gpu_limits.cpp LABELS unit LIBS shoal_gpu nlohmann_json::nlohmann_json)
  add_dependencies(test_gpu_limits shoal)
endif()
