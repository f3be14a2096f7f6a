# The MPI layer (kernels <- sim <- mpi <- app): one run split over MPI ranks by domain
# decomposition (docs/mpi.md). Built only when MPI (Debian's libopenmpi-dev) is found.
if(SHOAL_WITH_MPI)
  enable_language(C)  # FindMPI test-compiles a C program
  find_package(MPI COMPONENTS C)
endif()
if(MPI_C_FOUND)
  add_library(shoal_mpi STATIC comm.cpp domain.cpp mpi_backend.cpp run_session.cpp)
  shoal_include_root(shoal_mpi mpi)
  target_link_libraries(shoal_mpi PUBLIC shoal_sim MPI::MPI_C PRIVATE shoal_options)
  # The C API only: no C++ bindings (libmpi_cxx).
  target_compile_definitions(shoal_mpi PUBLIC OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()
