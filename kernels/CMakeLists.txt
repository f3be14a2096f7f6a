# Pure data-parallel functions over SoA views: no allocation, no I/O, no globals, no exceptions.
add_library(shoal_kernels STATIC
  chained_form.cpp
  control.cpp
  diffusion.cpp
  grid.cpp
  integrate.cpp
  navigation.cpp
  neighbors.cpp
  neighbors_reference.cpp
)
target_include_directories(shoal_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shoal_kernels PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen shoal_options)
# std::sqrt without errno (the results are the same IEEE square roots), so the ATC adapt lane loop
# vectorises.
set_source_files_properties(diffusion.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
