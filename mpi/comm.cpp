#include "mpi/comm.hpp"

#include <cstdio>

namespace shoal::mpi {

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  int rank = -1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  char text[MPI_MAX_ERROR_STRING] = {0};
  int len = 0;
  MPI_Error_string(rc, text, &len);
  std::fprintf(stderr,
               "shoal: error: rank %d: %s failed (%s): another rank has died; the run stops, its last "
               "checkpoint stays valid\n",
               rank, what, text);
  MPI_Abort(MPI_COMM_WORLD, 1);
}

int mpi_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

void command(std::int64_t op, std::int64_t a, std::int64_t b) {
  std::int64_t c[3] = {op, a, b};
  CommTimer t;
  check(MPI_Bcast(c, 3, MPI_INT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast (command)");
}

}  // namespace shoal::mpi
