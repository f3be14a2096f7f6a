# The backend seam, the step clock and the run record (docs/architecture.md).
shoal_add_test(test_sim_seam SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_seam.cpp LABELS unit)
# The steps shared by the CPU backend and the MPI domains, with a fleet split into parts.
shoal_add_test(test_sim_fleet_parts SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_fleet_parts.cpp LABELS unit)
if(SHOAL_BUILD_RENDER)
  shoal_add_test(test_cli_outputs SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_outputs.cpp LABELS render
    LIBS nlohmann_json::nlohmann_json)
endif()
# The layers (docs/architecture.md): no file includes a layer above its own. The build refuses
# most such includes already (cmake/layers.cmake); this reads the text. Its self-test plants two
# upward includes in a temporary tree and fails unless both are caught.
find_program(SHOAL_LAYERS_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
add_test(NAME architecture_layers COMMAND ${SHOAL_LAYERS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py
  ${PROJECT_SOURCE_DIR})
add_test(NAME architecture_layers_self_test COMMAND ${SHOAL_LAYERS_PYTHON3}
  ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --self-test)
set_tests_properties(architecture_layers architecture_layers_self_test PROPERTIES LABELS unit)
