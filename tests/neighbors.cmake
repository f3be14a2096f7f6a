# Neighbour search: cell list and queries against the brute-force references.
shoal_add_test(test_kernels_grid SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_kernels_grid.cpp LABELS unit)
shoal_add_test(test_kernels_neighbors SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_kernels_neighbors.cpp LABELS unit)
