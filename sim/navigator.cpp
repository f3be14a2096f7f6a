#include "sim/navigator.hpp"

#include "sim/simulation.hpp"

namespace shoal::sim {

Navigator::Navigator(const SceneParams& p, std::size_t n) : p_(p) {
  neighbors_.assign(n * static_cast<std::size_t>(p.navigation.n_max), -1);
}

void Navigator::navigate(FleetState&, std::int64_t, std::int64_t&) {
  throw SimulationError("fleet navigation is not built yet");
}

}  // namespace shoal::sim
