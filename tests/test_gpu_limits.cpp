// The GPU backend's device checks that do not depend on the kernels: the fp64 probe (its verdict
// on this driver, its cache, the policy it feeds), the limits preflight (the buffer sizes it
// computes against the buffers the backend really shapes, and the one-line refusals with a fake
// small limit, before the run folder exists) and `shoal devices` (text and JSON). Skips
// (SHOAL_REQUIRE_GPU=1: fails) without a usable GL 4.3 fp64 context; the pure parts always run.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "gpu/diffusion.hpp"
#include "gpu/fp64_probe.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/grid.hpp"
#include "gpu/limits.hpp"
#include "gpu/navigation.hpp"
#include "gpu/zoh_substeps.hpp"
#include "scene/scene.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal;

namespace {

std::string source_dir() {
  const char* e = std::getenv("SHOAL_SOURCE_DIR");
  return e != nullptr ? e : SHOAL_SOURCE_DIR;
}
std::string shoal_binary() {
  const char* e = std::getenv("SHOAL_BINARY");
  return e != nullptr ? e : SHOAL_BINARY;
}

std::string gpu_unavailable() {
  static std::string why;
  static bool tried = false;
  if (!tried) {
    tried = true;
    try {
      gpu::GlContext probe;
    } catch (const gpu::GpuError& e) {
      why = e.what();
    }
  }
  return why;
}

#define SHOAL_NEED_GPU()                                                                         \
  if (const std::string why_ = gpu_unavailable(); !why_.empty()) {                               \
    const char* req = std::getenv("SHOAL_REQUIRE_GPU");                                          \
    if (req != nullptr && std::string(req) == "1") FAIL() << "SHOAL_REQUIRE_GPU=1 but " << why_; \
    GTEST_SKIP() << why_;                                                                        \
  }

// A folder of this test's own under the system's temporary folder, removed when dropped.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag)
      : path(fs::temp_directory_path() / ("shoal_gpu_limits_" + tag + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

sim::SceneParams navigation_scene(std::int64_t n, std::int64_t n_max) {
  sim::SceneParams p = sim::load_scene(source_dir() + "/scenes/thesis/forage_49.toml", {}).params;
  p.fleet.layout = sim::Layout::kLattice;
  p.fleet.count = n;
  p.navigation.enabled = true;
  p.navigation.n_max = n_max;
  return p;
}

std::uint64_t need(const std::vector<gpu::BufferNeed>& all, const std::string& name) {
  for (const auto& b : all)
    if (b.name == name) return b.bytes;
  ADD_FAILURE() << "no buffer named " << name;
  return 0;
}

}  // namespace

// The sizes the preflight computes are the sizes the backend's structs allocate.
TEST(GpuLimits, BufferSizesAreTheBackendsOwn) {
  SHOAL_NEED_GPU();
  gpu::GlContext ctx;
  for (const std::int64_t n : {1, 1025, 4097, 70000}) {
    const sim::SceneParams p = navigation_scene(n, 7);
    ASSERT_EQ(sim::agent_count(p), n);
    const auto all = gpu::device_buffers(p);
    const auto m = static_cast<std::size_t>(n);
    gpu::ZohBuffers zoh;
    zoh.reshape(m);
    EXPECT_EQ(need(all, "plant columns"), zoh.plant.bytes()) << n;
    EXPECT_EQ(need(all, "reference columns"), zoh.reference.bytes()) << n;
    EXPECT_EQ(need(all, "drive columns"), zoh.drive.bytes()) << n;
    EXPECT_EQ(need(all, "input columns"), zoh.inputs.bytes()) << n;
    EXPECT_EQ(need(all, "mode bytes"), zoh.modes.bytes()) << n;
    gpu::GridBuffers grid;
    grid.reshape(m);
    EXPECT_EQ(need(all, "cell list positions"), grid.position.bytes()) << n;
    EXPECT_EQ(need(all, "cell list active bytes"), grid.active.bytes()) << n;
    EXPECT_EQ(need(all, "cell list start table"), grid.start.bytes()) << n;
    EXPECT_EQ(need(all, "cell list entry positions"), grid.entry_pos.bytes()) << n;
    EXPECT_EQ(need(all, "cell list entry ids and cells"), grid.entry_int.bytes()) << n;
    EXPECT_EQ(need(all, "cell list cursors"), grid.cursor.bytes()) << n;
    gpu::NeighborBuffers rows;
    rows.reshape(m, 7);
    EXPECT_EQ(need(all, "neighbour rows"), rows.rows.bytes()) << n;
    EXPECT_EQ(need(all, "neighbour counts"), rows.counts.bytes()) << n;
    gpu::DiffusionBuffers diffusion;
    diffusion.reshape(m, 0, false);
    EXPECT_EQ(need(all, "diffusion estimates"), diffusion.estimate.bytes()) << n;
    EXPECT_EQ(need(all, "diffusion psi"), diffusion.psi.bytes()) << n;
    EXPECT_EQ(need(all, "diffusion velocities"), diffusion.velocity.bytes()) << n;
    gpu::NavigationBuffers nav;
    nav.reshape(m);
    EXPECT_EQ(need(all, "navigation columns"), nav.nav.bytes()) << n;
    EXPECT_EQ(need(all, "predator estimate"), nav.wp_prev.bytes()) << n;
    EXPECT_EQ(need(all, "caught bytes"), nav.caught.bytes()) << n;
  }
}

// The refusals as pure functions: a fleet whose plant columns outgrow the guaranteed 2^27 bytes,
// rows whose index passes 2^32, and too few storage blocks for the navigation kernel.
TEST(GpuLimits, RefusalsNameTheBufferAndTheLimit) {
  gpu::ComputeLimits l;
  l.max_ssbo_bytes = std::int64_t{1} << 27;
  l.max_compute_ssbo_blocks = 16;
  sim::SceneParams p = navigation_scene(1000, 7);
  EXPECT_EQ(gpu::limits_refusal(p, l, "test"), std::nullopt);
  p.fleet.count = 10'000'000;  // plant: 5 x 8 bytes x 1e7 = 400 MB
  auto why = gpu::limits_refusal(p, l, "test renderer");
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("the plant columns need 382 MiB in one storage buffer"), std::string::npos) << *why;
  EXPECT_NE(why->find("GL_MAX_SHADER_STORAGE_BLOCK_SIZE on test renderer"), std::string::npos) << *why;
  l.max_ssbo_bytes = std::int64_t{1} << 40;
  p.fleet.count = 70'000'000;
  p.navigation.n_max = 64;  // 4.48e9 row entries
  why = gpu::limits_refusal(p, l, "test");
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("past the kernels' 32-bit indices"), std::string::npos) << *why;
  p.navigation.n_max = 7;
  p.fleet.count = 310'000'000;  // 1.55e9 plant elements: fine; 2.17e9 row entries: past 2^31
  why = gpu::limits_refusal(p, l, "test");
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("past the 2^31 a GLSL storage block can index"), std::string::npos) << *why;
  p.fleet.count = 1000;
  l.max_compute_ssbo_blocks = 8;  // what GL 4.3 promises
  why = gpu::limits_refusal(p, l, "test");
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("a kernel binds 15 shader storage blocks, more than the 8"), std::string::npos) << *why;
  p.navigation.enabled = false;  // the substep and frame programs bind few
  EXPECT_EQ(gpu::limits_refusal(p, l, "test"), std::nullopt);
  EXPECT_EQ(gpu::max_storage_blocks_bound(true), gpu::kNavigationStorageBlocks);
}

