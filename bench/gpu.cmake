# The GPU compute kernels beside their CPU kernels (bench_gpu.cpp).
if(TARGET shoal_gpu)
  shoal_add_bench(bench_gpu SOURCES bench_gpu.cpp LIBS shoal_gpu)
endif()
