#pragma once
// The MPI calls shared by the domains (mpi/domain.cpp) and rank 0's backend and the workers'
// loop (mpi/mpi_backend.cpp): every call timed, every failure one line naming the rank and an
// abort of the job (never a hang), and rank 0's commands to the workers.
#include <mpi.h>

#include <cstdint>

namespace shoal::mpi {

/// Seconds this rank has spent inside MPI calls (SHOAL_MPI_STATS).
inline double g_comm_s = 0;

/// Adds the time of its scope to g_comm_s.
struct CommTimer {
  double t0 = MPI_Wtime();
  ~CommTimer() { g_comm_s += MPI_Wtime() - t0; }
};

/// Returns if rc is MPI_SUCCESS; else prints one line naming this rank and `what` and aborts
/// every rank (the last checkpoint stays valid).
void check(int rc, const char* what);

/// This process's rank in MPI_COMM_WORLD.
int mpi_rank();

/// Rank 0's commands to the workers, broadcast as {op, a, b}.
enum Op : std::int64_t { kQuit = 0, kNavigate, kAdvance, kGuard, kGather, kRestore, kFlag };

/// Broadcasts a command from rank 0 (every rank takes part).
void command(std::int64_t op, std::int64_t a = 0, std::int64_t b = 0);

}  // namespace shoal::mpi
