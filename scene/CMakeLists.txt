# Scenes: the parameters of a run, their schema (one row per key: type, range, unit, doc), and the
# TOML parser with its one-line errors naming the file, line and key.
add_library(shoal_scene STATIC
  scene.cpp
  scene_schema.cpp
)
shoal_include_root(shoal_scene scene)
target_link_libraries(shoal_scene PUBLIC shoal_kernels shoal_core tomlplusplus::tomlplusplus shoal_options)
