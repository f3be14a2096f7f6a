# Renderer: EGL frames, video, plots. Label `render`; runs headless on llvmpipe in CI.
if(TARGET shoal_render)
  shoal_add_test(test_render_frame SOURCES test_render_frame.cpp LABELS render LIBS shoal_render)
endif()
if(TARGET shoal_render)
  shoal_add_test(test_render_video SOURCES test_render_video.cpp LABELS render LIBS shoal_render)
endif()
