// The GPU backend (scene.backend = "gpu") against the CPU backend: the thesis scenes it runs
// (single_q1..q4) give byte-identical agents.csv and metrics.csv through the command line, the
// same state bits after every call in process (also when the steps are split into calls of a few
// substeps), a checkpoint taken on one backend resumes on the other with the same bits, and the
// scenes it does not run are refused with one line. Skips (SHOAL_REQUIRE_GPU=1: fails) without a
// usable GL 4.3 fp64 context.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "gpu/gl_context.hpp"
#include "gpu/gpu_backend.hpp"
#include "gpu/preflight.hpp"
#include "gpu/gpu_error.hpp"
#include "sim/simulation.hpp"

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
    if (req != nullptr && std::string(req) == "1") FAIL() << "SHOAL_REQUIRE_GPU=1 but " << why_;  \
    GTEST_SKIP() << why_;                                                                        \
  }

struct Result {
  int code;
  std::string out;
};

Result run_cli(const std::string& args) {
  const std::string cmd = shoal_binary() + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool same_bits(const sim::FleetState& a, const sim::FleetState& b) {
  for (const auto& [u, v] : {std::pair{&a.x, &b.x}, {&a.y, &b.y}, {&a.theta, &b.theta}, {&a.xd, &b.xd},
                             {&a.yd, &b.yd}, {&a.thetad, &b.thetad}, {&a.u1, &b.u1}, {&a.u2, &b.u2},
                             {&a.cos_theta, &b.cos_theta}, {&a.sin_theta, &b.sin_theta}})
    if (u->size() != v->size() || std::memcmp(u->data(), v->data(), u->size() * sizeof(double)) != 0) return false;
  return a.flags == b.flags;
}

const char* kScenes[] = {"single_q1", "single_q2", "single_q3", "single_q4"};

}  // namespace

TEST(GpuBackend, ThesisScenesWriteTheCpuBackendsFilesByteForByte) {
  SHOAL_NEED_GPU();
  const fs::path root = fs::temp_directory_path() / ("shoal_gpu_backend_" + std::to_string(::getpid()));
  for (const char* name : kScenes) {
    const std::string scene = source_dir() + "/scenes/thesis/" + name + ".toml";
    for (const char* backend : {"cpu", "gpu"}) {
      const fs::path d = root / name / backend;
      const Result r = run_cli("run " + scene + " --quiet --no-plots --force --out " + d.string() + " --backend " + backend);
      ASSERT_EQ(r.code, 0) << name << " " << backend << ": " << r.out;
      const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
      EXPECT_EQ(j["backend"], backend);
      // run.json says which GL implementation ran the gpu backend (and nothing of the sort for cpu).
      if (std::string(backend) == "gpu") {
        for (const char* key : {"gl_renderer", "gl_version", "gl_vendor", "egl_vendor", "egl_device"}) {
          ASSERT_TRUE(j["backend_device"].contains(key)) << key << " in " << j.dump();
          EXPECT_FALSE(j["backend_device"][key].get<std::string>().empty()) << key;
        }
        EXPECT_NE(j["backend_device"]["gl_version"].get<std::string>().find("Core Profile"), std::string::npos)
            << j["backend_device"].dump();
      } else {
        EXPECT_FALSE(j.contains("backend_device")) << j.dump();
      }
    }
    for (const char* f : {"agents.csv", "metrics.csv"}) {
      const std::string cpu = slurp(root / name / "cpu" / f), gpu = slurp(root / name / "gpu" / f);
      EXPECT_GT(cpu.size(), 1000u) << name << " " << f;
      EXPECT_TRUE(cpu == gpu) << name << " " << f << " differs between --backend cpu and --backend gpu";
    }
  }
  fs::remove_all(root);
}

TEST(GpuBackend, SameBitsAfterEveryCallAndAnySplitOfTheSteps) {
  SHOAL_NEED_GPU();
  for (const char* name : kScenes) {
    sim::Simulation cpu(scene_file(std::string("thesis/") + name + ".toml", {"scene.duration=6"}));
    sim::Simulation gpu(scene_file(std::string("thesis/") + name + ".toml",
                                         {"scene.duration=6", "scene.backend=gpu"}));
    ASSERT_EQ(gpu.backend().name(), "gpu");
    const std::int64_t total = cpu.clock().steps * cpu.clock().substeps;
    for (std::int64_t done = 0; done < total;) {
      // Calls of 7 substeps on the GPU, whole steps on the CPU: compare at the CPU's step ends.
      cpu.step();
      const std::int64_t target = cpu.substep_index();
      while (gpu.substep_index() < target)
        gpu.advance(std::min<std::int64_t>(7, gpu.clock().substeps - gpu.substep_index() % gpu.clock().substeps));
      done = target;
      ASSERT_TRUE(same_bits(cpu.state(), gpu.state())) << name << " at substep " << done;
      const sim::StepMetrics a = cpu.metrics(), b = gpu.metrics();
      ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << name << " metrics at substep " << done;
    }
  }
}

