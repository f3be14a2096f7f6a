#include "gpu/devices.hpp"

#include <nlohmann/json.hpp>
#include <sstream>

#include "gpu/gpu_error.hpp"
#include "gpu/limits.hpp"

namespace shoal::gpu {

namespace {

DeviceReport survey(const std::string& choice, const std::string& name) {
  DeviceReport r;
  r.choice = choice;
  r.name = name;
  try {
    GlContext ctx(ContextNeeds::kDraw, choice);
    r.usable = true;
    r.name = ctx.device();
    r.egl_vendor = ctx.egl_vendor(), r.egl_version = ctx.egl_version();
    r.gl_vendor = ctx.vendor(), r.gl_renderer = ctx.renderer(), r.gl_version = ctx.version();
    r.fp64 = ctx.has_fp64();
    r.limits = ctx.limits();
    r.memory = ctx.memory_info();
    if (r.fp64) {
      try {
        r.verdict = fp64_verdict(ctx);
        r.backend_ok = !fp64_refusal(*r.verdict, r.gl_renderer) && !needs_soft_division(*r.verdict);
      } catch (const GpuError& e) {
        r.error = std::string("fp64 probe failed: ") + e.what();
      }
    }
  } catch (const GpuError& e) {
    r.error = e.what();
  }
  return r;
}

}  // namespace

std::vector<DeviceReport> survey_devices() {
  const EglPlatforms platforms = egl_platforms();
  std::vector<DeviceReport> out;
  for (std::size_t i = 0; i < platforms.devices.size(); ++i)
    out.push_back(survey(std::to_string(i), "EGL device " + std::to_string(i) + " (" + platforms.devices[i] + ")"));
  if (platforms.surfaceless) out.push_back(survey("surfaceless", "surfaceless platform"));
  return out;
}

std::string devices_text(const std::vector<DeviceReport>& reports) {
  std::ostringstream o;
  if (reports.empty()) o << "no EGL device and no surfaceless platform\n";
  for (const DeviceReport& r : reports) {
    o << "[" << r.choice << "] " << r.name << "\n";
    if (!r.usable) {
      o << "  no GL 4.3 core context: " << r.error << "\n";
      continue;
    }
    o << "  EGL: " << r.egl_vendor << " " << r.egl_version << "\n";
    o << "  GL: " << r.gl_vendor << ", " << r.gl_renderer << ", " << r.gl_version << "\n";
    o << "  fp64: " << (r.fp64 ? "yes" : "no (GL_ARB_gpu_shader_fp64 missing)") << "\n";
    o << "  limits: storage block " << r.limits.max_ssbo_bytes << " bytes, " << r.limits.max_compute_ssbo_blocks
      << " storage blocks per compute shader (the backend binds up to " << max_storage_blocks_bound(true)
      << "), work groups " << r.limits.max_group_count_x << " x " << r.limits.max_group_count_y << ", offset alignment "
      << r.limits.ssbo_offset_alignment << "\n";
    if (r.memory) o << "  memory: " << (r.memory->free_kib >> 10) << " MiB free (" << r.memory->source << ")\n";
    if (r.verdict) o << "  fp64 probe: " << describe_verdict(*r.verdict) << "\n";
    if (!r.error.empty()) o << "  " << r.error << "\n";
    o << "  GPU backend: " << (r.backend_ok ? "usable" : "not usable") << "\n";
  }
  return o.str();
}

std::string devices_json(const std::vector<DeviceReport>& reports) {
  nlohmann::json list = nlohmann::json::array();
  for (const DeviceReport& r : reports) {
    nlohmann::json d = {{"choice", r.choice}, {"name", r.name}, {"usable", r.usable}, {"error", r.error}};
    if (r.usable) {
      d["egl_vendor"] = r.egl_vendor, d["egl_version"] = r.egl_version;
      d["gl_vendor"] = r.gl_vendor, d["gl_renderer"] = r.gl_renderer, d["gl_version"] = r.gl_version;
      d["fp64"] = r.fp64;
      d["limits"] = {{"max_shader_storage_block_size", r.limits.max_ssbo_bytes},
                     {"max_compute_shader_storage_blocks", r.limits.max_compute_ssbo_blocks},
                     {"max_work_group_count_x", r.limits.max_group_count_x},
                     {"max_work_group_count_y", r.limits.max_group_count_y},
                     {"shader_storage_buffer_offset_alignment", r.limits.ssbo_offset_alignment},
                     {"storage_blocks_needed", max_storage_blocks_bound(true)}};
      d["memory"] = r.memory ? nlohmann::json{{"free_kib", r.memory->free_kib},
                                              {"total_kib", r.memory->total_kib},
                                              {"source", r.memory->source}}
                             : nlohmann::json(nullptr);
      d["fp64_probe"] = r.verdict ? nlohmann::json::parse(verdict_json(*r.verdict)) : nlohmann::json(nullptr);
      d["backend_ok"] = r.backend_ok;
    }
    list.push_back(d);
  }
  const EglPlatforms p = egl_platforms();
  const nlohmann::json j = {{"client_extensions", p.client_extensions},
                            {"can_enumerate", p.can_enumerate},
                            {"surfaceless", p.surfaceless},
                            {"devices", list}};
  return j.dump(2) + "\n";
}

}  // namespace shoal::gpu
