# Renderer: drawing, readback, encoding, plots (docs/rendering.md). It draws in shoal's one GL
# context, made by gpu/gl_context.cpp (a desktop GL 4.3 core context, shared with the GPU backend).
# The drawing code keeps the GLES 3 API (its declarations from GLES3/gl3.h) and `#version 300 es`
# shaders, core in GL 4.3 through ARB_ES3_compatibility; the calls resolve against glvnd's
# libOpenGL, as gpu/'s do (every GLES 3.0 entry point is a GL 4.3 one). No libGL/libGLX, no X11.
if(NOT TARGET shoal_gpu)
  message(FATAL_ERROR "the renderer draws in gpu/'s EGL context: it needs SHOAL_BUILD_GPU=ON "
                      "(EGL/egl.h, GL/glcorearb.h, libOpenGL; Debian libegl-dev libopengl-dev libgl-dev)")
endif()
find_library(SHOAL_EGL_LIBRARY NAMES EGL REQUIRED)
find_path(SHOAL_GLES3_INCLUDE_DIR GLES3/gl3.h REQUIRED)
find_path(SHOAL_STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)
# The overlay font is read by FreeType (Debian libfreetype-dev), which validates the file.
find_package(Freetype REQUIRED)

add_library(shoal_render STATIC
  camera.cpp
  colors.cpp
  density.cpp
  child_process.cpp
  egl_context.cpp
  font_atlas.cpp
  gl_util.cpp
  output_file.cpp
  plots.cpp
  png_sequence.cpp
  renderer.cpp
  replay.cpp
  readback.cpp
  run_observers.cpp
  text_overlay.cpp
  video_encoder.cpp
  video_recorder.cpp
)
shoal_include_root(shoal_render render)
target_include_directories(shoal_render SYSTEM PRIVATE ${SHOAL_GLES3_INCLUDE_DIR} ${SHOAL_STB_INCLUDE_DIR})
target_link_libraries(shoal_render PUBLIC shoal_run shoal_gpu PRIVATE ${SHOAL_EGL_LIBRARY} ${SHOAL_OPENGL_LIBRARY} Freetype::Freetype OpenMP::OpenMP_CXX shoal_options)
