# Foundation: plant, integrators, controllers, chained form, scenes, CLI.
shoal_add_test(test_kernels_chained_form SOURCES test_kernels_chained_form.cpp LABELS unit)
shoal_add_test(test_kernels_integrate SOURCES test_kernels_integrate.cpp LABELS unit)
shoal_add_test(test_sim_tracking SOURCES test_sim_tracking.cpp LABELS unit)
shoal_add_test(test_kernels_control SOURCES test_kernels_control.cpp LABELS unit)
shoal_add_test(test_sim_scene SOURCES test_sim_scene.cpp LABELS unit)
shoal_add_test(test_cli SOURCES test_cli.cpp LABELS unit LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_cli shoal)
shoal_add_test(test_kernels_agent_math SOURCES test_kernels_agent_math.cpp LABELS unit)
