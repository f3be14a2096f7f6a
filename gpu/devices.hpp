#pragma once
// What `shoal devices` reports: every EGL device and platform this process can open, and for each
// the GL strings, fp64 support, the limits the backend sizes itself by and the fp64 probe's
// verdict (gpu/fp64_probe.hpp), or why no context could be made there.
#include <optional>
#include <string>
#include <vector>

#include "gpu/fp64_probe.hpp"
#include "gpu/gl_context.hpp"

namespace shoal::gpu {

/// One EGL device (or the surfaceless platform) as `shoal devices` saw it.
struct DeviceReport {
  std::string choice;   ///< what SHOAL_EGL_DEVICE takes to pick it: "0", "1", ..., "surfaceless"
  std::string name;     ///< GlContext::device(), or the EGL device's extension before a context
  bool usable = false;  ///< a GL 4.3 core context was made
  std::string error;    ///< why not, when !usable
  std::string egl_vendor, egl_version, gl_vendor, gl_renderer, gl_version;
  bool fp64 = false;
  ComputeLimits limits;
  std::optional<MemoryInfo> memory;
  std::optional<Fp64Verdict> verdict;  ///< where fp64 is present
  bool backend_ok = false;             ///< fp64 and a verdict with neither a refusal nor soft division needed
};

/// Opens a context on each EGL device and on the surfaceless platform in turn (never two at once)
/// and reports it. Runs the fp64 probe on each context with fp64 (cached per driver).
std::vector<DeviceReport> survey_devices();

/// The reports as text for people, and as one JSON document (an object: "client_extensions",
/// "devices": [...]) for scripts.
std::string devices_text(const std::vector<DeviceReport>& reports);
std::string devices_json(const std::vector<DeviceReport>& reports);

}  // namespace shoal::gpu
