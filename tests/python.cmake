# The Python package python/shoal (numpy, pandas, h5py, matplotlib from Debian's python3-*
# packages): loading CSV and HDF5 runs, the figures, the example script. Label `unit`.
# Debian's /usr/bin/python3 first: a python3 earlier on PATH (pyenv, venv) lacks the packages.
find_program(SHOAL_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SHOAL_PYTHON3)
  find_program(SHOAL_PYTHON3 python3 REQUIRED)
endif()
add_test(NAME python_shoal
  COMMAND ${SHOAL_PYTHON3} -m unittest -v test_shoal
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/python/tests)
set_tests_properties(python_shoal PROPERTIES LABELS unit TIMEOUT 300
  ENVIRONMENT "SHOAL_BINARY=$<TARGET_FILE:shoal>;SHOAL_SOURCE_DIR=${PROJECT_SOURCE_DIR};MPLBACKEND=Agg")
