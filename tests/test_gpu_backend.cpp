// The GPU backend (scene.backend = "gpu") against the CPU backend: every thesis scene and two
// 10,000-agent fleets give byte-identical agents.csv, metrics.csv and predator.csv through the command line, the
// same state bits after every call in process (also when the steps are split into calls of a few
// substeps), a checkpoint taken on one backend resumes on the other with the same bits, and the
// scenes it does not run are refused with one line. Skips (SHOAL_REQUIRE_GPU=1: fails) without a
// usable GL 4.3 fp64 context. Over 600 lines on purpose: the cases share one GL context and the
// CLI-run and file-comparison helpers at the top.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <ranges>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>

#include "gpu/gl_context.hpp"
#include "gpu/gpu_backend.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/preflight.hpp"
#include "sim/fleet_state.hpp"
#include "sim/simulation.hpp"
#include "sim/state_hash.hpp"
#if defined(SHOAL_TEST_RENDER)
#include "render/density.hpp"
#endif
#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal;

namespace {

// The source tree and the CLI: compiled in, or from SHOAL_SOURCE_DIR / SHOAL_BINARY when set (the
// device check runs these tests from a packed folder on another machine).
[[maybe_unused]] std::string source_dir() {
  const char* e = std::getenv("SHOAL_SOURCE_DIR");
  return e != nullptr ? e : SHOAL_SOURCE_DIR;
}
[[maybe_unused]] std::string shoal_binary() {
  const char* e = std::getenv("SHOAL_BINARY");
  return e != nullptr ? e : SHOAL_BINARY;
}
[[maybe_unused]] sim::Scene scene_file(const std::string& rel, const std::vector<std::string>& sets = {}) {
  return sim::load_scene(source_dir() + "/scenes/" + rel, sets);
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
  gpu::register_gpu_backend();                                                                   \
  if (const std::string why_ = gpu_unavailable(); !why_.empty()) {                               \
    const char* req = std::getenv("SHOAL_REQUIRE_GPU");                                          \
    if (req != nullptr && std::string(req) == "1") FAIL() << "SHOAL_REQUIRE_GPU=1 but " << why_; \
    GTEST_SKIP() << why_;                                                                        \
  }

using test::Result;
using test::slurp;

// The CLI of this build, or SHOAL_BINARY's (the device check's pack).
Result run_cli(const std::string& args) { return test::sh(shoal_binary() + " " + args); }

// The first column (registry order) whose bits differ, or "" when every column and the predator
// are equal. NaNs compare by their bits too (a NaN in the state is a flagged error anyway).
std::string first_different_column(const sim::FleetState& a, const sim::FleetState& b) {
  std::vector<std::pair<std::string, std::string>> bytes_a, bytes_b;
  auto collect = [](const sim::FleetState& s, std::vector<std::pair<std::string, std::string>>& out) {
    sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, const auto& col) {
      out.emplace_back(std::string(c.name),
                       std::string(reinterpret_cast<const char*>(col.data()), col.size() * sizeof(*col.data())));
    });
  };
  collect(a, bytes_a), collect(b, bytes_b);
  for (std::size_t i = 0; i < bytes_a.size(); ++i)
    if (bytes_a[i].second != bytes_b[i].second) return bytes_a[i].first;
  const sim::PredatorState &p = a.predator, &q = b.predator;
  const double pa[] = {p.x, p.y, p.theta, p.xd, p.yd, p.thetad, p.vd, p.wd, p.u1, p.u2, p.wn_x, p.wn_y};
  const double qa[] = {q.x, q.y, q.theta, q.xd, q.yd, q.thetad, q.vd, q.wd, q.u1, q.u2, q.wn_x, q.wn_y};
  if (std::memcmp(pa, qa, sizeof pa) != 0 || p.target != q.target || p.active != q.active) return "predator";
  return "";
}

// Every thesis scene: without navigation (s6.1), two UAVs, the 49-agent fleet foraging, and with
// the predator from the first and the third quadrant.
const char* kScenes[] = {"single_q1", "single_q2", "single_q3",      "single_q4",
                         "two_uav",   "forage_49", "predator_q1_49", "predator_q3_49"};

}  // namespace

