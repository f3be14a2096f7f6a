#pragma once
// One run split over MPI ranks by domain decomposition (docs/mpi.md): strips along x with cuts
// at quantiles of the agents' x, each rank running the CPU kernels of sim/navigator.cpp on the
// agents it owns plus ghosts within the halo width of its strip. Every per-agent computation is
// the single process's (the same range functions on the same inputs, neighbour rows by (d^2, id),
// noise keyed by the global id), so results never depend on the partition or the rank count.
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "scene/scene.hpp"
#include "sim/backend.hpp"
#include "sim/fleet_state.hpp"
#include "sim/substeps.hpp"

namespace shoal::sim {
class Navigator;
}

namespace shoal::mpi {

/// Communication and load counters of one rank (printed at the end with SHOAL_MPI_STATS=1).
struct DomainStats {
  std::int64_t steps = 0;                ///< navigation steps run
  std::int64_t rebalances = 0;           ///< cut recomputations after the first
  std::int64_t migrated_in = 0;          ///< agents that crossed a border into this rank's strip
  double owned_sum = 0, ghost_sum = 0;   ///< summed over steps (means = / steps)
  double halo_bytes_sent = 0;            ///< bytes this rank sent to other ranks in the step exchanges
  double gather_bytes = 0;               ///< bytes this rank sent to rank 0 for outputs and metrics
  double comm_s = 0;                     ///< wall time inside MPI calls, s
  double navigate_s = 0, advance_s = 0;  ///< wall time in the compute of navigate and advance, s
};

/// The part of the fleet one rank owns, and the collective operations on it. Every method is
/// collective: all ranks call it in the same order (rank 0 from its MpiBackend, the others from
/// serve_worker).
class Domain {
 public:
  /// Keeps the agents of this rank's strip from the full initial state (the same on every rank;
  /// no communication).
  Domain(const sim::SceneParams& p, const sim::FleetState& initial);
  ~Domain();

  /// Navigation step `step`: migration and ghosts (one exchange), the fleet's navigation on owned
  /// + ghosts, the predator's nearest agent (global argmin by (d^2, id)) and captures (summed).
  std::int64_t navigate(std::int64_t step);
  /// k control substeps of the owned agents and of the (replicated) predator; returns the first
  /// flagged substep over all ranks, or -1.
  int advance(int k, bool first);
  /// The lowest global id with a flag raised over all ranks, if any.
  std::optional<sim::FlaggedAgent> first_flag();
  /// The numerical guard over all ranks (lowest global id, then registry order, then predator).
  std::optional<sim::NonFinite> first_non_finite();
  /// Gathers the global state in id order on rank 0 (g, rows and counts of the last navigation in
  /// global ids, the active mask of the last navigation); other ranks pass nullptr.
  void gather(sim::FleetState* g, std::vector<std::int32_t>* rows, std::vector<std::uint8_t>* counts,
              std::vector<std::uint8_t>* active);
  /// Replaces the state with rank 0's `g` (a checkpoint's) and its neighbour rows; other ranks
  /// pass nullptr. Cuts are recomputed from it, so any rank count resumes any checkpoint.
  void restore(const sim::FleetState* g, const std::int32_t* rows, const std::uint8_t* counts);

  /// This rank's counters.
  const DomainStats& stats() const { return stats_; }
  /// Prints the counters of every rank on rank 0's stderr (collective).
  void report_stats();
  /// The predator (replicated on every rank).
  const sim::PredatorState& predator() const { return own_.predator; }
  /// Agents in the fleet.
  std::size_t agents() const { return n_; }
  /// Bytes held by this rank for its agents.
  std::size_t bytes() const { return own_.bytes(); }

 private:
  int owner(double x) const;
  void set_cuts(std::vector<double> xs);
  void keep_owned(const sim::FleetState& all, const std::int32_t* rows, const std::uint8_t* counts);
  void maybe_rebalance();

  const sim::SceneParams& p_;
  int rank_ = 0, size_ = 1;
  std::size_t n_ = 0, n_max_ = 0;
  bool nav_ = false;
  double halo_ = 0;              // ghost width W, m
  sim::FleetSubsteps substeps_;  // the CPU backend's substeps, the flags reduced over the ranks
  std::vector<double> cuts_;     // size_ - 1 ascending cuts; rank r owns [cuts[r-1], cuts[r])
  sim::FleetState own_;          // owned agents in increasing global id
  std::vector<std::uint64_t> own_id_;
  std::vector<std::int32_t> own_rows_;  // n_max global ids per owned agent (-1 = none)
  std::vector<std::uint8_t> own_count_, own_active_;
  DomainStats stats_;
  // Reused every step (their memory is kept: a fresh allocation per step costs page faults).
  sim::FleetState local_;  // owned + ghosts of the current step, increasing global id
  std::unique_ptr<sim::Navigator> navigator_;
  std::vector<char> sendbuf_, recvbuf_;
};

/// Rank 0's backend: drives the workers through one broadcast command per call and serves
/// state(), neighbors() and metrics() from the state gathered in id order (the very same metric
/// code as one process).
class MpiBackend final : public sim::Backend {
 public:
  MpiBackend(const sim::SceneParams& p, sim::FleetState initial);
  ~MpiBackend() override;
  std::string_view name() const override { return "mpi"; }
  std::int64_t navigate(std::int64_t step) override;
  int advance(int k, bool first) override;
  std::optional<sim::FlaggedAgent> first_flag() override;
  std::optional<sim::NonFinite> first_non_finite() override;
  const sim::FleetState& state() override;
  const sim::PredatorState& predator() override;
  sim::NeighborLists neighbors() override;
  sim::StepMetrics metrics(std::int64_t step, double t, std::int64_t captures) override;
  void restore(const sim::FleetState& state, std::span<const std::int32_t> neighbor_ids,
               std::span<const std::uint8_t> neighbor_counts) override;
  std::size_t bytes() const override;

 private:
  void sync();
  const sim::SceneParams& p_;
  Domain domain_;
  sim::FleetState g_;
  std::vector<std::int32_t> rows_;
  std::vector<std::uint8_t> counts_, active_;
  bool dirty_ = false;
};

/// The loop of a rank other than 0: builds its Domain from the scene and runs rank 0's commands
/// until it says the run is over. Returns the exit code.
int serve_worker(const sim::Scene& scene);

/// Tells the workers the run is over if no backend did (rank 0, idempotent).
void release_workers();

}  // namespace shoal::mpi
