# Renderer throughput at 1920x1080 (frames/s as items_per_second).
if(TARGET shoal_render)
  shoal_add_bench(bench_render SOURCES bench_render.cpp LIBS shoal_render)
endif()
