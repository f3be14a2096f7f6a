#pragma once
// `shoal run` / `shoal resume` under mpirun: one run split over the ranks (mpi/domain.hpp).
#include "scene/scene.hpp"

namespace shoal::mpi {

/// True when this process was started by mpirun (Open MPI's environment).
bool under_mpirun();

/// Under mpirun, on ranks other than 0: stderr goes to /dev/null until enter_run, so an error
/// every rank meets alike (a bad scene, a refused key) is printed once, by rank 0.
void quiet_other_ranks();

/// Initialises MPI for one run over the ranks. Rank 0: registers the MPI backend in place of the
/// CPU one (MPI is finalised at exit, after the workers are released) and returns -1: go on with
/// the run. Other ranks: serve the run, finalise, and return the exit code for main. Throws
/// SceneError for a scene the decomposition cannot run (scene.backend = "gpu").
int enter_run(const sim::Scene& scene);

}  // namespace shoal::mpi