TEST(GpuBackend, ThesisScenesWriteTheCpuBackendsFilesByteForByte) {
  SHOAL_NEED_GPU();
  const fs::path root = fs::temp_directory_path() / ("shoal_gpu_backend_" + std::to_string(::getpid()));
  for (const char* name : kScenes) {
    const std::string scene = source_dir() + "/scenes/thesis/" + name + ".toml";
    for (const char* backend : {"cpu", "gpu"}) {
      const fs::path d = root / name / backend;
      const Result r =
          run_cli("run " + scene + " --quiet --no-plots --force --out " + d.string() + " --backend " + backend);
      ASSERT_EQ(r.code, 0) << name << " " << backend << ": " << r.out;
      const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
      EXPECT_EQ(j["backend"], backend);
      // run.json says which GL implementation ran the gpu backend (and nothing of the sort for cpu).
      if (std::string(backend) == "gpu") {
        for (const char* key : {"gl_renderer", "gl_version", "gl_version_number", "gl_profile", "gl_vendor",
                                "egl_vendor", "egl_device"}) {
          ASSERT_TRUE(j["backend_device"].contains(key)) << key << " in " << j.dump();
          EXPECT_FALSE(j["backend_device"][key].get<std::string>().empty()) << key;
        }
        // By the numbers and the profile bit, not GL_VERSION's wording (NVIDIA's names no profile).
        EXPECT_GE(std::stoi(j["backend_device"]["gl_version_number"].get<std::string>()), 43)
            << j["backend_device"].dump();
        EXPECT_EQ(j["backend_device"]["gl_profile"], "core") << j["backend_device"].dump();
      } else {
        EXPECT_FALSE(j.contains("backend_device")) << j.dump();
      }
    }
    for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"}) {
      if (!fs::exists(root / name / "cpu" / f)) continue;
      const std::string cpu = slurp(root / name / "cpu" / f), gpu = slurp(root / name / "gpu" / f);
      EXPECT_GT(cpu.size(), 1000u) << name << " " << f;
      EXPECT_TRUE(cpu == gpu) << name << " " << f << " differs between --backend cpu and --backend gpu";
    }
  }
  fs::remove_all(root);
}

// Fleets past the thesis: 10,000 agents with a predator (fleet_10k), and swarm_10k, where the
// predator catches and removes agents; rows every 5 steps.
TEST(GpuBackend, TenThousandAgentFleetsWriteTheCpuBackendsFilesByteForByte) {
  SHOAL_NEED_GPU();
  const fs::path root = fs::temp_directory_path() / ("shoal_gpu_fleet_" + std::to_string(::getpid()));
  for (const char* scene : {"scale/fleet_10k", "showcase/swarm_10k"}) {
    const std::string name = fs::path(scene).filename().string();
    for (const char* backend : {"cpu", "gpu"}) {
      const fs::path d = root / name / backend;
      const Result r =
          run_cli("run " + source_dir() + "/scenes/" + scene + ".toml --quiet --no-plots --force --out " + d.string() +
                  " --backend " + backend + " --set scene.duration=24 --set output.agents=true --set output.every=5");
      ASSERT_EQ(r.code, 0) << name << " " << backend << ": " << r.out;
    }
    for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"}) {
      const std::string cpu = slurp(root / name / "cpu" / f), gpu = slurp(root / name / "gpu" / f);
      EXPECT_GT(cpu.size(), 1000u) << name << " " << f;
      EXPECT_TRUE(cpu == gpu) << name << " " << f << " differs between --backend cpu and --backend gpu";
    }
    if (name == "swarm_10k") {  // the predator caught someone: captures on the GPU were exercised
      std::istringstream rows(slurp(root / name / "gpu" / "metrics.csv"));
      std::string header, line, last;
      std::getline(rows, header);
      while (std::getline(rows, line)) last = line;
      EXPECT_NE(last.find(','), std::string::npos);
      std::vector<std::string> h, v;
      for (std::istringstream a(header); std::getline(a, line, ',');) h.push_back(line);
      for (std::istringstream a(last); std::getline(a, line, ',');) v.push_back(line);
      const auto at = std::find(h.begin(), h.end(), "captures") - h.begin();
      ASSERT_LT(static_cast<std::size_t>(at), v.size());
      EXPECT_GT(std::stoi(v[static_cast<std::size_t>(at)]), 0) << last;
    }
  }
  fs::remove_all(root);
}

TEST(GpuBackend, SameBitsAfterEveryCallAndAnySplitOfTheSteps) {
  SHOAL_NEED_GPU();
  for (const char* name : kScenes) {
    sim::Simulation cpu(scene_file(std::string("thesis/") + name + ".toml", {"scene.duration=6"}));
    sim::Simulation gpu(scene_file(std::string("thesis/") + name + ".toml", {"scene.duration=6", "scene.backend=gpu"}));
    ASSERT_EQ(gpu.backend().name(), "gpu");
    const std::int64_t total = cpu.clock().steps * cpu.clock().substeps;
    for (std::int64_t done = 0; done < total;) {
      // Calls of 7 substeps on the GPU, whole steps on the CPU: compare at the CPU's step ends.
      cpu.step();
      const std::int64_t target = cpu.substep_index();
      while (gpu.substep_index() < target)
        gpu.advance(std::min<std::int64_t>(7, gpu.clock().substeps - gpu.substep_index() % gpu.clock().substeps));
      done = target;
      ASSERT_EQ(first_different_column(cpu.state(), gpu.state()), "") << name << " at substep " << done;
      ASSERT_TRUE(std::ranges::equal(cpu.neighbors(), gpu.neighbors())) << name << " rows at substep " << done;
      const sim::StepMetrics a = cpu.metrics(), b = gpu.metrics();
      ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << name << " metrics at substep " << done;
    }
  }
}

