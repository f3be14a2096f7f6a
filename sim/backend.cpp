#include "sim/backend.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "sim/cpu_backend.hpp"
#include "sim/initial_state.hpp"

namespace shoal::sim {

std::optional<NonFinite> find_non_finite(const FleetState& s) {
  std::optional<NonFinite> found;
  FleetState::for_each_column(s, [&](const ColumnInfo& c, const auto& col) {
    if constexpr (std::is_same_v<typename std::decay_t<decltype(col)>::value_type, double>) {
      // Only agents below the one found so far can come first.
      const std::size_t limit = std::min(col.size(), found ? static_cast<std::size_t>(found->agent) : col.size());
      for (std::size_t i = 0; i < limit; ++i) {
        if (!std::isfinite(col[i])) {
          found = NonFinite{std::string(c.name), static_cast<std::int64_t>(i), col[i]};
          break;
        }
      }
    }
  });
  if (found) return found;
  return find_non_finite_predator(s.predator);
}

std::optional<std::size_t> first_flagged(std::span<const std::uint8_t> flags) {
  constexpr std::size_t kChunk = 4096;
  for (std::size_t b = 0; b < flags.size(); b += kChunk) {
    const std::size_t e = std::min(flags.size(), b + kChunk);
    std::uint8_t any = 0;
    for (std::size_t i = b; i < e; ++i) any |= flags[i];
    if (any == 0) continue;
    for (std::size_t i = b; i < e; ++i)
      if (flags[i] != 0) return i;
  }
  return std::nullopt;
}

std::optional<FlaggedAgent> first_flagged_agent(std::span<const std::uint8_t> flags) {
  if (const auto i = first_flagged(flags)) return FlaggedAgent{*i, flags[*i]};
  return std::nullopt;
}

std::optional<NonFinite> find_non_finite_predator(const PredatorState& q) {
  std::optional<NonFinite> found;
  if (!q.active) return found;
  PredatorState::for_each_field(q, [&](const ColumnInfo& c, const double& v) {
    if (!found && c.tag != ColumnTag::kDerived && !std::isfinite(v)) found = NonFinite{std::string(c.name), -1, v};
  });
  return found;
}

namespace {

BackendMaker g_gpu_maker = nullptr;
BackendMaker g_cpu_maker = nullptr;  // in place of CpuBackend: the MPI decomposition under mpirun (mpi/)

}  // namespace

const RowSnapshot& Backend::snapshot_rows(std::int64_t step, double t, RowNeeds needs) {
  if (!needs.agents) {
    FleetState none;
    none.predator = predator();  // served without the fleet (an MPI backend gathers nothing)
    return host_rows_.take(none, step, t, needs);
  }
  return host_rows_.take(state(), step, t, needs);
}

void register_backend(BackendKind kind, BackendMaker make) {
  if (kind == BackendKind::kGpu) g_gpu_maker = make;
  if (kind == BackendKind::kCpu) g_cpu_maker = make;
}

std::unique_ptr<Backend> make_backend(const Scene& scene) {
  FleetState initial;
  initialize_fleet(scene.params, initial);
  if (scene.params.scene.backend == BackendKind::kGpu) {
    if (g_gpu_maker == nullptr)
      throw SceneError(scene.origin +
                       ": scene.backend = \"gpu\" but this build has no GPU layer (SHOAL_BUILD_GPU=OFF)");
    return g_gpu_maker(scene.params, std::move(initial));
  }
  if (g_cpu_maker != nullptr) return g_cpu_maker(scene.params, std::move(initial));
  return std::make_unique<CpuBackend>(scene.params, std::move(initial));
}

}  // namespace shoal::sim
