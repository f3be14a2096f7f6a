# Robust runs: checkpoints and resume, signals, full disks, malformed input, pinned state hashes,
# and the replay of the fuzz corpus (fuzz/).
find_package(HDF5 REQUIRED COMPONENTS C)
shoal_add_test(test_robust_checkpoint SOURCES test_robust_checkpoint.cpp LABELS unit)
shoal_add_test(test_robust_hashes SOURCES test_robust_hashes.cpp LABELS unit)
shoal_add_test(test_robust_cli SOURCES test_robust_cli.cpp LABELS unit LIBS nlohmann_json::nlohmann_json HDF5::HDF5)
add_dependencies(test_robust_cli shoal)
add_subdirectory(${PROJECT_SOURCE_DIR}/fuzz ${CMAKE_BINARY_DIR}/fuzz)
# Hostile input (docs/robustness.md): special files, control characters, deep keys, fonts, checkpoint contents.
shoal_add_test(test_robust_input SOURCES test_robust_input.cpp LABELS robust)
add_dependencies(test_robust_input shoal)
if(TARGET shoal_render)
  target_link_libraries(test_robust_input PRIVATE shoal_render)
  target_compile_definitions(test_robust_input PRIVATE SHOAL_TEST_RENDER=1)
endif()
# Runs under a hostile operator (docs/robustness.md): repeated stop signals, two writers, planted links.
shoal_add_test(test_robust_run SOURCES test_robust_run.cpp LABELS robust LIBS nlohmann_json::nlohmann_json HDF5::HDF5)
add_dependencies(test_robust_run shoal)
# The session around a run (run/session.hpp), in-process: lock, resume check, hooks, exit codes.
shoal_add_test(test_run_session SOURCES test_run_session.cpp LABELS robust LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_run_session shoal)