TEST(GpuBackend, ACheckpointResumesOnTheOtherBackendWithTheSameBits) {
  SHOAL_NEED_GPU();
  for (const char* name : {"single_q2", "predator_q1_49"}) {
    for (const bool cpu_first : {true, false}) {
      const auto scene = [&](bool gpu_backend) {
        return scene_file(std::string("thesis/") + name + ".toml",
                          {"scene.duration=30", std::string("scene.backend=") + (gpu_backend ? "gpu" : "cpu")});
      };
      sim::Simulation whole(scene(false));
      sim::Simulation first(scene(!cpu_first));
      for (int i = 0; i < 40; ++i) whole.step(), first.step();
      sim::Simulation second(scene(cpu_first));
      const sim::NeighborLists rows = first.backend().neighbors();
      second.restore(first.state(), rows.ids, rows.counts, first.substep_index(), first.captures());
      for (int i = 0; i < 40; ++i) whole.step(), second.step();
      EXPECT_EQ(first_different_column(whole.state(), second.state()), "")
          << name << (cpu_first ? " cpu -> gpu" : " gpu -> cpu");
    }
  }
}

// The pinned state hashes of tests/pinned_hashes.txt (the CPU backend's, on 1, 2 and 7 threads)
// are the GPU backend's too.
TEST(GpuBackend, PinnedHashesAreTheCpuBackendsHashes) {
  SHOAL_NEED_GPU();
  std::ifstream in(source_dir() + "/tests/pinned_hashes.txt");
  ASSERT_TRUE(in.good()) << source_dir() + "/tests/pinned_hashes.txt";
  int pins = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    std::string scene, hex;
    std::int64_t steps = 0;
    f >> scene >> steps >> hex;
    sim::Simulation s(sim::load_scene(source_dir() + "/scenes/" + scene, {"scene.backend=gpu"}));
    ASSERT_EQ(s.backend().name(), "gpu");
    for (std::int64_t i = 0; i < steps && s.step_index() < s.scene().steps(); ++i) s.step();
    EXPECT_EQ(sim::state_hash(s.state()), std::strtoull(hex.c_str(), nullptr, 16)) << scene;
    ++pins;
  }
  EXPECT_GE(pins, 7);
}

// The numerical guard and the flag check run on the device (one value read back per step); when
// they find something the report is the CPU backend's: the same agent, column and value.
TEST(GpuBackend, TheGuardAndTheFlagCheckOnTheDeviceReportWhatTheCpuReports) {
  SHOAL_NEED_GPU();
  for (const char* name : {"single_q1", "predator_q1_49"}) {
    sim::Simulation cpu(scene_file(std::string("thesis/") + name + ".toml"));
    sim::Simulation gpu(scene_file(std::string("thesis/") + name + ".toml", {"scene.backend=gpu"}));
    for (int i = 0; i < 3; ++i) cpu.step(), gpu.step();
    EXPECT_FALSE(gpu.backend().first_non_finite().has_value());
    EXPECT_FALSE(gpu.backend().first_flag().has_value());
    const sim::FleetState clean = cpu.state();
    const sim::NeighborLists rows = cpu.backend().neighbors();
    std::vector<std::int32_t> ids(rows.ids.begin(), rows.ids.end());
    std::vector<std::uint8_t> counts(rows.counts.begin(), rows.counts.end());
    const std::size_t last = clean.n - 1;
    int checked = 0;
    sim::FleetState::for_each_column(clean, [&](const sim::ColumnInfo& c, const auto& col) {
      if constexpr (std::is_same_v<typename std::decay_t<decltype(col)>::value_type, double>) {
        if (col.empty()) return;
        sim::FleetState bad = clean;
        sim::FleetState::for_each_column(bad, [&](const sim::ColumnInfo& d, auto& target) {
          if constexpr (std::is_same_v<typename std::decay_t<decltype(target)>::value_type, double>)
            if (d.name == c.name) target[last] = std::numeric_limits<double>::infinity();
        });
        // A step on the bad state (the kernels may flag it and stop, the same way on both): then
        // the host mirror is stale and the device's guard must find what the CPU's finds.
        bool gpu_threw = false, cpu_threw = false;
        gpu.restore(bad, ids, counts, gpu.substep_index(), gpu.captures());
        try {
          gpu.step();
        } catch (const sim::SimulationError&) {
          gpu_threw = true;
        }
        cpu.restore(bad, ids, counts, cpu.substep_index(), cpu.captures());
        try {
          cpu.step();
        } catch (const sim::SimulationError&) {
          cpu_threw = true;
        }
        EXPECT_EQ(gpu_threw, cpu_threw) << name << " " << c.name;
        const auto g = gpu.backend().first_non_finite(), h = cpu.backend().first_non_finite();
        ASSERT_EQ(g.has_value(), h.has_value()) << name << " " << c.name;
        if (h) {
          EXPECT_EQ(g->column, h->column) << name << " " << c.name;
          EXPECT_EQ(g->agent, h->agent) << name << " " << c.name;
          ++checked;
        }
      }
    });
    EXPECT_GE(checked, 10) << name;
    // A raised flag: the lowest flagged agent and its bits.
    sim::FleetState flagged = clean;
    flagged.flags[last] = 4;
    gpu.restore(flagged, ids, counts, gpu.substep_index(), gpu.captures());
    gpu.backend().advance(1, false);
    const auto f = gpu.backend().first_flag();
    ASSERT_TRUE(f.has_value()) << name;
    EXPECT_EQ(f->agent, last);
  }
}

