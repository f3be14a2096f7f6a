#pragma once
// The fp64 conformance probe: before a run trusts a device's double arithmetic, a few tens of
// thousands of operations on it are compared bit for bit with the host's IEEE 754 results
// (gpu/shaders/fp64_probe.comp). GLSL requires double division and sqrt to be "at least single
// precision" only, and lets a compiler fuse a * b + c or reassociate unless the result is
// `precise`; the kernels are bitwise the CPU's only where none of that happens (docs/gpu.md).
// The verdict is cached per GL renderer and driver version in $XDG_CACHE_HOME/shoal (or
// ~/.cache/shoal), so it costs its milliseconds once per driver.
#include <cstdint>
#include <optional>
#include <string>

namespace shoal::gpu {

class GlContext;

/// Environment variable naming the cache folder instead of $XDG_CACHE_HOME/shoal ("off": no cache).
inline constexpr const char* kFp64CacheEnv = "SHOAL_FP64_PROBE_CACHE";

/// What the probe found.
struct Fp64Verdict {
  bool div_ok = false;              ///< a / b correctly rounded on every case
  bool sqrt_ok = false;             ///< sqrt(a) correctly rounded on every case
  bool contraction = false;         ///< a `precise` a * b + c (or the rounding in a function) came back fused
  bool reassociation = false;       ///< a `precise` (a + b) - b or (r c + 1.5 2^52) - 1.5 2^52 was rewritten
  bool flushes_subnormals = false;  ///< a subnormal operand or result came back as zero (or wrong)
  bool fma_fused = false;           ///< fma() rounds once (informational: the kernels do not call it)
  bool soft_ok = false;             ///< kernels/soft_fp64.hpp on the device matches the host bit for bit
  std::int64_t div_cases = 0, sqrt_cases = 0, other_cases = 0;  ///< cases run per kind
  std::int64_t div_failures = 0, sqrt_failures = 0, other_failures = 0;
  std::string first_failure;  ///< the first mismatch, e.g. "div 0x1p+0 / 0x1.8p+1: device ..., IEEE ..."
  double probe_ms = 0;        ///< compile + run + compare, when it ran (the cached value otherwise)
  bool cached = false;        ///< read from the cache file rather than run now
  std::string key;            ///< GL_RENDERER | GL_VERSION the verdict belongs to
};

/// Runs the probe on the current context of ctx (no cache). Throws GpuError if the probe program
/// cannot be built or run.
Fp64Verdict run_fp64_probe(GlContext& ctx);

/// The verdict for ctx: from this process's memory, else the cache file, else run_fp64_probe (and
/// written to the cache atomically; a corrupt or unreadable cache is ignored and rewritten).
Fp64Verdict fp64_verdict(GlContext& ctx);

/// The refusal the verdict calls for, one line, or nullopt: contraction, reassociation or flushed
/// subnormals break the kernels' bitwise contract with no remedy.
std::optional<std::string> fp64_refusal(const Fp64Verdict& v, const std::string& renderer);

/// True when division or sqrt failed but everything else held: the kernels must then use the
/// correctly rounded software routines (kernels/soft_fp64.hpp).
bool needs_soft_division(const Fp64Verdict& v);

/// The verdict as one JSON object (the cache's and `shoal devices --json`'s format).
std::string verdict_json(const Fp64Verdict& v);
/// Parses verdict_json's output; nullopt for anything malformed.
std::optional<Fp64Verdict> verdict_from_json(const std::string& text);

/// One line for people, e.g. "div ok, sqrt ok, no contraction, ... (61234 cases, 12.3 ms)".
std::string describe_verdict(const Fp64Verdict& v);

}  // namespace shoal::gpu
