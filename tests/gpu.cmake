# GPU compute kernels against their CPU kernels, bitwise (label unit). Without a usable GL 4.3
# fp64 context the tests skip with the reason; SHOAL_REQUIRE_GPU=1 turns a skip into a failure.
if(TARGET shoal_gpu)
  shoal_add_test(test_gpu_kernels SOURCES test_gpu_kernels.cpp LABELS unit LIBS shoal_gpu)
endif()
