# The GPU compute kernels beside their CPU kernels (bench_gpu.cpp).
if(TARGET shoal_gpu)
  shoal_add_bench(bench_gpu SOURCES bench_gpu.cpp LIBS shoal_gpu)
  if(TARGET shoal_render)  # BM_Cpu_Frame / BM_Gpu_Frame: frames drawn in the backend's context
    target_link_libraries(bench_gpu PRIVATE shoal_render)
    target_compile_definitions(bench_gpu PRIVATE SHOAL_BENCH_FRAMES=1)
  endif()
endif()