// The same through the command line: a run interrupted (SIGINT) on one backend and continued
// with `shoal resume --backend` on the other writes the uninterrupted CPU run's files.
TEST(GpuBackend, ResumeBackendContinuesOnTheOtherBackendThroughTheCli) {
  SHOAL_NEED_GPU();
  const fs::path root = fs::temp_directory_path() / ("shoal_gpu_resume_cli_" + std::to_string(::getpid()));
  const std::string scene = source_dir() + "/scenes/thesis/predator_q1_49.toml";
  const std::string common = " --quiet --no-plots --set scene.duration=900";
  const Result whole = run_cli("run " + scene + common + " --force --out " + (root / "whole").string());
  ASSERT_EQ(whole.code, 0) << whole.out;
  for (const auto& [first, second] : {std::pair{"gpu", "cpu"}, {"cpu", "gpu"}}) {
    const fs::path d = root / (std::string(first) + "_then_" + second);
    const pid_t pid = test::spawn({shoal_binary(), "run", scene, "--quiet", "--no-plots", "--set", "scene.duration=900",
                                   "--checkpoint-every", "20", "--backend", first, "--out", d.string()},
                                  d.string() + ".log");
    ASSERT_TRUE(test::wait_for(pid, d / "checkpoint.bin")) << slurp(d.string() + ".log");
    kill(pid, SIGINT);
    ASSERT_EQ(test::wait_exit(pid), 130) << slurp(d.string() + ".log");
    const Result r = run_cli("resume " + d.string() + " --quiet --no-plots --backend " + second);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(nlohmann::json::parse(std::ifstream(d / "run.json"))["backend"], second);
    for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"})
      EXPECT_TRUE(slurp(root / "whole" / f) == slurp(d / f)) << first << " then " << second << ": " << f;
    fs::remove(d.string() + ".log");
  }
  fs::remove_all(root);
}

TEST(GpuBackend, ScenesItDoesNotRunAreRefusedWithOneLine) {
  SHOAL_NEED_GPU();
  const fs::path d = fs::temp_directory_path() / ("shoal_gpu_refuse_" + std::to_string(::getpid()));
  const Result r = run_cli("run " + source_dir() + "/scenes/thesis/predator_q1_49.toml --quiet --no-plots --force " +
                           "--backend gpu --set scene.integrator=rk4 --out " + d.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("scene.backend = \"gpu\" runs scenes with scene.integrator = \"zoh\" only"), std::string::npos)
      << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(fs::exists(d));
  fs::remove_all(d);
}

namespace {

// A refused run: exit code, one line, and the folder it would have written never made.
void expect_refusal(const std::string& env, int code, const std::vector<std::string>& says) {
  const fs::path d = fs::temp_directory_path() / ("shoal_gpu_preflight_" + std::to_string(::getpid()));
  fs::remove_all(d);
  std::vector<std::string> names;  // "A=1 B=2": set for the child only
  std::istringstream words(env);
  for (std::string w; words >> w;) {
    const std::size_t eq = w.find('=');
    names.push_back(w.substr(0, eq));
    ::setenv(names.back().c_str(), w.substr(eq + 1).c_str(), 1);
  }
  const Result r = run_cli("run " + source_dir() +
                           "/scenes/thesis/single_q1.toml --quiet --no-plots --backend gpu --out " + d.string());
  for (const std::string& n : names) ::unsetenv(n.c_str());
  EXPECT_EQ(r.code, code) << env << ": " << r.out;
  for (const std::string& s : says)
    EXPECT_NE(r.out.find(s), std::string::npos) << env << ": wants '" << s << "' in " << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << env << ": " << r.out;
  EXPECT_FALSE(fs::exists(d)) << env << ": the refused run made its folder";
  fs::remove_all(d);
}

}  // namespace

