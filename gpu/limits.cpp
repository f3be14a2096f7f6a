#include "gpu/limits.hpp"

#include <algorithm>
#include <cstdlib>
#include <regex>
#include <set>
#include <sstream>
#include <string_view>

#include "gpu/buffer.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/shader.hpp"
#include "kernels/fleet_summary.hpp"
#include "kernels/grid.hpp"
#include "kernels/parallel.hpp"

namespace shoal::gpu {

namespace {

std::uint64_t agents_of(const sim::SceneParams& p) { return static_cast<std::uint64_t>(sim::agent_count(p)); }

// A non-negative integer from the environment, or nullopt when unset; GpuError when malformed.
std::optional<std::uint64_t> env_number(const char* name) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return std::nullopt;
  char* end = nullptr;
  const unsigned long long x = std::strtoull(v, &end, 10);
  if (end == v || *end != '\0') throw GpuError(std::string("gpu: ") + name + "='" + v + "' is not a number");
  return x;
}

std::string mib(std::uint64_t bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

}  // namespace

std::vector<BufferNeed> device_buffers(const sim::SceneParams& p) {
  const std::uint64_t n = agents_of(p);
  const std::uint64_t s = column_stride(n), w = column_stride((n + 3) / 4);
  std::vector<BufferNeed> out;
  const auto add = [&](const char* name, std::uint64_t columns, std::uint64_t stride, std::uint64_t elem) {
    out.push_back({name, columns * stride * elem, columns * stride});
  };
  // The substep kernel's (gpu/zoh_substeps.cpp).
  add("plant columns", 5, s, 8);
  add("reference columns", 5, s, 8);
  add("drive columns", 4, s, 8);
  add("input columns", 3, s, 8);
  add("mode bytes", 1, w, 4);
  add("flag bytes", 1, w, 4);
  const std::uint64_t blocks = kernels::block_count(n, kernels::kSummaryBlock);
  add("fleet summary partials", 1, (blocks + 1) * 21, 8);  // gpu_backend.cpp's summarize
  if (!p.navigation.enabled) return out;
  const std::uint64_t table = kernels::grid_sizes(n).table;
  const auto n_max = static_cast<std::uint64_t>(std::max<std::int64_t>(p.navigation.n_max, 0));
  // The cell list (gpu/grid.cpp), the rows, the diffusions' own columns (gpu/diffusion.cpp, inputs
  // shared), the navigation's (gpu/navigation.cpp) and the metrics' (gpu/gpu_backend.cpp).
  add("cell list positions", 2, s, 8);
  add("cell list active bytes", 1, w, 4);
  add("cell list start table", 1, column_stride(table + 1), 4);
  add("cell list entry positions", 2, s, 8);
  add("cell list entry ids and cells", 3, s, 4);
  add("cell list cursors", 1, column_stride(table), 4);
  add("neighbour rows", 1, column_stride(n * n_max), 4);
  add("neighbour counts", 1, w, 4);
  add("diffusion estimates", 2, s, 8);
  add("diffusion psi", 2, s, 8);
  add("diffusion velocities", 2, s, 8);
  add("navigation columns", 4, s, 8);
  add("predator estimate", 2, s, 8);
  add("caught bytes", 1, w, 4);
  add("metrics union-find", 1, s, 4);
  add("metrics entry pairs", 2, s, 8);
  const std::uint64_t parts = 2 * kernels::block_count(n) * 20;  // agent blocks + entry blocks (entries <= n)
  add("metrics partials", 1, column_stride(parts), 8);
  return out;
}

namespace {

// The lines of `text` that the preprocessor keeps with NAVIGATION defined as `navigation`: the
// `#if NAVIGATION` / `#if !NAVIGATION` blocks (and their #else) are decided, every other
// conditional block is kept whole (so a count errs high, never low).
std::string kept_lines(const std::string& text, bool navigation) {
  struct Level {
    bool known, taken, parent;
  };
  std::vector<Level> stack;
  const auto active = [&] {
    return stack.empty() || (stack.back().parent && (!stack.back().known || stack.back().taken));
  };
  std::istringstream in(text);
  std::string out, line;
  while (std::getline(in, line)) {
    std::string t = line.substr(std::min(line.find_first_not_of(" \t"), line.size()));
    if (t.rfind("#if", 0) == 0) {
      const bool parent = active();
      if (t == "#if NAVIGATION")
        stack.push_back({true, navigation, parent});
      else if (t == "#if !NAVIGATION")
        stack.push_back({true, !navigation, parent});
      else
        stack.push_back({false, true, parent});
      continue;
    }
    if (t.rfind("#else", 0) == 0 && !stack.empty()) {
      if (stack.back().known) stack.back().taken = !stack.back().taken;
      continue;
    }
    if (t.rfind("#endif", 0) == 0 && !stack.empty()) {
      stack.pop_back();
      continue;
    }
    if (active()) out += line + "\n";
  }
  return out;
}

}  // namespace

int max_storage_blocks_bound(bool navigation) {
  static const auto count = [](bool nav) {
    static const std::set<std::string_view> plain = {"zoh_substeps.comp",     "frame_instances.comp",
                                                     "first_non_finite.comp", "first_flag.comp",
                                                     "fleet_summary.comp",    "density_splat.comp"};
    static const std::regex block_re(
        R"re(layout\s*\(([^)]*)\)\s*(?:(?:readonly|writeonly|restrict|coherent|volatile)\s+)*buffer\b)re");
    static const std::regex binding_re(R"re(binding\s*=\s*([0-9]+))re");
    int best = 0;
    for (const ShaderSource& s : embedded_shaders()) {
      const std::string_view name(s.name);
      if (name.size() < 5 || name.substr(name.size() - 5) != ".comp") continue;
      const std::string_view file = name.substr(name.rfind('/') + 1);
      if (!nav && plain.count(file) == 0) continue;
      std::vector<std::string> files;
      const std::string text = kept_lines(preprocess(std::string(file), {}, files), nav);
      std::set<int> bindings;
      for (auto it = std::sregex_iterator(text.begin(), text.end(), block_re); it != std::sregex_iterator(); ++it) {
        const std::string layout = (*it)[1].str();
        std::smatch m;
        bindings.insert(std::regex_search(layout, m, binding_re) ? std::stoi(m[1].str())
                                                                 : -1 - static_cast<int>(it->position()));
      }
      best = std::max(best, static_cast<int>(bindings.size()));
    }
    return best;
  };
  static const int with_navigation = count(true), without = count(false);
  return navigation ? with_navigation : without;
}

ComputeLimits effective_limits(const ComputeLimits& device) {
  ComputeLimits l = device;
  if (const auto v = env_number(kFakeMaxSsboBytesEnv)) l.max_ssbo_bytes = static_cast<std::int64_t>(*v);
  if (const auto v = env_number(kFakeMaxSsboBlocksEnv)) l.max_compute_ssbo_blocks = static_cast<int>(*v);
  return l;
}

std::optional<std::string> limits_refusal(const sim::SceneParams& p, const ComputeLimits& limits,
                                          const std::string& renderer) {
  const std::string head = "scene.backend = \"gpu\": ";
  const std::uint64_t n = agents_of(p);
  if (p.navigation.enabled &&
      n * static_cast<std::uint64_t>(std::max<std::int64_t>(p.navigation.n_max, 0)) >= (1ull << 32))
    return head + "fleet.count x navigation.n_max = " + std::to_string(n * p.navigation.n_max) +
           " neighbour-row entries, past the kernels' 32-bit indices (2^32)";
  for (const BufferNeed& b : device_buffers(p)) {
    if (b.elements >= (1ull << 31))
      return head + "the " + b.name + " hold " + std::to_string(b.elements) +
             " elements, past the 2^31 a GLSL storage block can index";
    if (b.bytes > static_cast<std::uint64_t>(std::max<std::int64_t>(limits.max_ssbo_bytes, 0)))
      return head + "the " + b.name + " need " + mib(b.bytes) + " in one storage buffer, more than the " +
             std::to_string(limits.max_ssbo_bytes) + " bytes of GL_MAX_SHADER_STORAGE_BLOCK_SIZE on " + renderer;
  }
  const int blocks = max_storage_blocks_bound(p.navigation.enabled);
  if (blocks > limits.max_compute_ssbo_blocks)
    return head + "a kernel binds " + std::to_string(blocks) + " shader storage blocks, more than the " +
           std::to_string(limits.max_compute_ssbo_blocks) + " of GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS on " + renderer;
  return std::nullopt;
}

}  // namespace shoal::gpu
