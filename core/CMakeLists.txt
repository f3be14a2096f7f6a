# The ground floor: nothing about agents. The hardened input reader, SHA-256, files that never look
# complete when they are not (AtomicFile, PartialPath), folder locks, allocation errors, and the
# generated version header.
add_library(shoal_core STATIC
  folder_lock.cpp
  input_file.cpp
  output.cpp
  partial_path.cpp
  sha256.cpp
)
shoal_include_root(shoal_core core)
target_include_directories(shoal_core PUBLIC ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(shoal_core PUBLIC OpenSSL::Crypto shoal_options)