TEST(GpuBackend, NoSuchEglDeviceIsRefusedBeforeTheRunStarts) {
  SHOAL_NEED_GPU();
  expect_refusal("SHOAL_EGL_DEVICE=99", 1, {"SHOAL_EGL_DEVICE=99", "EGL device(s) found"});
}

// Mesa's MESA_GL_VERSION_OVERRIDE / MESA_EXTENSION_OVERRIDE stand in for a GPU without GL 4.3 or
// fp64; other drivers (the device check's NVIDIA) ignore them, so there these tests skip.
bool mesa_driver() {
  const auto ctx = gpu::shared_context(gpu::ContextNeeds::kCompute);
  return ctx->version().find("Mesa") != std::string::npos;
}

TEST(GpuBackend, NoGl43ContextIsRefusedNamingTheDevicesTried) {
  SHOAL_NEED_GPU();
  if (!mesa_driver()) GTEST_SKIP() << "needs Mesa's version override";
  // Mesa's own override caps the version llvmpipe offers: no 4.3 core context on any device.
  expect_refusal("MESA_GL_VERSION_OVERRIDE=3.3", 1,
                 {"no usable OpenGL 4.3 core context with fp64", "EGL device 0", "Mesa surfaceless platform"});
}

TEST(GpuBackend, NoFp64IsRefusedNamingTheDevicesTried) {
  SHOAL_NEED_GPU();
  if (!mesa_driver()) GTEST_SKIP() << "needs Mesa's extension override";
  // Mesa's extension override hides GL_ARB_gpu_shader_fp64 while the version stays 4.3.
  expect_refusal("MESA_GL_VERSION_OVERRIDE=4.3 MESA_EXTENSION_OVERRIDE=-GL_ARB_gpu_shader_fp64", 1,
                 {"lacks GL_ARB_gpu_shader_fp64", "EGL device 0"});
}

TEST(GpuBackend, TooLittleGpuMemoryIsRefusedWithTheEstimateAndWhatIsFree) {
  SHOAL_NEED_GPU();
  // The test hook stands in for GL_NVX_gpu_memory_info / GL_ATI_meminfo (llvmpipe has neither).
  expect_refusal(
      std::string(gpu::kFakeFreeMemoryEnv) + "=0", 2,
      {"the fleet needs about 1 MiB of GPU memory, more than the 0 MiB free on", "(SHOAL_GPU_FREE_MIB (test hook))"});
  // On llvmpipe the check uses the system's available memory: a thesis scene fits.
  sim::SceneParams p = scene_file("thesis/single_q1.toml").params;
  const std::string why_not = gpu_unavailable();
  ASSERT_TRUE(why_not.empty()) << why_not;
  const gpu::Preflight ok = gpu::preflight(p);
  ASSERT_NE(ok.context, nullptr);
  if (ok.context->is_software()) {
    EXPECT_TRUE(ok.notes.empty()) << ok.notes.front();
    const auto free = gpu::free_device_memory(*ok.context);
    ASSERT_TRUE(free.has_value());
    EXPECT_NE(free->source.find("MemAvailable"), std::string::npos) << free->source;
  }
  EXPECT_GT(gpu::estimated_device_bytes(p), 0u);
  // The navigation buffers (cell list, rows, diffusions) are counted: a navigating fleet needs
  // several hundred bytes an agent on the device.
  const sim::SceneParams nav = scene_file("scale/fleet_10k.toml").params;
  ok.context->make_current();
  EXPECT_GT(gpu::device_bytes_per_agent(nav), 2 * gpu::device_bytes_per_agent(p));
  EXPECT_GT(gpu::estimated_device_bytes(nav), 10000u * 400u);
}

