#pragma once
// The GPU backend (scene.backend = "gpu"): the whole navigation step (cell list, neighbours, both
// diffusions and the group velocity, fish-prey navigation and evasion, the predator's target and
// captures) and the fused control substeps run in compute shaders on device-resident columns;
// only the predator's own reference and substeps (one UAV) run on the host. state() reads the
// columns back when asked (rows, frames that need host poses, checkpoints). A metrics row is
// reduced on the device to per-block partials (gpu/shaders/metrics.comp) that the CPU's
// sim::metrics_from_partials combines in a fixed order, falling back to the CPU metrics on a
// readback where the device pass does not apply; either way every output is the CPU backend's,
// byte for byte. As sim::DeviceAgents it lets
// the renderer, in the same GL context, draw the agents from the state buffers with no readback.
// Scenes on another control law or integrator are refused before the run starts (gpu/preflight.hpp).
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sim/backend.hpp"

namespace shoal::gpu {

class GlContext;

/// Why the GPU backend cannot run scene p (one line), or nullopt when it can.
std::optional<std::string> gpu_backend_refusal(const sim::SceneParams& p);

/// What run.json records of the context under "backend_device": GL_RENDERER, GL_VERSION, GL_VENDOR,
/// EGL_VENDOR (the driver) and the EGL device, as (key, value) pairs.
std::vector<std::pair<std::string, std::string>> describe_context(const GlContext& ctx);

/// Bytes of device memory the backend holds per agent of scene p (its buffers, measured on a small
/// fleet). Needs a current GlContext.
std::uint64_t device_bytes_per_agent(const sim::SceneParams& p);

/// Registers the GPU backend as scene.backend = "gpu" (sim::register_backend). Call once at start.
void register_gpu_backend();

/// Makes a GPU backend (the sim::BackendMaker). Throws GpuError (no GL 4.3 fp64 context) or
/// sim::SceneError (a scene it does not run).
std::unique_ptr<sim::Backend> make_gpu_backend(const sim::SceneParams& p, sim::FleetState initial);

}  // namespace shoal::gpu
