#include "sim/backend.hpp"

#include "sim/cpu_backend.hpp"
#include "sim/initial_state.hpp"

namespace shoal::sim {

std::unique_ptr<Backend> make_backend(const Scene& scene) {
  FleetState initial;
  initialize_fleet(scene.params, initial);
  return std::make_unique<CpuBackend>(scene.params, std::move(initial));
}

}  // namespace shoal::sim