TEST(GpuBackend, VideoFramesAreTheCpuBackendsFrames) {
  SHOAL_NEED_GPU();
  // The renderer draws in the GPU backend's context (gpu::shared_context). Darts coloured by mode
  // come straight from the state buffers, with every camera: the fixed one, and the fit, follow
  // and action cameras from the summary the device computes (no readback; run.json counts those
  // frames), and so does the density field (splatted on the device). Trails (the default) need
  // the columns here: those frames are read back. Either way
  // the frames of a thesis scene are the CPU backend's, byte for byte (PNG files of the same
  // pixels). No agents.csv and three frames a step: two of every three frames fall where the host
  // copy is stale, so drawing from it instead of the device would show.
  // predator_q1_49: the modes and the poses come from the navigating device state.
  const std::string base = " --set scene.duration=3 --set output.agents=false --set video.frames_per_step=3";
  const std::string plain = " --set video.trails=false --set video.links=false --set video.camera=";
  for (const char* scene : {"single_q3", "predator_q1_49"})
    for (const std::string& how : {plain + "fixed", plain + "fit", plain + "follow", plain + "action", std::string(),
                                   std::string(" --set video.color_by=speed --set video.links=true"),
                                   std::string(" --set video.color_by=tracking_error --set video.trails=false"),
                                   std::string(" --set video.color_by=food_estimate_error --set video.draw=density")}) {
      const bool device = how.rfind(plain, 0) == 0;                        // the others read the columns they need back
      const bool density = how.find("draw=density") != std::string::npos;  // splatted on the device
      const fs::path root = fs::temp_directory_path() / ("shoal_gpu_frames_" + std::to_string(::getpid()));
      for (const char* backend : {"cpu", "gpu"}) {
        const fs::path d = root / backend;
        const Result r =
            run_cli("run " + source_dir() + "/scenes/thesis/" + scene + ".toml --quiet --no-plots --force" + base +
                    how + " --out " + d.string() + " --frames " + (d / "frames").string() + " --backend " + backend);
        if (r.out.find("this build has no renderer") != std::string::npos) GTEST_SKIP() << r.out;
        ASSERT_EQ(r.code, 0) << backend << ": " << r.out;
      }
      std::size_t frames = 0;
      std::set<std::string> distinct;
      for (const auto& e : fs::directory_iterator(root / "cpu" / "frames")) {
        const fs::path other = root / "gpu" / "frames" / e.path().filename();
        ASSERT_TRUE(fs::exists(other)) << other;
        const std::string cpu = slurp(e.path());
        EXPECT_TRUE(cpu == slurp(other)) << scene << " " << e.path().filename() << " differs between the backends ("
                                         << how << ")";
        distinct.insert(cpu);
        ++frames;
      }
      EXPECT_GE(frames, 20u);
      EXPECT_EQ(distinct.size(), frames) << "the agent should move from frame to frame";
      const auto j = nlohmann::json::parse(std::ifstream(root / "gpu" / "run.json"));
      EXPECT_EQ(j["backend_device"]["frames_drawn_from_device"], device ? std::to_string(frames) : "0") << scene << how;
      EXPECT_EQ(j["backend_device"]["density_fields_on_device"], density ? std::to_string(frames) : "0")
          << scene << how;
      fs::remove_all(root);
    }
}

// The cameras' summary (counts, boxes, sums of kernels/fleet_summary.hpp) computed on the device
// is sim::summarize's bit for bit: fleets around the block size, agents in every mode, ties of
// +0 and -0, NaN positions (never in a box), with and without a predator.
TEST(GpuBackend, TheCamerasSummaryOnTheDeviceIsTheHostsBitForBit) {
  SHOAL_NEED_GPU();
  for (const int n : {1, 255, 256, 257, 3001}) {
    sim::Simulation gpu(scene_file("scale/fleet_10k.toml", {"fleet.count=" + std::to_string(n), "scene.backend=gpu"}));
    sim::FleetState s = gpu.state();
    std::mt19937_64 rng(static_cast<std::uint64_t>(n));
    std::uniform_real_distribution<double> pos(-500.0, 500.0);
    for (std::size_t i = 0; i < s.n; ++i) {
      s.x[i] = pos(rng);
      s.y[i] = pos(rng);
      if (i % 97 == 5) s.x[i] = std::numeric_limits<double>::quiet_NaN();
      if (i % 89 == 7) s.x[i] = (i % 2 == 0) ? 0.0 : -0.0;
      s.mode[i] = static_cast<std::uint8_t>(rng() % 3);
    }
    if (n == 257)
      for (auto& m : s.mode) m = 2;  // every agent captured: the camera frames them all
    const sim::NeighborLists rows = gpu.backend().neighbors();
    gpu.restore(s, rows.ids, rows.counts, gpu.substep_index(), 0);
    const sim::DeviceAgents* device = gpu.backend().device_agents();
    ASSERT_NE(device, nullptr);
    for (const bool predator : {false, true}) {
      sim::FrameView f = gpu.frame();
      f.has_predator = predator;
      f.predator_x = s.x[s.n / 2] + 3.0, f.predator_y = s.y[s.n / 2];
      const kernels::SummaryPart want = sim::summarize(f);
      const kernels::SummaryPart got =
          device->summarize(predator, f.predator_x, f.predator_y, sim::interest_near2(f.r_p));
      EXPECT_EQ(std::memcmp(&want, &got, sizeof want), 0) << n << " agents, predator " << predator;
      EXPECT_EQ(want.forage + want.evade + want.captured, static_cast<double>(n));
    }
  }
}

