# The layers, enforced by the build (docs/architecture.md, "The layers").
#
# Every folder of the library is one layer and one static library. A layer's headers are reached
# as "<folder>/<file>.hpp" through an include root of its own, ${PROJECT_BINARY_DIR}/roots/<folder>,
# which holds one link, <folder> -> the source folder, and nothing else. A target sees the roots of
# the layers it links (PUBLIC links pass them on), so an include of a higher layer, or of a layer a
# target does not link, does not compile: the project root itself is on no include path. Files
# inside a folder include each other by the same "<folder>/..." names. The text check
# (tests/check_layers.py, ctest `architecture_layers`) catches what the compiler cannot see, such as
# a "../run/run.hpp" written by hand.
function(shoal_include_root target folder)
  set(root ${PROJECT_BINARY_DIR}/roots/${folder})
  if(NOT IS_SYMLINK ${root}/${folder})
    file(MAKE_DIRECTORY ${root})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${root}/${folder} SYMBOLIC)
  endif()
  target_include_directories(${target} PUBLIC ${root})
endfunction()
