# Trajectory files as outside tools read them: agents.h5 + agents.xmf through a plain C reader
# (the HDF5 C API, as ParaView's XDMF reader uses it) against agents.csv.
enable_language(C)  # the reader is plain C
find_package(HDF5 REQUIRED COMPONENTS C)
add_executable(xdmf_reader xdmf_reader.c)
target_link_libraries(xdmf_reader PRIVATE HDF5::HDF5)
shoal_add_test(test_io_hdf5 SOURCES test_io_hdf5.cpp LABELS unit LIBS HDF5::HDF5)
target_compile_definitions(test_io_hdf5 PRIVATE SHOAL_XDMF_READER="$<TARGET_FILE:xdmf_reader>")
add_dependencies(test_io_hdf5 shoal xdmf_reader)
