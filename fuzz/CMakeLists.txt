# The fuzz targets (docs/robustness.md): fuzz_scene (scene text and --set values), fuzz_checkpoint
# (the checkpoint reader and restore), fuzz_font (the overlay font loader, FreeType). Always: one
# replay binary per target, which runs its corpus through the target as a test with any compiler.
# With -DSHOAL_FUZZ=ON and clang: the libFuzzer binaries (the whole build then needs
# -fsanitize=fuzzer-no-link,address,undefined; see scripts/sanitize.sh fuzz).
option(SHOAL_FUZZ "Build the libFuzzer targets fuzz_scene, fuzz_checkpoint, fuzz_font (clang only)" OFF)
find_package(Freetype REQUIRED)
set(SHOAL_FONT_SOURCES ${PROJECT_SOURCE_DIR}/render/font_atlas.cpp)

add_executable(fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_scene.cpp ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
target_link_libraries(fuzz_replay PRIVATE shoal_run shoal_options)
add_executable(fuzz_checkpoint_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_checkpoint.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
target_link_libraries(fuzz_checkpoint_replay PRIVATE shoal_run shoal_options)
add_executable(fuzz_font_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_font.cpp ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp
  ${SHOAL_FONT_SOURCES})
target_link_libraries(fuzz_font_replay PRIVATE shoal_run shoal_options Freetype::Freetype)
shoal_include_root(fuzz_font_replay render)  # font_atlas.cpp, built here without the renderer

add_test(NAME fuzz_corpus_replay
  COMMAND fuzz_replay ${PROJECT_SOURCE_DIR}/fuzz/corpus ${PROJECT_SOURCE_DIR}/fuzz/regressions
          ${PROJECT_SOURCE_DIR}/tests/corpus ${PROJECT_SOURCE_DIR}/scenes)
add_test(NAME fuzz_checkpoint_corpus_replay
  COMMAND fuzz_checkpoint_replay ${PROJECT_SOURCE_DIR}/fuzz/checkpoint_corpus)
# The font corpus, and the system's DejaVu Sans (fonts-dejavu-core) when it is there.
set(SHOAL_FONT_REPLAY ${PROJECT_SOURCE_DIR}/fuzz/font_corpus)
if(EXISTS /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf)
  list(APPEND SHOAL_FONT_REPLAY /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf)
endif()
add_test(NAME fuzz_font_corpus_replay COMMAND fuzz_font_replay ${SHOAL_FONT_REPLAY})
set_tests_properties(fuzz_corpus_replay fuzz_checkpoint_corpus_replay fuzz_font_corpus_replay PROPERTIES
  LABELS "unit;robust")

if(SHOAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SHOAL_FUZZ needs clang (CXX=clang++-14)")
  endif()
  add_executable(fuzz_scene ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_scene.cpp)
  target_link_libraries(fuzz_scene PRIVATE shoal_run shoal_options)
  add_executable(fuzz_checkpoint ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_checkpoint.cpp)
  target_link_libraries(fuzz_checkpoint PRIVATE shoal_run shoal_options)
  add_executable(fuzz_font ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_font.cpp ${SHOAL_FONT_SOURCES})
  target_link_libraries(fuzz_font PRIVATE shoal_run shoal_options Freetype::Freetype)
  shoal_include_root(fuzz_font render)
  foreach(t fuzz_scene fuzz_checkpoint fuzz_font)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
