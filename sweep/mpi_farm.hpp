#pragma once
// `shoal sweep` under mpirun (only with MPI): every rank reads the plan, rank 0 prepares the
// folder and hands the members out one at a time to every rank, itself included, each running
// --jobs of them as child processes (sweep/pool.hpp); a stop on any rank stops them all.
#include "sweep/sweep_run.hpp"

namespace shoal::sweep {

/// True when this process was started by an MPI launcher.
bool under_mpirun();

/// The whole sweep over the MPI ranks: MPI_Init to MPI_Finalize; returns this rank's exit code
/// (rank 0's, broadcast).
int sweep_mpi(const Options& o);

}  // namespace shoal::sweep
