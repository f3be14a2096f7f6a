// Rank 0's backend (MpiBackend: the run loop's seam, driving every rank's Domain by broadcast
// commands) and the workers' loop (serve_worker), beside the domains of mpi/domain.cpp.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "mpi/comm.hpp"
#include "mpi/domain.hpp"
#include "sim/grid_buffers.hpp"
#include "sim/initial_state.hpp"
#include "sim/metrics.hpp"

namespace shoal::mpi {
namespace {

bool g_released = false;
Domain* g_rank0_domain = nullptr;  // rank 0's, for the statistics at the end

}  // namespace

// ---- MpiBackend (rank 0) --------------------------------------------------------------------------

MpiBackend::MpiBackend(const sim::SceneParams& p, sim::FleetState initial)
    : p_(p), domain_(p, initial), g_(std::move(initial)) {
  g_rank0_domain = &domain_;
  const std::size_t n_max = p.navigation.enabled ? static_cast<std::size_t>(p.navigation.n_max) : 0;
  rows_.assign(g_.n * n_max, -1);
  counts_.assign(g_.n, 0);
  active_.assign(g_.n, 1);
}

MpiBackend::~MpiBackend() { release_workers(); }

std::int64_t MpiBackend::navigate(std::int64_t step) {
  command(kNavigate, step);
  dirty_ = true;
  return domain_.navigate(step);
}

int MpiBackend::advance(int k, bool first) {
  command(kAdvance, k, first ? 1 : 0);
  dirty_ = true;
  return domain_.advance(k, first);
}

void MpiBackend::sync() {
  if (!dirty_) return;
  command(kGather);
  domain_.gather(&g_, &rows_, &counts_, &active_);
  dirty_ = false;
}

std::optional<sim::FlaggedAgent> MpiBackend::first_flag() {
  if (!dirty_) return sim::first_flagged_agent(std::span<const std::uint8_t>(g_.flags).first(g_.n));
  command(kFlag);  // every navigation step: reduced, never a gather
  return domain_.first_flag();
}

std::optional<sim::NonFinite> MpiBackend::first_non_finite() {
  if (!dirty_) return sim::find_non_finite(g_);
  command(kGuard);
  return domain_.first_non_finite();
}

const sim::FleetState& MpiBackend::state() {
  sync();
  return g_;
}

const sim::PredatorState& MpiBackend::predator() {
  if (dirty_) g_.predator = domain_.predator();  // replicated: no gather
  return g_.predator;
}

sim::NeighborLists MpiBackend::neighbors() {
  if (!p_.navigation.enabled) return {};
  sync();
  return {rows_, counts_};
}

sim::StepMetrics MpiBackend::metrics(std::int64_t step, double t, std::int64_t captures) {
  // [choice] the very same metric code as one process, on the state gathered in id order: its
  // cost is one gather of the fleet to rank 0 per metrics row (docs/mpi.md).
  sync();
  sim::MetricsInput in{.p = p_, .s = g_, .neighbors = {}, .grid = {}, .step = step, .t = t, .captures = captures};
  sim::GridBuffers grid(g_.n);
  if (p_.navigation.enabled) {
    in.neighbors = rows_;
    in.grid = grid.build(p_.navigation.range, g_.x, g_.y, active_);
  }
  return sim::cpu_metrics(in);
}

void MpiBackend::restore(const sim::FleetState& state, std::span<const std::int32_t> neighbor_ids,
                         std::span<const std::uint8_t> neighbor_counts) {
  command(kRestore);
  g_ = state;
  rows_.assign(neighbor_ids.begin(), neighbor_ids.end());
  counts_.assign(neighbor_counts.begin(), neighbor_counts.end());
  active_.assign(g_.n, 1);
  domain_.restore(&g_, rows_.data(), counts_.data());
  // The gathered copy is the restored state until the next step.
  dirty_ = false;
}

std::size_t MpiBackend::bytes() const { return domain_.bytes() + g_.bytes(); }

// ---- the workers ------------------------------------------------------------------------------------

void release_workers() {
  if (g_released) return;
  g_released = true;
  command(kQuit);
  if (std::getenv("SHOAL_MPI_STATS") != nullptr) {
    if (g_rank0_domain != nullptr) {
      g_rank0_domain->report_stats();
    } else {
      // No domain on rank 0 (the run stopped before its backend): the workers still gather.
      int size = 1;
      MPI_Comm_size(MPI_COMM_WORLD, &size);
      std::vector<double> all(9 * static_cast<std::size_t>(size));
      double none[9] = {0};
      MPI_Gather(none, 9, MPI_DOUBLE, all.data(), 9, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    }
  }
}

int serve_worker(const sim::Scene& scene) {
  std::unique_ptr<Domain> d;
  try {
    sim::FleetState initial;
    for (;;) {
      std::int64_t c[3] = {0, 0, 0};
      check(MPI_Bcast(c, 3, MPI_INT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast (command)");
      if (c[0] == kQuit) break;
      if (!d) {
        // Built on the first command, so a run that stops before its backend costs nothing here.
        sim::initialize_fleet(scene.params, initial);
        d = std::make_unique<Domain>(scene.params, initial);
        initial = sim::FleetState{};
      }
      switch (c[0]) {
        case kNavigate:
          d->navigate(c[1]);
          break;
        case kAdvance:
          d->advance(static_cast<int>(c[1]), c[2] != 0);
          break;
        case kGuard:
          d->first_non_finite();
          break;
        case kFlag:
          d->first_flag();
          break;
        case kGather:
          d->gather(nullptr, nullptr, nullptr, nullptr);
          break;
        case kRestore:
          d->restore(nullptr, nullptr, nullptr);
          break;
        default:
          break;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shoal: error: rank %d: %s\n", mpi_rank(), e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  if (std::getenv("SHOAL_MPI_STATS") != nullptr) {
    if (d) {
      d->report_stats();
    } else {
      double none[9] = {0};
      MPI_Gather(none, 9, MPI_DOUBLE, nullptr, 9, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    }
  }
  return 0;
}

}  // namespace shoal::mpi
