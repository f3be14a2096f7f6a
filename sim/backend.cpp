#include "sim/backend.hpp"

#include "sim/cpu_backend.hpp"
#include "sim/initial_state.hpp"

namespace shoal::sim {

namespace {

BackendMaker g_gpu_maker = nullptr;

}  // namespace

void register_backend(BackendKind kind, BackendMaker make) {
  if (kind == BackendKind::kGpu) g_gpu_maker = make;
}

std::unique_ptr<Backend> make_backend(const Scene& scene) {
  FleetState initial;
  initialize_fleet(scene.params, initial);
  if (scene.params.scene.backend == BackendKind::kGpu) {
    if (g_gpu_maker == nullptr)
      throw SceneError(scene.origin + ": scene.backend = \"gpu\" but this build has no GPU layer (SHOAL_BUILD_GPU=OFF)");
    return g_gpu_maker(scene.params, std::move(initial));
  }
  return std::make_unique<CpuBackend>(scene.params, std::move(initial));
}

}  // namespace shoal::sim
