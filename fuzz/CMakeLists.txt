# The scene fuzzer (docs/robustness.md). Always: fuzz_replay, which runs the corpus through the
# target as a test with any compiler. With -DSHOAL_FUZZ=ON and clang: fuzz_scene, the libFuzzer
# binary (the whole build then needs -fsanitize=fuzzer-no-link,address,undefined; see
# scripts/sanitize.sh fuzz).
option(SHOAL_FUZZ "Build the libFuzzer target fuzz_scene (clang only)" OFF)

add_executable(fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_scene.cpp ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
target_link_libraries(fuzz_replay PRIVATE shoal_sim shoal_options)
add_test(NAME fuzz_corpus_replay
  COMMAND fuzz_replay ${PROJECT_SOURCE_DIR}/fuzz/corpus ${PROJECT_SOURCE_DIR}/fuzz/regressions
          ${PROJECT_SOURCE_DIR}/tests/corpus ${PROJECT_SOURCE_DIR}/scenes)
set_tests_properties(fuzz_corpus_replay PROPERTIES LABELS unit)

if(SHOAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SHOAL_FUZZ needs clang (CXX=clang++-14)")
  endif()
  add_executable(fuzz_scene ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_scene.cpp)
  target_link_libraries(fuzz_scene PRIVATE shoal_sim shoal_options)
  target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
endif()
