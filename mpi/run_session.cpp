#include "mpi/run_session.hpp"

#include <mpi.h>

#include <fcntl.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <memory>
#include <string>

#include "mpi/domain.hpp"
#include "sim/backend.hpp"

namespace shoal::mpi {
namespace {

std::unique_ptr<sim::Backend> make_mpi_backend(const sim::SceneParams& p, sim::FleetState initial) {
  return std::make_unique<MpiBackend>(p, std::move(initial));
}

int g_saved_stderr = -1;

void restore_stderr() {
  if (g_saved_stderr < 0) return;
  ::dup2(g_saved_stderr, 2);
  ::close(g_saved_stderr);
  g_saved_stderr = -1;
}

void finish_rank0() {
  release_workers();
  MPI_Finalize();
}

}  // namespace

bool under_mpirun() { return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr; }

void quiet_other_ranks() {
  const char* rank = std::getenv("OMPI_COMM_WORLD_RANK");
  if (rank == nullptr || std::string(rank) == "0" || g_saved_stderr >= 0) return;
  const int null_fd = ::open("/dev/null", O_WRONLY);
  if (null_fd < 0) return;
  g_saved_stderr = ::dup(2);
  ::dup2(null_fd, 2);
  ::close(null_fd);
}

int enter_run(const sim::Scene& scene) {
  if (scene.params.scene.backend == sim::BackendKind::kGpu)
    throw sim::SceneError(scene.origin +
                          ": scene.backend = \"gpu\" under mpirun: one run over MPI ranks runs the "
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
  restore_stderr();  // a worker's own failure is its own line
  // The workers leave signals to rank 0, which stops at a step boundary, checkpoints (gathering
  // from them) and then releases them.
  std::signal(SIGINT, SIG_IGN);
  std::signal(SIGTERM, SIG_IGN);
  const int code = serve_worker(scene);
  MPI_Finalize();
  return code;
}

}  // namespace shoal::mpi