// Through the command line, with the test hooks: exit 1, one line, no run folder.
TEST(GpuLimits, PreflightRefusesPastAFakeLimitBeforeTheFolderExists) {
  SHOAL_NEED_GPU();
  TempDir tmp("refuse");
  const fs::path out = tmp.path / "run";
  for (const std::string& env :
       {std::string(gpu::kFakeMaxSsboBytesEnv) + "=1000", std::string(gpu::kFakeMaxSsboBlocksEnv) + "=8"}) {
    const test::Result r =
        test::sh(env + " " + shoal_binary() + " run " + source_dir() +
                 "/scenes/thesis/forage_49.toml --quiet --no-plots --backend gpu --out " + out.string());
    EXPECT_EQ(r.code, 1) << env << ": " << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << env << ": " << r.out;
    EXPECT_NE(r.out.find(env.find("BYTES") != std::string::npos ? "GL_MAX_SHADER_STORAGE_BLOCK_SIZE"
                                                                : "GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS"),
              std::string::npos)
        << r.out;
    EXPECT_FALSE(fs::exists(out)) << env;
  }
}

// The policy: what refuses, what needs the software division, what passes.
TEST(GpuLimits, Fp64PolicyFromTheVerdict) {
  gpu::Fp64Verdict v;
  v.div_ok = v.sqrt_ok = v.soft_ok = true;
  EXPECT_EQ(gpu::fp64_refusal(v, "r"), std::nullopt);
  EXPECT_FALSE(gpu::needs_soft_division(v));
  v.div_ok = false;
  EXPECT_EQ(gpu::fp64_refusal(v, "r"), std::nullopt);
  EXPECT_TRUE(gpu::needs_soft_division(v));
  v.div_ok = true, v.sqrt_ok = false;
  EXPECT_TRUE(gpu::needs_soft_division(v));
  for (bool gpu::Fp64Verdict::*bad :
       {&gpu::Fp64Verdict::contraction, &gpu::Fp64Verdict::reassociation, &gpu::Fp64Verdict::flushes_subnormals}) {
    gpu::Fp64Verdict w = v;
    w.*bad = true;
    w.first_failure = "a*b+c a=0x1p+0";
    const auto why = gpu::fp64_refusal(w, "some GPU");
    ASSERT_TRUE(why.has_value());
    EXPECT_NE(why->find("some GPU"), std::string::npos) << *why;
    EXPECT_NE(why->find("(a*b+c a=0x1p+0)"), std::string::npos) << *why;
    EXPECT_FALSE(gpu::needs_soft_division(w));
  }
  v.soft_ok = false;  // the remedy itself fails: refuse
  EXPECT_TRUE(gpu::fp64_refusal(v, "r").has_value());
  EXPECT_FALSE(gpu::needs_soft_division(v));
  v.first_failure = "div \"quoted\"";
  const auto back = gpu::verdict_from_json(gpu::verdict_json(v));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(gpu::verdict_json(*back), gpu::verdict_json(v));
  EXPECT_FALSE(gpu::verdict_from_json("{\"key\": 1}").has_value());
  EXPECT_FALSE(gpu::verdict_from_json("not json").has_value());
}

