# One run split over MPI ranks (mpi/): byte-identical outputs for -np 1-4, halo and migration edge
# cases, checkpoints across rank counts. Skipped with a note (exit 77) when built without MPI.
if(SHOAL_MPI_ENABLED)
  set(SHOAL_MPI_RUN_EXEC ${MPIEXEC_EXECUTABLE})
else()
  set(SHOAL_MPI_RUN_EXEC "")
endif()
foreach(c two_uav predator fleet checkpoint scenes killed)
  add_test(NAME mpi_run_${c}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi_run.sh ${c} $<TARGET_FILE:shoal> "${SHOAL_MPI_RUN_EXEC}"
                   ${PROJECT_SOURCE_DIR}/scenes ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(mpi_run_${c} PROPERTIES LABELS "MPI" SKIP_RETURN_CODE 77 TIMEOUT 900)
endforeach()
