#include "mpi/run_session.hpp"

#include <mpi.h>

#include <csignal>
#include <cstdlib>
#include <memory>

#include "mpi/domain.hpp"
#include "sim/backend.hpp"

namespace shoal::mpi {
namespace {

std::unique_ptr<sim::Backend> make_mpi_backend(const sim::SceneParams& p, sim::FleetState initial) {
  return std::make_unique<MpiBackend>(p, std::move(initial));
}

void finish_rank0() {
  release_workers();
  MPI_Finalize();
}

}  // namespace

bool under_mpirun() { return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr; }

int enter_run(const sim::Scene& scene) {
  if (scene.params.scene.backend == sim::BackendKind::kGpu)
    throw sim::SceneError(scene.origin + ": scene.backend = \"gpu\" under mpirun: one run over MPI ranks runs the "
                          "CPU kernels on each rank (use --backend cpu)");
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  // A failing call (a rank that died) comes back to us: one line, then MPI_Abort (mpi/domain.cpp).
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0) {
    sim::register_backend(sim::BackendKind::kCpu, make_mpi_backend);
    std::atexit(finish_rank0);
    return -1;
  }
  // The workers leave signals to rank 0, which stops at a step boundary, checkpoints (gathering
  // from them) and then releases them.
  std::signal(SIGINT, SIG_IGN);
  std::signal(SIGTERM, SIG_IGN);
  const int code = serve_worker(scene);
  MPI_Finalize();
  return code;
}

}  // namespace shoal::mpi
