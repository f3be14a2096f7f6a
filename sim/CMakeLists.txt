# The state, the fixed order of a step, scenes, random streams, metrics and run outputs.
add_library(shoal_sim STATIC
  backend.cpp
  checkpoint.cpp
  cpu_backend.cpp
  fleet_state.cpp
  frame.cpp
  folder_lock.cpp
  initial_state.cpp
  grid_buffers.cpp
  input_file.cpp
  navigator.cpp
  memory_estimate.cpp
  metrics.cpp
  output.cpp
  output_worker.cpp
  partial_path.cpp
  run.cpp
  run_folder.cpp
  run_outputs.cpp
  row_snapshot.cpp
  simulation.cpp
  state_hash.cpp
  step_clock.cpp
  scene.cpp
  scene_schema.cpp
  sha256.cpp
  trajectory_reader.cpp
  sweep_plan.cpp
  sweep_summary.cpp
  trajectory_writer.cpp
)
# agents.h5 (output.format = "hdf5"): Debian's libhdf5-dev.
enable_language(C)  # FindHDF5 test-compiles a C program
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(ZLIB REQUIRED)  # agents.h5 chunks are deflated on all cores (trajectory_writer.cpp)
target_include_directories(shoal_sim PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(shoal_sim PUBLIC shoal_kernels tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
  OpenSSL::Crypto shoal_options)
target_link_libraries(shoal_sim PRIVATE HDF5::HDF5 ZLIB::ZLIB)
find_package(Threads REQUIRED)  # the output thread (output_worker.cpp)
target_link_libraries(shoal_sim PUBLIC Threads::Threads)
