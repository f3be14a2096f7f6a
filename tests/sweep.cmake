# Sweeps: plan parsing and refusals, the summary, `shoal sweep` end to end, and under mpirun
# (skipped with a note when shoal is built without MPI).
shoal_add_test(test_sweep_plan SOURCES test_sweep_plan.cpp LABELS unit LIBS shoal_sweep)
shoal_add_test(test_sweep_cli SOURCES test_sweep_cli.cpp LABELS unit LIBS shoal_sweep nlohmann_json::nlohmann_json)
add_dependencies(test_sweep_cli shoal)
if(SHOAL_MPI_ENABLED)
  target_compile_definitions(test_sweep_cli PRIVATE SHOAL_HAVE_MPI=1 SHOAL_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