TEST(GpuBackend, ACheckpointResumesOnTheOtherBackendWithTheSameBits) {
  SHOAL_NEED_GPU();
  for (const bool cpu_first : {true, false}) {
    const auto scene = [&](bool gpu_backend) {
      return scene_file("thesis/single_q2.toml",
                              {"scene.duration=9", std::string("scene.backend=") + (gpu_backend ? "gpu" : "cpu")});
    };
    sim::Simulation whole(scene(false));
    sim::Simulation first(scene(!cpu_first));
    for (int i = 0; i < 12; ++i) whole.step(), first.step();
    sim::Simulation second(scene(cpu_first));
    second.restore(first.state(), {}, {}, first.substep_index(), first.captures());
    for (int i = 0; i < 12; ++i) whole.step(), second.step();
    EXPECT_TRUE(same_bits(whole.state(), second.state())) << (cpu_first ? "cpu -> gpu" : "gpu -> cpu");
  }
}

TEST(GpuBackend, ScenesItDoesNotRunAreRefusedWithOneLine) {
  SHOAL_NEED_GPU();
  for (const char* name : {"forage_49", "two_uav", "predator_q1_49"}) {
    const fs::path d = fs::temp_directory_path() / ("shoal_gpu_refuse_" + std::to_string(::getpid()));
    const Result r = run_cli("run " + source_dir() + "/scenes/thesis/" + name +
                           ".toml --quiet --no-plots --force --backend gpu --out " + d.string());
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("scene.backend = \"gpu\" runs scenes with navigation.enabled = false only"), std::string::npos)
        << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    fs::remove_all(d);
  }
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
  const Result r = run_cli("run " + source_dir() + "/scenes/thesis/single_q1.toml --quiet --no-plots --backend gpu --out " +
                           d.string());
  for (const std::string& n : names) ::unsetenv(n.c_str());
  EXPECT_EQ(r.code, code) << env << ": " << r.out;
  for (const std::string& s : says) EXPECT_NE(r.out.find(s), std::string::npos) << env << ": wants '" << s << "' in " << r.out;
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
  expect_refusal(std::string(gpu::kFakeFreeMemoryEnv) + "=0", 2,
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
}

TEST(GpuBackend, VideoFramesAreTheCpuBackendsFrames) {
  SHOAL_NEED_GPU();
  // The renderer draws in the GPU backend's context (gpu::shared_context). With a fixed camera,
  // no trails and colours by mode it draws the agents straight from the state buffers (no
  // readback; run.json counts those frames); otherwise from the readback. Either way the frames
  // of a thesis scene are the CPU backend's, byte for byte (PNG files of the same pixels). No
  // agents.csv and three frames a step: two of every three frames fall where the host copy is
  // stale, so drawing from it instead of the device would show.
  const std::string base = " --set scene.duration=3 --set output.agents=false --set video.frames_per_step=3";
  for (const std::string& how : {std::string(" --set video.camera=fixed --set video.trails=false"), std::string()}) {
    const bool device = !how.empty();
    const fs::path root = fs::temp_directory_path() / ("shoal_gpu_frames_" + std::to_string(::getpid()));
    for (const char* backend : {"cpu", "gpu"}) {
      const fs::path d = root / backend;
      const Result r = run_cli("run " + source_dir() + "/scenes/thesis/single_q3.toml --quiet --no-plots --force" + base +
                               how + " --out " + d.string() + " --frames " + (d / "frames").string() + " --backend " +
                               backend);
      if (r.out.find("this build has no renderer") != std::string::npos) GTEST_SKIP() << r.out;
      ASSERT_EQ(r.code, 0) << backend << ": " << r.out;
    }
    std::size_t frames = 0;
    std::set<std::string> distinct;
    for (const auto& e : fs::directory_iterator(root / "cpu" / "frames")) {
      const fs::path other = root / "gpu" / "frames" / e.path().filename();
      ASSERT_TRUE(fs::exists(other)) << other;
      const std::string cpu = slurp(e.path());
      EXPECT_TRUE(cpu == slurp(other)) << e.path().filename() << " differs between the backends (device " << device << ")";
      distinct.insert(cpu);
      ++frames;
    }
    EXPECT_GE(frames, 20u);
    EXPECT_EQ(distinct.size(), frames) << "the agent should move from frame to frame";
    const auto j = nlohmann::json::parse(std::ifstream(root / "gpu" / "run.json"));
    EXPECT_EQ(j["backend_device"]["frames_drawn_from_device"], device ? std::to_string(frames) : "0") << how;
    fs::remove_all(root);
  }
}