// Rows are read back asynchronously: the snapshot is copied on the device when it is taken and
// lands while the backend steps on; it holds that instant's rows, the CPU backend's, and the
// state goes on with the same bits.
TEST(GpuBackend, ARowSnapshotHoldsItsInstantWhileTheBackendStepsOn) {
  SHOAL_NEED_GPU();
  for (const bool estimates : {false, true}) {
    sim::Simulation cpu(scene_file("thesis/predator_q1_49.toml", {"scene.duration=30"}));
    sim::Simulation gpu(scene_file("thesis/predator_q1_49.toml", {"scene.duration=30", "scene.backend=gpu"}));
    for (int round = 0; round < 3; ++round) {  // the second and third reuse the client buffer
      for (int i = 0; i < 4; ++i) cpu.step(), gpu.step();
      const sim::RowNeeds needs{.agents = true, .estimates = estimates};
      const sim::RowSnapshot& want = cpu.backend().snapshot_rows(cpu.step_index(), cpu.time(), needs);
      const sim::RowSnapshot& got = gpu.backend().snapshot_rows(gpu.step_index(), gpu.time(), needs);
      gpu.step(), gpu.step();  // the device's columns change before the snapshot is finished
      gpu.backend().finish_snapshots();
      ASSERT_EQ(got.ready.wait_for(std::chrono::seconds(0)), std::future_status::ready);
      ASSERT_EQ(got.n, want.n);
      EXPECT_EQ(got.step, want.step);
      for (std::size_t c = 0; c < sim::RowSnapshot::kColumns; ++c) {
        ASSERT_EQ(got.col[c].size(), want.col[c].size()) << "column " << c;
        EXPECT_EQ(std::memcmp(got.col[c].data(), want.col[c].data(), want.col[c].size_bytes()), 0)
            << "column " << c << " round " << round;
      }
      EXPECT_TRUE(std::ranges::equal(got.mode, want.mode));
      EXPECT_EQ(std::memcmp(&got.predator.x, &want.predator.x, sizeof(double)), 0);
      cpu.step(), cpu.step();
      ASSERT_EQ(first_different_column(cpu.state(), gpu.state()), "") << "round " << round;
    }
    const auto d = gpu.backend().describe();
    EXPECT_TRUE(std::ranges::find(d, std::pair<std::string, std::string>{"rows_read_back_asynchronously", "3"}) !=
                d.end());
  }
}

