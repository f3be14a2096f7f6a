# Renderer: EGL context, drawing, readback, encoding, plots (docs/rendering.md).
# Links EGL and GLESv2 only (glvnd dispatch libraries): no libGL/libGLX, so no X11 at run time.
# Not FindOpenGL: its OpenGL::EGL target drags in libOpenGL, which an ES context does not need.
find_library(SHOAL_EGL_LIBRARY NAMES EGL REQUIRED)
find_library(SHOAL_GLESV2_LIBRARY NAMES GLESv2 REQUIRED)
find_path(SHOAL_GLES3_INCLUDE_DIR GLES3/gl3.h REQUIRED)
find_path(SHOAL_STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)
# The overlay font is read by FreeType (Debian libfreetype-dev), which validates the file.
find_package(Freetype REQUIRED)

add_library(shoal_render STATIC
  camera.cpp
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
  sweep_plots.cpp
  readback.cpp
  text_overlay.cpp
  video_encoder.cpp
  video_recorder.cpp
)
target_include_directories(shoal_render PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(shoal_render SYSTEM PRIVATE ${SHOAL_GLES3_INCLUDE_DIR} ${SHOAL_STB_INCLUDE_DIR})
target_link_libraries(shoal_render PUBLIC shoal_sim PRIVATE ${SHOAL_EGL_LIBRARY} ${SHOAL_GLESV2_LIBRARY} Freetype::Freetype OpenMP::OpenMP_CXX shoal_options)
