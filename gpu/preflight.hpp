#pragma once
// The GPU backend's refusals, each one line, before a run touches its folder: a scene the backend
// does not run (sim::SceneError, exit 2), no GL 4.3 core context with fp64 on any EGL device
// (GpuError, exit 1, naming what is missing and every device tried), a buffer, index range or
// binding count past the context's limits (gpu/limits.hpp, GpuError), double arithmetic that is
// not IEEE on the device (gpu/fp64_probe.hpp, GpuError), too little GPU memory for the fleet
// (sim::SceneError, exit 2, with the estimate and what is free).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scene/scene.hpp"

namespace shoal::gpu {

class GlContext;

/// Test hook: a free GPU memory figure in MiB that replaces what the driver reports, so the
/// memory refusal can be triggered on any machine (tests/test_gpu_backend.cpp). Not for users.
inline constexpr const char* kFakeFreeMemoryEnv = "SHOAL_GPU_FREE_MIB";

/// Bytes of GPU memory a run of scene p holds on the device: the agents times the backend's
/// buffers per agent (device_bytes_per_agent: every column, the cell list, the rows, the
/// diffusion scratch). Needs a current GlContext.
std::uint64_t estimated_device_bytes(const sim::SceneParams& p);

/// Free GPU memory as the context knows it: the test hook, GL_NVX_gpu_memory_info,
/// GL_ATI_meminfo, or, on a software rasteriser (llvmpipe), the system's MemAvailable.
struct FreeMemory {
  std::uint64_t bytes = 0;
  std::string source;  ///< e.g. "GL_NVX_gpu_memory_info", "system memory (llvmpipe)"
};

/// The free memory of ctx, or nothing where neither extension is present on a hardware driver.
std::optional<FreeMemory> free_device_memory(const GlContext& ctx);

/// What a run that passed the checks holds and says.
struct Preflight {
  std::shared_ptr<GlContext> context;  ///< the process's context: hold it for the run
  std::vector<std::string> notes;      ///< one line each (e.g. the memory check skipped, and why)
};

/// Runs every refusal of the GPU backend for scene p, in order: the scene, the context, its
/// limits, its fp64 arithmetic, memory.
/// Throws sim::SceneError (exit 2) or GpuError (exit 1) with one line.
Preflight preflight(const sim::SceneParams& p);

}  // namespace shoal::gpu
