# Files of a run: agents.csv / agents.h5 (+ XDMF) and predator.csv, their reader, the output thread,
# and checkpoints.
add_library(shoal_io STATIC
  checkpoint.cpp
  csv_rows.cpp
  frame_chain.cpp
  hdf5_chunks.cpp
  hdf5_columns.cpp
  hdf5_create.cpp
  hdf5_resume.cpp
  hdf5_trajectory.cpp
  hdf5_verify.cpp
  output_worker.cpp
  trajectory_reader.cpp
  trajectory_writer.cpp
  xdmf.cpp
)
shoal_include_root(shoal_io io)
# agents.h5 (output.format = "hdf5"): Debian's libhdf5-dev.
enable_language(C)  # FindHDF5 test-compiles a C program
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(ZLIB REQUIRED)  # agents.h5 chunks are deflated on all cores (hdf5_chunks.cpp)
find_package(Threads REQUIRED)  # the output thread (output_worker.cpp)
target_link_libraries(shoal_io PUBLIC shoal_sim nlohmann_json::nlohmann_json Threads::Threads shoal_options)
target_link_libraries(shoal_io PRIVATE HDF5::HDF5 ZLIB::ZLIB)