// On this driver: every case bit for bit (llvmpipe computes in IEEE on the CPU), the software
// routines included; the cache is written, read back, and a corrupt one is rewritten.
TEST(GpuLimits, Fp64ProbeVerdictAndCache) {
  SHOAL_NEED_GPU();
  TempDir tmp("cache");
  ::setenv(gpu::kFp64CacheEnv, tmp.path.c_str(), 1);
  gpu::GlContext ctx;
  const gpu::Fp64Verdict v = gpu::run_fp64_probe(ctx);
  std::printf("fp64 probe on %s: %s\n", ctx.renderer().c_str(), gpu::describe_verdict(v).c_str());
  EXPECT_GT(v.div_cases, 15000);
  EXPECT_GT(v.sqrt_cases, 10000);
  EXPECT_GT(v.other_cases, 25000);
  if (ctx.is_software()) {
    EXPECT_TRUE(v.div_ok && v.sqrt_ok && v.soft_ok) << v.first_failure;
    EXPECT_FALSE(v.contraction || v.reassociation || v.flushes_subnormals) << v.first_failure;
    EXPECT_EQ(v.first_failure, "");
  }
  EXPECT_TRUE(v.soft_ok) << v.first_failure;  // on any driver that multiplies and adds in IEEE
  const fs::path file = tmp.path / "fp64_probe.json";
  // fp64_verdict keeps verdicts per process: a fresh process shows the cache at work.
  const auto devices = [&] {
    return test::sh_stdout(std::string(gpu::kFp64CacheEnv) + "=" + tmp.path.string() + " " + shoal_binary() +
                           " devices --json");
  };
  test::Result r = devices();
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(fs::exists(file));
  const nlohmann::json first = nlohmann::json::parse(r.out);
  r = devices();
  ASSERT_EQ(r.code, 0) << r.out;
  bool any_cached = false;
  const nlohmann::json second = nlohmann::json::parse(r.out);
  for (const auto& d : second["devices"])
    if (d.value("fp64", false)) any_cached = any_cached || d["fp64_probe"]["cached"].get<bool>();
  EXPECT_TRUE(any_cached) << r.out;
  { std::ofstream(file, std::ios::trunc) << "{ corrupt"; }
  r = devices();
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream in(file);
  const nlohmann::json rewritten = nlohmann::json::parse(in);  // whole JSON again
  EXPECT_FALSE(rewritten.empty());
  const nlohmann::json third = nlohmann::json::parse(r.out);
  for (const auto& d : third["devices"]) {
    if (!d.value("fp64", false)) continue;
    EXPECT_FALSE(d["fp64_probe"]["cached"].get<bool>()) << d.dump();
  }
  EXPECT_FALSE(first["devices"].empty());
  ::unsetenv(gpu::kFp64CacheEnv);
}

