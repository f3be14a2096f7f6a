#include "gpu/preflight.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "gpu/fp64_probe.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_backend.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/limits.hpp"
#include "gpu/navigation.hpp"
#include "sim/memory_estimate.hpp"

namespace shoal::gpu {

std::uint64_t estimated_device_bytes(const sim::SceneParams& p) {
  const std::uint64_t n =
      p.fleet.layout == sim::Layout::kList ? p.agents.size() : static_cast<std::uint64_t>(p.fleet.count);
  return n * device_bytes_per_agent(p);
}

namespace {

// MemAvailable of /proc/meminfo in bytes, or 0 when it cannot be read.
std::uint64_t mem_available_bytes() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  std::uint64_t kib = 0;
  std::string unit;
  while (in >> key >> kib >> unit)
    if (key == "MemAvailable:") return kib << 10;
  return 0;
}

std::string mib(std::uint64_t bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

}  // namespace

std::optional<FreeMemory> free_device_memory(const GlContext& ctx) {
  if (const char* fake = std::getenv(kFakeFreeMemoryEnv); fake != nullptr && *fake != '\0') {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(fake, &end, 10);
    if (end == fake || *end != '\0')
      throw GpuError(std::string("gpu: ") + kFakeFreeMemoryEnv + "='" + fake + "' is not a number of MiB");
    return FreeMemory{static_cast<std::uint64_t>(v) << 20, std::string(kFakeFreeMemoryEnv) + " (test hook)"};
  }
  if (const auto info = ctx.memory_info())
    return FreeMemory{static_cast<std::uint64_t>(info->free_kib) << 10, info->source};
  if (ctx.is_software()) {
    if (const std::uint64_t avail = mem_available_bytes(); avail > 0)
      return FreeMemory{avail, "system memory (MemAvailable; " + ctx.renderer() + " keeps buffers there)"};
  }
  return std::nullopt;
}

Preflight preflight(const sim::SceneParams& p) {
  if (const auto why = gpu_backend_refusal(p)) throw sim::SceneError(*why);
  Preflight out;
  out.context = shared_context(ContextNeeds::kCompute);  // GpuError: no GL 4.3 core with fp64
  out.context->make_current();
  if (p.navigation.enabled) check_navigation_limits(*out.context);  // GpuError: a device limit
  // Every buffer, index range and binding count against the context's limits (GpuError, exit 1).
  if (const auto why = limits_refusal(p, effective_limits(out.context->limits()), out.context->renderer()))
    throw GpuError(*why);
  // The device's double arithmetic against the host's, bit for bit (cached per driver).
  const Fp64Verdict fp64 = fp64_verdict(*out.context);
  if (const auto why = fp64_refusal(fp64, out.context->renderer())) throw GpuError(*why);
  if (needs_soft_division(fp64))  // kernels/soft_fp64.hpp is not yet the kernels' division
    throw GpuError("gpu: " + out.context->renderer() +
                   "'s double division or sqrt is not correctly rounded, and the kernels do not use the software "
                   "routines yet (" +
                   fp64.first_failure + ")");
  const std::uint64_t need = estimated_device_bytes(p);
  const auto free = free_device_memory(*out.context);
  if (!free) {
    out.notes.push_back("GPU memory not checked: " + out.context->renderer() +
                        " reports none (no GL_NVX_gpu_memory_info or GL_ATI_meminfo); the fleet needs about " +
                        mib(need));
    return out;
  }
  if (need > free->bytes)
    throw sim::SceneError("scene.backend = \"gpu\": the fleet needs about " + mib(need) +
                          " of GPU memory, more than the " + std::to_string(free->bytes >> 20) + " MiB free on " +
                          out.context->renderer() + " (" + free->source + ")");
  return out;
}

}  // namespace shoal::gpu