// The metrics on the device (gpu/shaders/metrics.comp: the CPU's blocks, the per-agent terms of
// kernels/metrics_agent.hpp, a union-find over grid entries) give cpu_metrics' row bit for bit:
// fleets around the block size of 2048, clusters (many pairs, several components), captured
// agents (skipped as queries, still partners in the last step's cell list), random neighbour
// rows, a predator among the agents. NaN fields compare as NaN (no payload is promised).
TEST(GpuBackend, MetricsOnTheDeviceAreTheCpusBitForBit) {
  SHOAL_NEED_GPU();
  for (const int n : {1, 2047, 2049, 4097}) {
    const std::vector<std::string> sets = {"fleet.count=" + std::to_string(n)};
    sim::Simulation cpu(scene_file("scale/fleet_10k.toml", sets));
    std::vector<std::string> gpu_sets = sets;
    gpu_sets.push_back("scene.backend=gpu");
    sim::Simulation gpu(scene_file("scale/fleet_10k.toml", gpu_sets));
    sim::FleetState s = cpu.state();
    std::mt19937_64 rng(static_cast<std::uint64_t>(n) + 11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double range = cpu.scene().params.navigation.range;
    for (std::size_t i = 0; i < s.n; ++i) {
      const double cx = 50.0 * range * static_cast<double>(rng() % 5),
                   cy = 30.0 * range * static_cast<double>(rng() % 3);
      s.x[i] = cx + 6.0 * range * u(rng);
      s.y[i] = cy + 6.0 * range * u(rng);
      s.theta[i] = 20.0 * (u(rng) - 0.5);
      s.u1[i] = u(rng) - 0.2;
      s.xd[i] = s.x[i] + u(rng) - 0.5, s.yd[i] = s.y[i] + u(rng) - 0.5, s.thetad[i] = s.theta[i] + u(rng) - 0.5;
      s.mode[i] = static_cast<std::uint8_t>(rng() % 7 == 0 ? 2 : rng() % 3 == 0 ? 1 : 0);
    }
    s.predator.active = true;
    s.predator.x = s.x[s.n / 2], s.predator.y = s.y[s.n / 2] + 1.0;
    const std::size_t n_max = static_cast<std::size_t>(cpu.scene().params.navigation.n_max);
    std::vector<std::int32_t> rows(s.n * n_max, -1);
    std::vector<std::uint8_t> counts(s.n, 0);
    for (std::size_t i = 0; i < s.n; ++i) {
      counts[i] = static_cast<std::uint8_t>(rng() % (n_max + 1));
      for (std::size_t j = 0; j < counts[i]; ++j) rows[i * n_max + j] = static_cast<std::int32_t>(rng() % s.n);
    }
    cpu.restore(s, rows, counts, 0, 0);
    gpu.restore(s, rows, counts, 0, 0);
    const sim::StepMetrics a = cpu.metrics(), b = gpu.metrics();
    const auto same = [](double x, double y) {
      return std::memcmp(&x, &y, sizeof x) == 0 || (std::isnan(x) && std::isnan(y));
    };
    const double fa[] = {a.centroid_food_dist, a.reach_fraction,    a.min_pair_dist, a.spacing_error, a.spacing_in_band,
                         a.polarization,       a.min_predator_dist, a.rms_zx,        a.rms_zy,        a.rms_ztheta};
    const double fb[] = {b.centroid_food_dist, b.reach_fraction,    b.min_pair_dist, b.spacing_error, b.spacing_in_band,
                         b.polarization,       b.min_predator_dist, b.rms_zx,        b.rms_zy,        b.rms_ztheta};
    for (std::size_t k = 0; k < std::size(fa); ++k)
      EXPECT_TRUE(same(fa[k], fb[k])) << n << " agents, field " << k << ": " << fa[k] << " vs " << fb[k];
    EXPECT_EQ(a.close_pairs, b.close_pairs) << n;
    EXPECT_EQ(a.components, b.components) << n;
    EXPECT_EQ(a.forage, b.forage);
    EXPECT_EQ(a.evade, b.evade);
    EXPECT_EQ(a.captured, b.captured);
    if (n > 2) {
      EXPECT_GT(a.components, 1) << "the clusters should make several components";
    }
    const auto d = gpu.backend().describe();
    EXPECT_TRUE(std::ranges::find(d, std::pair<std::string, std::string>{"metrics_on_device", "1"}) != d.end()) << n;
  }
}

#if defined(SHOAL_TEST_RENDER)
// The density field's fixed-point sums splatted on the device are render::splat_sums' integers:
// fleets of 1 to 70,000 agents, many in one cell (so the low words wrap), agents on cell edges
// and off screen, NaN, captured agents (not drawn), cells of 2 and 7 px.
TEST(GpuBackend, TheDensityFieldOnTheDeviceIsTheHostsSums) {
  SHOAL_NEED_GPU();
  for (const int n : {1, 3001, 70000}) {
    sim::Simulation gpu(scene_file("scale/fleet_10k.toml", {"fleet.count=" + std::to_string(n), "scene.backend=gpu"}));
    sim::FleetState s = gpu.state();
    std::mt19937_64 rng(static_cast<std::uint64_t>(n) + 3);
    std::uniform_real_distribution<double> u(-120.0, 120.0);
    for (std::size_t i = 0; i < s.n; ++i) {
      s.x[i] = u(rng), s.y[i] = u(rng);
      if (i % 5 == 0) s.x[i] = 10.0, s.y[i] = -5.0;  // a crowd in one cell: the low word wraps
      if (i % 11 == 1) s.x[i] = std::round(s.x[i]);  // on cell edges
      if (i % 97 == 3) s.y[i] = std::numeric_limits<double>::quiet_NaN();
      s.mode[i] = static_cast<std::uint8_t>(i % 13 == 0 ? 2 : i % 3);
    }
    const sim::NeighborLists rows = gpu.backend().neighbors();
    gpu.restore(s, rows.ids, rows.counts, 0, 0);
    const sim::DeviceAgents* device = gpu.backend().device_agents();
    ASSERT_NE(device, nullptr);
    const sim::FrameView f = gpu.frame();
    for (const int cell_px : {2, 7}) {
      const render::PixelMap m{1280, 720, 3.0, -2.0, 4.0};
      const render::DensityGrid g = render::density_grid_for(m, cell_px);
      const std::vector<std::uint64_t> want = render::splat_sums(f, m, g);
      const std::vector<std::uint64_t> got =
          device->splat_density(m.cx, m.cy, m.ppm, 0.5 * m.width, 0.5 * m.height, 1.0 / g.cell_px, g.cols, g.rows);
      ASSERT_EQ(got.size(), want.size());
      EXPECT_TRUE(got == want) << n << " agents, cells of " << cell_px << " px";
      if (n == 70000) {
        EXPECT_GT(*std::max_element(want.begin(), want.end()), std::uint64_t{1} << 32);
      }
    }
  }
}
#endif
