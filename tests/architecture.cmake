# The backend seam, the step clock and the run record (docs/architecture.md).
shoal_add_test(test_sim_seam SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_seam.cpp LABELS unit)
if(SHOAL_BUILD_RENDER)
  shoal_add_test(test_cli_outputs SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_outputs.cpp LABELS render
    LIBS nlohmann_json::nlohmann_json)
endif()
