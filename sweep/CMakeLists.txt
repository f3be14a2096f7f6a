# Ensembles: the plan (seeds x grids x zips over scene keys), the flow from the plan to the members'
# records (sweep.cpp), the process pool that runs members as child processes (pool.cpp), the MPI
# farm that hands them out over ranks (mpi_farm.cpp, only with MPI), runs.csv / summary.csv and the
# sweep's plots (only with render/).
add_library(shoal_sweep STATIC
  pool.cpp
  sweep.cpp
  sweep_plan.cpp
  sweep_summary.cpp
)
shoal_include_root(shoal_sweep sweep)
target_link_libraries(shoal_sweep PUBLIC shoal_run nlohmann_json::nlohmann_json shoal_options)
if(TARGET shoal_render)
  target_sources(shoal_sweep PRIVATE sweep_plots.cpp)
  target_link_libraries(shoal_sweep PUBLIC shoal_render)
  target_compile_definitions(shoal_sweep PRIVATE SHOAL_HAVE_RENDER=1)
endif()
# MPI is optional (Debian's libopenmpi-dev): with it, `mpirun -np P shoal sweep PLAN` spreads the
# members over the ranks; without it shoal builds and every MPI test is skipped with a note.
if(SHOAL_WITH_MPI)
  enable_language(C)  # FindMPI test-compiles a C program
  find_package(MPI COMPONENTS C)
endif()
if(MPI_C_FOUND)
  target_sources(shoal_sweep PRIVATE mpi_farm.cpp)
  target_link_libraries(shoal_sweep PRIVATE MPI::MPI_C)
  # The C API only: no C++ bindings (libmpi_cxx).
  target_compile_definitions(shoal_sweep PRIVATE SHOAL_HAVE_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  set(SHOAL_MPI_ENABLED ON CACHE INTERNAL "shoal is built with MPI")
  message(STATUS "shoal: MPI found (${MPI_C_LIBRARY_VERSION_STRING}): shoal sweep runs under mpirun")
else()
  set(SHOAL_MPI_ENABLED OFF CACHE INTERNAL "shoal is built with MPI")
  message(STATUS "shoal: MPI not found: shoal sweep runs on one machine; MPI tests will be skipped")
endif()