// shoal devices: the EGL devices with their GL strings, limits and the probe, as text and JSON.
TEST(GpuLimits, DevicesCommandListsTheContexts) {
  SHOAL_NEED_GPU();
  TempDir tmp("devices");
  const std::string env = std::string(gpu::kFp64CacheEnv) + "=" + tmp.path.string() + " ";
  const test::Result text = test::sh_stdout(env + shoal_binary() + " devices");
  ASSERT_EQ(text.code, 0) << text.out;
  gpu::GlContext ctx;
  EXPECT_NE(text.out.find(ctx.renderer()), std::string::npos) << text.out;
  // The version by its numbers and the profile by its bit, not by the driver's wording.
  EXPECT_GE(ctx.version_number(), 43) << ctx.version();
  EXPECT_TRUE(ctx.core_profile()) << ctx.version();
  EXPECT_NE(text.out.find("fp64 probe: division"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("limits: storage block"), std::string::npos) << text.out;
  const test::Result json = test::sh_stdout(env + shoal_binary() + " devices --json");
  ASSERT_EQ(json.code, 0) << json.out;
  const nlohmann::json j = nlohmann::json::parse(json.out);
  ASSERT_TRUE(j["devices"].is_array());
  const gpu::EglPlatforms platforms = gpu::egl_platforms();
  EXPECT_EQ(j["devices"].size(), platforms.devices.size() + (platforms.surfaceless ? 1 : 0));
  bool found = false;
  for (const auto& d : j["devices"]) {
    if (!d["usable"].get<bool>()) continue;
    if (d["gl_renderer"] != ctx.renderer()) continue;
    found = true;
    EXPECT_EQ(d["gl_version"], ctx.version());
    EXPECT_EQ(d["limits"]["max_shader_storage_block_size"].get<std::int64_t>(), ctx.limits().max_ssbo_bytes);
    EXPECT_EQ(d["limits"]["storage_blocks_needed"].get<int>(), gpu::kNavigationStorageBlocks);
    ASSERT_TRUE(d["fp64_probe"].is_object()) << d.dump();
    EXPECT_TRUE(d["fp64_probe"]["div_ok"].is_boolean());
    EXPECT_EQ(d["backend_ok"].get<bool>(), d["fp64_probe"]["div_ok"].get<bool>() &&
                                               d["fp64_probe"]["sqrt_ok"].get<bool>() &&
                                               !d["fp64_probe"]["contraction"].get<bool>());
  }
  EXPECT_TRUE(found) << json.out;
}
