# The fleet: diffusion, navigation, evasion, the thesis fleet scenes, scale and determinism.
shoal_add_test(test_kernels_evasion SOURCES test_kernels_evasion.cpp LABELS unit)
shoal_add_test(test_kernels_diffusion SOURCES test_kernels_diffusion.cpp LABELS unit)
shoal_add_test(test_kernels_navigation SOURCES test_kernels_navigation.cpp LABELS unit)
shoal_add_test(test_sim_fleet SOURCES test_sim_fleet.cpp LABELS validation)
shoal_add_test(test_sim_determinism SOURCES test_sim_determinism.cpp LABELS unit)
add_dependencies(test_sim_determinism shoal)
shoal_add_test(test_sim_metrics SOURCES test_sim_metrics.cpp LABELS unit)
