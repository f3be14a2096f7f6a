#pragma once
// A fleet split into parts that run the same code each on its own agents (the MPI domains, one
// part a rank): the reductions over the parts that the shared steps call where one process sees
// the whole fleet. The substeps (sim/substeps.hpp) and the predator's step (sim/navigator.hpp)
// take a FleetParts*, null for a backend that holds the whole fleet: each reduction is then the
// identity, so one process and any number of parts run the very same code.
#include <cstdint>
#include <limits>

namespace shoal::sim {

/// The agent the predator chases (4.34): the nearest active one, by (d2, id).
struct PredatorTarget {
  double d2 = std::numeric_limits<double>::infinity();  ///< squared distance to the predator, m^2
  std::int64_t id = -1;                                 ///< global id; -1: none
  double x = 0, y = 0;                                  ///< its position, m
};

/// The reductions over the parts of a fleet. Collective: every part calls each one, in the same
/// order, with its own part's value, and gets the fleet's.
class FleetParts {
 public:
  virtual ~FleetParts() = default;
  /// The first substep in which an agent raised a flag over every part, given this part's (-1:
  /// none in this part); -1 when no part has one.
  virtual int first_flagged_substep(int mine) = 0;
  /// The predator's target over every part, given this part's nearest agent: the lowest (d2, id)
  /// of those with id >= 0, or none.
  virtual PredatorTarget nearest(const PredatorTarget& mine) = 0;
  /// The new captures of every part, given this part's.
  virtual std::int64_t captures(std::int64_t mine) = 0;
};

}  // namespace shoal::sim
