// The GPU compute kernels (gpu/) against their CPU kernels on random inputs, bitwise: workgroup
// boundaries (sizes around multiples of the local size), every mode, rate limits, large turns,
// unwrapped headings, NaN and infinity. Bitwise means the same 64 bits, except that two NaNs count
// as equal whatever their payloads (IEEE leaves NaN payloads to the hardware; a NaN state is a
// flagged error either way). Without a usable GL 4.3 fp64 context every test skips with the
// reason; SHOAL_REQUIRE_GPU=1 makes that a failure instead (CI on llvmpipe sets it).
// Longer than 600 lines because every kernel's check shares the fixtures here (the one context,
// the stress columns, the bitwise comparisons); the shader sources as text are checked apart,
// in tests/test_gpu_shader_sources.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "gpu/diffusion.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/grid.hpp"
#include "gpu/navigation.hpp"
#include "gpu/shader.hpp"
#include "gpu/zoh_substeps.hpp"
#include "kernels/diffusion.hpp"
#include "kernels/grid.hpp"
#include "kernels/integrate.hpp"
#include "kernels/navigation.hpp"
#include "kernels/neighbors.hpp"
#include "kernels/neighbors_reference.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"
#include "kernels_grid_support.hpp"
#include "sim/cpu_backend.hpp"
#include "sim/navigator.hpp"
#include "sim/simulation.hpp"

using namespace shoal;
using namespace shoal::kernels;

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

// One context for the whole binary (creating one costs tens of milliseconds on llvmpipe).
gpu::GlContext* context(std::string& why) {
  static std::unique_ptr<gpu::GlContext> ctx;
  static std::string error;
  static bool tried = false;
  if (!tried) {
    tried = true;
    try {
      ctx = std::make_unique<gpu::GlContext>();
    } catch (const gpu::GpuError& e) {
      error = e.what();
    }
  }
  why = error;
  return ctx.get();
}

#define SHOAL_NEED_GPU()                                                                         \
  std::string why_;                                                                              \
  gpu::GlContext* ctx = context(why_);                                                           \
  if (ctx == nullptr) {                                                                          \
    const char* req = std::getenv("SHOAL_REQUIRE_GPU");                                          \
    if (req != nullptr && std::string(req) == "1") FAIL() << "SHOAL_REQUIRE_GPU=1 but " << why_; \
    GTEST_SKIP() << why_;                                                                        \
  }                                                                                              \
  ctx->make_current()

bool same(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Index of the first entry that differs, or -1.
template <class A, class B>
long first_difference(const A& a, const B& b) {
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!same(a[i], b[i])) return static_cast<long>(i);
  return -1;
}

struct Columns {
  std::vector<double> x, y, th, ct, st, xd, yd, thd, cd, sd, vd, wd, dx, dy, u1, u2, x3;
  std::vector<std::uint8_t> mode, flags;
  explicit Columns(std::size_t n)
      : x(n),
        y(n),
        th(n),
        ct(n),
        st(n),
        xd(n),
        yd(n),
        thd(n),
        cd(n),
        sd(n),
        vd(n),
        wd(n),
        dx(n),
        dy(n),
        u1(n),
        u2(n),
        x3(n),
        mode(n),
        flags(n) {}
  // The stress inputs of tests/test_perf_kernels.cpp: large turn rates (|phi| > 0.78), unwrapped
  // headings, NaN and infinity at a few agents, every mode.
  void stress(std::uint64_t seed) {
    std::mt19937_64 r(seed);
    std::uniform_real_distribution<double> u(-5, 5), a(-3.1, 3.1), s(0.2, 1.5), p(0, 1);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = u(r), y[i] = u(r), th[i] = a(r), xd[i] = x[i] + 0.2 * u(r), yd[i] = y[i] + 0.2 * u(r);
      thd[i] = th[i] + 0.1 * u(r), vd[i] = s(r);
      wd[i] = 0.3 * u(r), dx[i] = 0.1 * u(r), dy[i] = 0.1 * u(r), u1[i] = s(r), u2[i] = 0.1 * u(r), x3[i] = s(r);
      mode[i] = static_cast<std::uint8_t>(i % 3 == 0 ? Mode::kEvade : (i % 17 == 0 ? Mode::kCaptured : Mode::kForage));
      flags[i] = static_cast<std::uint8_t>(i % 29 == 0 ? kFlagNeighborOverflow : 0);
      if (p(r) < 0.05) wd[i] = 200.0 * (p(r) - 0.5);
      if (p(r) < 0.05) th[i] = 40.0 * (p(r) - 0.5);
      if (p(r) < 0.05) thd[i] = 40.0 * (p(r) - 0.5);
      if (p(r) < 0.05) u2[i] = 300.0 * (p(r) - 0.5);
      if (p(r) < 0.01) th[i] = 1.8e5 * (p(r) - 0.5);  // the exact-remainder path of wrap_angle (|theta| < 1e5)
      if (p(r) < 0.002) vd[i] = std::numeric_limits<double>::quiet_NaN();
      if (p(r) < 0.002) xd[i] = std::numeric_limits<double>::infinity();
    }
    for (std::size_t i = 0; i < x.size(); ++i) {
      double sn, cs;
      sincos_poly(th[i], sn, cs);
      ct[i] = cs, st[i] = sn;
      sincos_poly(thd[i], sn, cs);
      cd[i] = cs, sd[i] = sn;
    }
  }
  ZohView zoh_view() { return {x, y, th, ct, st, xd, yd, thd, cd, sd, vd, wd, mode, dx, dy, u1, u2, x3, flags}; }
  // Empty string when every written column matches o, else the first column and agent that differ.
  std::string compare(const Columns& o) const {
    const char* names[] = {"x", "y", "theta", "cos", "sin", "xd", "yd", "thetad", "cosd", "sind", "u1", "u2", "x3"};
    const std::vector<double>* mine[] = {&x, &y, &th, &ct, &st, &xd, &yd, &thd, &cd, &sd, &u1, &u2, &x3};
    const std::vector<double>* theirs[] = {&o.x,   &o.y,  &o.th, &o.ct, &o.st, &o.xd, &o.yd,
                                           &o.thd, &o.cd, &o.sd, &o.u1, &o.u2, &o.x3};
    for (std::size_t c = 0; c < 13; ++c) {
      const long i = first_difference(*mine[c], *theirs[c]);
      if (i >= 0) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "%s[%ld]: %.17g vs %.17g", names[c], i, (*mine[c])[static_cast<std::size_t>(i)],
                      (*theirs[c])[static_cast<std::size_t>(i)]);
        return buf;
      }
    }
    for (std::size_t i = 0; i < flags.size(); ++i)
      if (flags[i] != o.flags[i]) return "flags[" + std::to_string(i) + "]";
    return "";
  }
};

ControlParams stiff_params(bool limits) {
  ControlParams p;
  p.h = 0.01;
  p.limits.enabled = limits;
  p.limits.u1_max = 2.0;
  p.limits.u2_max = 10.0;
  p.limits.du1_max = 5.0;
  p.limits.du2_max = 100.0;
  p.forage.k3 = 60.0;  // large turn rates: phi beyond the polynomial-only range
  p.evade.k1 = 9.0;
  p.gamma2 = 3.0;
  return p;
}

}  // namespace

TEST(GpuContext, IsDesktopGl43WithFp64) {
  SHOAL_NEED_GPU();
  EXPECT_FALSE(ctx->renderer().empty());
  // By the numbers and the profile bit: GL_VERSION's wording is the driver's (NVIDIA names no profile).
  EXPECT_GE(ctx->version_number(), 43) << ctx->version();
  EXPECT_TRUE(ctx->core_profile()) << ctx->version();
  EXPECT_TRUE(ctx->has_extension("GL_ARB_gpu_shader_fp64"));
  EXPECT_GE(ctx->limits().max_compute_ssbo_blocks, 8);
  std::printf("gpu: %s, %s, GL %s\n", ctx->device().c_str(), ctx->renderer().c_str(), ctx->version().c_str());
}

TEST(GpuContext, MemoryInfoIsSaneWherePresent) {
  SHOAL_NEED_GPU();
  const auto info = ctx->memory_info();
  if (!info) {
    EXPECT_FALSE(ctx->has_extension("GL_NVX_gpu_memory_info"));
    EXPECT_FALSE(ctx->has_extension("GL_ATI_meminfo"));
    return;
  }
  EXPECT_GT(info->free_kib, 0) << info->source;
  if (info->total_kib > 0) {
    EXPECT_LE(info->free_kib, info->total_kib) << info->source;
  }
}

TEST(GpuContext, ARefusalIsOneLineNamingTheDevice) {
  SHOAL_NEED_GPU();
  ::setenv(gpu::kEglDeviceEnv, "99", 1);
  try {
    gpu::GlContext other;
    ADD_FAILURE() << "device 99 gave a context";
  } catch (const gpu::GpuError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("SHOAL_EGL_DEVICE=99"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  ::setenv(gpu::kEglDeviceEnv, "x1", 1);
  EXPECT_THROW(gpu::GlContext{}, gpu::GpuError);
  ::unsetenv(gpu::kEglDeviceEnv);
  ctx->make_current();
}

TEST(GpuContext, MesaSurfacelessIsTheFallbackPlatform) {
  SHOAL_NEED_GPU();
  ::setenv(gpu::kEglDeviceEnv, "surfaceless", 1);
  std::string device;
  try {
    gpu::GlContext other;
    device = other.device();
  } catch (const gpu::GpuError& e) {
    device = e.what();
  }
  ::unsetenv(gpu::kEglDeviceEnv);
  ctx->make_current();
  if (device.find("surfaceless") == std::string::npos) FAIL() << device;
  EXPECT_EQ(device, "Mesa surfaceless platform");
}

TEST(GpuShader, ACompileErrorNamesTheFileAndLine) {
  SHOAL_NEED_GPU();
  const std::string text = "#version 430\nlayout(local_size_x = 1) in;\nvoid main() {\n  undeclared_thing = 1;\n}\n";
  try {
    gpu::ComputeProgram::from_text("gpu/shaders/broken.comp", text);
    FAIL() << "a broken shader compiled";
  } catch (const gpu::GpuError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("gpu/shaders/broken.comp:4:"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

TEST(GpuZoh, BitwiseTheCpuKernelOnStressInputs) {
  SHOAL_NEED_GPU();
  gpu::ZohKernel kernel(*ctx);
  for (const bool limits : {false, true})
    for (const bool resync : {true, false})
      for (const int substeps : {1, 7, 30})
        for (const std::size_t n : {std::size_t{1}, std::size_t{127}, std::size_t{128}, std::size_t{129},
                                    std::size_t{1000}, std::size_t{4099}}) {
          const ControlParams p = stiff_params(limits);
          Columns cpu(n), gpu(n);
          cpu.stress(100 + n);
          gpu.stress(100 + n);
          const int want = zoh_substeps_reference_range(p, cpu.zoh_view(), substeps, resync, 0, n);
          const int got = kernel(p, gpu.zoh_view(), substeps, resync);
          EXPECT_EQ(got, want) << "n " << n;
          EXPECT_EQ(gpu.compare(cpu), "")
              << "n " << n << " substeps " << substeps << " limits " << limits << " resync " << resync;
        }
}

TEST(GpuZoh, EqualsTheVectorisedDriverOnAThesisLikeFleet) {
  // Ordinary inputs (no stress): the driver the simulation runs, 30 substeps, one flag-free call.
  SHOAL_NEED_GPU();
  gpu::ZohKernel kernel(*ctx);
  const std::size_t n = 20000;
  Columns cpu(n), gpu(n);
  std::mt19937_64 r(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (Columns* c : {&cpu, &gpu}) {
    c->stress(1);
    for (std::size_t i = 0; i < n; ++i) {  // calm the stress values down again
      c->wd[i] = 0.3 * std::sin(static_cast<double>(i)), c->vd[i] = 0.5, c->xd[i] = c->x[i] + 0.1;
      c->th[i] = kernels::wrap_angle(c->th[i]), c->u2[i] = 0.1;
    }
  }
  ControlParams p;
  p.h = 0.01;
  EXPECT_EQ(zoh_substeps(p, cpu.zoh_view(), 30, true), kernel(p, gpu.zoh_view(), 30, true));
  EXPECT_EQ(gpu.compare(cpu), "");
}

TEST(GpuZoh, ReportsTheFirstFlaggedSubstepAndStopsThatAgent) {
  SHOAL_NEED_GPU();
  gpu::ZohKernel kernel(*ctx);
  const std::size_t n = 300;
  Columns cpu(n), gpu(n);
  for (Columns* c : {&cpu, &gpu}) {
    c->stress(9);
    for (std::size_t i = 0; i < n; ++i) c->vd[i] = 0.5, c->xd[i] = 0.0, c->wd[i] = 0.1;
    c->mode[200] = static_cast<std::uint8_t>(Mode::kForage);
    c->vd[200] = std::numeric_limits<double>::infinity();
  }
  const ControlParams p = stiff_params(false);
  EXPECT_EQ(zoh_substeps_reference_range(p, cpu.zoh_view(), 30, true, 0, n), 0);
  EXPECT_EQ(kernel(p, gpu.zoh_view(), 30, true), 0);
  EXPECT_NE(gpu.flags[200] & kFlagNonFinite, 0);
  EXPECT_EQ(gpu.compare(cpu), "");
}

TEST(GpuZoh, AnArgumentBeyondThePolynomialsIsFlaggedNotSilentlyDifferent) {
  // The CPU's sincos_poly hands |x| >= 1e5 to libm, which the GPU has no copy of: the GPU kernel
  // raises kFlagBeyondPoly for that agent instead of returning other bits.
  SHOAL_NEED_GPU();
  gpu::ZohKernel kernel(*ctx);
  Columns c(3);
  c.stress(3);
  for (std::size_t i = 0; i < 3; ++i) c.flags[i] = 0, c.mode[i] = static_cast<std::uint8_t>(Mode::kForage);
  c.wd[1] = 2e7;  // phi_d = 2e5 rad per substep
  ControlParams p;
  EXPECT_EQ(kernel(p, c.zoh_view(), 5, true), 0);
  EXPECT_EQ(c.flags[0], 0);
  EXPECT_NE(c.flags[1] & kFlagBeyondPoly, 0);
  EXPECT_EQ(c.flags[2], 0);
}

namespace {

// A fleet for the diffusion kernels: random positions (a few on the target, a few NaN), random
// estimates, an active mask with gaps, and brute-force neighbour rows.
struct Fleet {
  std::size_t n, n_max;
  std::vector<double> x, y, wx, wy, psi;  // psi: (x, y) pairs
  std::vector<std::int32_t> rows;
  std::vector<std::uint8_t> count, active;
  Fleet(std::size_t agents, std::size_t row, std::uint64_t seed) : n(agents), n_max(row) {
    std::mt19937_64 r(seed);
    std::uniform_real_distribution<double> u(-30, 30), p(0, 1);
    const double side = 3.0 * std::sqrt(static_cast<double>(n));
    std::uniform_real_distribution<double> pos(0, side);
    for (std::size_t i = 0; i < n; ++i) {
      x.push_back(pos(r)), y.push_back(pos(r)), wx.push_back(u(r)), wy.push_back(u(r));
      active.push_back(p(r) < 0.9 ? 1 : 0);
      if (i % 97 == 5) x[i] = 12.0, y[i] = -4.0;  // on the target: dist = 0
    }
    if (n > 50) x[41] = std::numeric_limits<double>::quiet_NaN();
    psi.assign(2 * n, 0.0);
    rows.assign(n * n_max, -1), count.assign(n, 0);
    if (n_max > 0) neighbors_reference({x, y, active}, 6.0, n_max, rows, count);
  }
};

}  // namespace

TEST(GpuDiffusion, AdaptIsBitwiseTheCpuKernel) {
  SHOAL_NEED_GPU();
  gpu::DiffusionKernels kernels(*ctx);
  for (const std::size_t n : {std::size_t{1}, std::size_t{127}, std::size_t{129}, std::size_t{5000}})
    for (const auto& [nu, nd] : {std::pair{0.05, 0.2}, {0.0, 0.3}, {0.1, 0.0}, {0.0, 0.0}}) {
      Fleet cpu(n, 6, 11 + n), gpu(n, 6, 11 + n);
      const SensingParams p{0x9e3779b97f4a7c15ull + n,
                            1ull << 40 | 3,
                            Stream::kPredatorDirection,
                            Stream::kPredatorDistance,
                            nu,
                            nd,
                            0.8,
                            12.0,
                            -4.0};
      adapt(p, {cpu.x, cpu.y, cpu.wx, cpu.wy, cpu.active, cpu.psi});
      kernels(p, AdaptView{gpu.x, gpu.y, gpu.wx, gpu.wy, gpu.active, gpu.psi});
      EXPECT_EQ(first_difference(cpu.psi, gpu.psi), -1) << "n " << n << " noise " << nu << " " << nd;
    }
}

TEST(GpuDiffusion, NormalsAreBitwiseTheCpuNormals) {
  // Unit noise on both streams, many agents, three seeds and steps (one past 2^32): psi carries
  // the normals of every agent, so every branch of log_poly and sincos_poly is exercised.
  SHOAL_NEED_GPU();
  gpu::DiffusionKernels kernels(*ctx);
  const std::size_t n = 20000;
  Fleet cpu(n, 0, 3), gpu(n, 0, 3);
  for (std::uint64_t step : {0ull, 1ull, 12345678901ull}) {
    const SensingParams p{step * 31 + 1, step, Stream::kFoodDirection, Stream::kFoodDistance, 1.0, 1.0, 1.0, 1.0, 0.0};
    adapt(p, {cpu.x, cpu.y, cpu.wx, cpu.wy, cpu.active, cpu.psi});
    kernels(p, AdaptView{gpu.x, gpu.y, gpu.wx, gpu.wy, gpu.active, gpu.psi});
    EXPECT_EQ(first_difference(cpu.psi, gpu.psi), -1) << step;
  }
}

TEST(GpuDiffusion, GroupAdaptIsBitwiseTheCpuKernel) {
  SHOAL_NEED_GPU();
  gpu::DiffusionKernels kernels(*ctx);
  for (const std::size_t n : {std::size_t{1}, std::size_t{129}, std::size_t{7000}}) {
    std::mt19937_64 r(n);
    std::uniform_real_distribution<double> u(-3, 3);
    std::vector<double> gx(n), gy(n), vx(n), vy(n), cpu_psi(2 * n), gpu_psi(2 * n);
    for (std::size_t i = 0; i < n; ++i) gx[i] = u(r), gy[i] = u(r), vx[i] = u(r), vy[i] = u(r);
    gx[0] = std::numeric_limits<double>::quiet_NaN();
    for (const double mu_v : {0.0, 0.3, 1.0}) {
      group_adapt(mu_v, {gx, gy, vx, vy, cpu_psi});
      kernels(mu_v, GroupAdaptView{gx, gy, vx, vy, gpu_psi});
      EXPECT_EQ(first_difference(cpu_psi, gpu_psi), -1) << n << " " << mu_v;
    }
  }
}

TEST(GpuDiffusion, CombineIsBitwiseTheCpuKernel) {
  SHOAL_NEED_GPU();
  gpu::DiffusionKernels kernels(*ctx);
  for (const Weights w : {Weights::kUniform, Weights::kMetropolis})
    for (const std::size_t n_max : {std::size_t{1}, std::size_t{6}, std::size_t{13}})
      for (const std::size_t n : {std::size_t{1}, std::size_t{128}, std::size_t{3001}}) {
        Fleet cpu(n, n_max, 5 + n), gpu(n, n_max, 5 + n);
        std::mt19937_64 r(n);
        std::uniform_real_distribution<double> u(-30, 30);
        for (std::size_t i = 0; i < 2 * n; ++i) cpu.psi[i] = gpu.psi[i] = u(r);
        combine(w, {cpu.rows, cpu.count, n_max, cpu.active, cpu.psi, cpu.wx, cpu.wy});
        kernels(w, CombineView{gpu.rows, gpu.count, n_max, gpu.active, gpu.psi, gpu.wx, gpu.wy});
        EXPECT_EQ(first_difference(cpu.wx, gpu.wx), -1) << "n " << n << " n_max " << n_max;
        EXPECT_EQ(first_difference(cpu.wy, gpu.wy), -1) << "n " << n << " n_max " << n_max;
      }
}

namespace {

// Point sets for the grid tests: the mixed layout of the CPU grid tests (cell borders, coincident
// points, a crowded cell, far strays, points exactly R apart), plus NaN and infinite positions.
void grid_points(std::uint64_t seed, std::size_t n, std::vector<double>& x, std::vector<double>& y,
                 std::vector<std::uint8_t>& active) {
  test::mixed_points(seed, n, x, y);
  active.assign(n, 1);
  std::mt19937_64 r(seed);
  std::uniform_real_distribution<double> p(0, 1);
  for (std::size_t i = 0; i < n; ++i) {
    if (p(r) < 0.1) active[i] = 0;
    if (i % 1009 == 7) x[i] = std::numeric_limits<double>::quiet_NaN();
    if (i % 1013 == 8) y[i] = -std::numeric_limits<double>::infinity();
  }
}

std::string compare_grid(const kernels::GridView& g, const gpu::GridKernels::HostGrid& h) {
  if (g.ok != h.ok) return "ok differs";
  if (!g.ok) return h.id.empty() ? "" : "a failed GPU grid has entries";  // the CPU view has no table then
  if (!std::equal(g.start.begin(), g.start.end(), h.start.begin(), h.start.end())) return "start differs";
  if (!std::equal(g.id.begin(), g.id.end(), h.id.begin(), h.id.end())) return "id differs";
  if (!std::equal(g.cx.begin(), g.cx.end(), h.cx.begin(), h.cx.end())) return "cx differs";
  if (!std::equal(g.cy.begin(), g.cy.end(), h.cy.begin(), h.cy.end())) return "cy differs";
  for (std::size_t s = 0; s < g.size(); ++s)
    if (!same(g.x[s], h.x[s]) || !same(g.y[s], h.y[s])) return "position of entry " + std::to_string(s) + " differs";
  return "";
}

}  // namespace

TEST(GpuGrid, BuildIsTheCpuCellListEntryForEntry) {
  SHOAL_NEED_GPU();
  gpu::GridKernels kernels(*ctx);
  for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{127}, std::size_t{128}, std::size_t{129},
                              std::size_t{2049}, std::size_t{40000}})
    for (const bool masked : {false, true}) {
      std::vector<double> x, y;
      std::vector<std::uint8_t> active;
      grid_points(21 + n, n, x, y, active);
      if (!masked) active.clear();
      test::GridBuffers cpu(n);
      const kernels::GridView g = cpu.build(6.0, x, y, active);
      for (const bool reverse : {false, true}) {
        kernels.set_reverse_staging(reverse);
        const auto h = kernels.build({6.0}, {x, y, active});
        EXPECT_EQ(compare_grid(g, h), "") << "n " << n << " masked " << masked << " reverse " << reverse;
        EXPECT_EQ(h.id.size(), g.size());
      }
      kernels.set_reverse_staging(false);
    }
}

TEST(GpuGrid, OneCrowdedCellAndAnInvalidCellSize) {
  SHOAL_NEED_GPU();
  gpu::GridKernels kernels(*ctx);
  const std::size_t n = 3000;
  std::vector<double> x(n, 1.5), y(n, 2.5);           // every agent on one point: one bucket, ties everywhere
  for (std::size_t i = 0; i < n; i += 3) x[i] = 6.0;  // and a third on the next cell's edge
  test::GridBuffers cpu(n);
  EXPECT_EQ(compare_grid(cpu.build(6.0, x, y), kernels.build({6.0}, {x, y, {}})), "");
  kernels.set_reverse_staging(true);
  EXPECT_EQ(compare_grid(cpu.build(6.0, x, y), kernels.build({6.0}, {x, y, {}})), "");
  kernels.set_reverse_staging(false);
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN()}) {
    const auto h = kernels.build({bad}, {x, y, {}});
    EXPECT_FALSE(h.ok);
    EXPECT_TRUE(h.id.empty());
    EXPECT_EQ(compare_grid(cpu.build(bad, x, y), h), "");
  }
}

TEST(GpuNeighbors, RowsAreTheCpuRows) {
  SHOAL_NEED_GPU();
  gpu::GridKernels kernels(*ctx);
  for (const std::size_t n : {std::size_t{1}, std::size_t{129}, std::size_t{5000}, std::size_t{30000}})
    for (const std::size_t n_max : {std::size_t{1}, std::size_t{6}, std::size_t{20}})
      for (const double radius : {6.0, 13.0}) {
        std::vector<double> x, y;
        std::vector<std::uint8_t> active;
        grid_points(31 + n, n, x, y, active);
        test::GridBuffers cpu_grid(n);
        const kernels::GridView g = cpu_grid.build(radius, x, y, active);
        std::vector<std::int32_t> cpu_rows(n * n_max, 7), gpu_rows(n * n_max, 7);
        std::vector<std::uint8_t> cpu_count(n, 9), gpu_count(n, 9);
        kernels::neighbors({radius, n_max}, g, {cpu_rows, cpu_count, {}});
        kernels.neighbors({radius, n_max}, radius, {x, y, active}, {gpu_rows, gpu_count, {}});
        EXPECT_EQ(cpu_rows, gpu_rows) << "n " << n << " n_max " << n_max << " radius " << radius;
        EXPECT_EQ(cpu_count, gpu_count) << "n " << n << " n_max " << n_max << " radius " << radius;
      }
}

TEST(GpuNeighbors, TiesAtTheSameDistanceGoByIdAndTheEdgeIsInclusive) {
  SHOAL_NEED_GPU();
  gpu::GridKernels kernels(*ctx);
  // A 12 x 12 lattice of spacing 3 m: every agent has 4 neighbours at exactly 3 m and 4 at 3 sqrt 2,
  // and the lattice straddles cell borders (multiples of 6 m) on every line.
  std::vector<double> x, y;
  for (int i = 0; i < 144; ++i) x.push_back(3.0 * (i % 12) - 18.0), y.push_back(3.0 * (i / 12) - 18.0);
  for (const std::size_t n_max : {std::size_t{3}, std::size_t{6}}) {
    test::GridBuffers cpu_grid(x.size());
    const kernels::GridView g = cpu_grid.build(6.0, x, y);
    std::vector<std::int32_t> cpu_rows(x.size() * n_max), gpu_rows(x.size() * n_max);
    std::vector<std::uint8_t> cpu_count(x.size()), gpu_count(x.size());
    kernels::neighbors({6.0, n_max}, g, {cpu_rows, cpu_count, {}});
    kernels.neighbors({6.0, n_max}, 6.0, {x, y, {}}, {gpu_rows, gpu_count, {}});
    EXPECT_EQ(cpu_rows, gpu_rows);
    EXPECT_EQ(cpu_count, gpu_count);
  }
}

TEST(GpuNeighbors, TheCasesWithoutAQueryMatchTheCpuDriver) {
  SHOAL_NEED_GPU();
  gpu::GridKernels kernels(*ctx);
  std::vector<double> x, y;
  std::vector<std::uint8_t> active;
  grid_points(3, 500, x, y, active);
  for (const auto& [radius, n_max] : {std::pair{-1.0, std::size_t{6}},
                                      {std::nan(""), std::size_t{6}},
                                      {6.0, std::size_t{0}},
                                      {6.0, std::size_t{300}}}) {
    test::GridBuffers cpu_grid(x.size());
    const kernels::GridView g = cpu_grid.build(6.0, x, y, active);
    const std::size_t row = std::min<std::size_t>(n_max, 255);
    std::vector<std::int32_t> cpu_rows(x.size() * row, 7), gpu_rows(x.size() * row, 7);
    std::vector<std::uint8_t> cpu_count(x.size(), 9), gpu_count(x.size(), 9), cpu_flags(x.size(), 0),
        gpu_flags(x.size(), 0);
    kernels::neighbors({radius, n_max}, g, {cpu_rows, cpu_count, cpu_flags});
    kernels.neighbors({radius, n_max}, 6.0, {x, y, active}, {gpu_rows, gpu_count, gpu_flags});
    EXPECT_EQ(cpu_rows, gpu_rows) << radius << " " << n_max;
    EXPECT_EQ(cpu_count, gpu_count) << radius << " " << n_max;
    EXPECT_EQ(cpu_flags, gpu_flags) << radius << " " << n_max;
  }
}

TEST(GpuNearest, IsTheCpuNearestWithIdTieBreak) {
  SHOAL_NEED_GPU();
  gpu::GridKernels kernels(*ctx);
  std::mt19937_64 r(17);
  std::uniform_real_distribution<double> u(-400, 400);
  for (const std::size_t n : {std::size_t{1}, std::size_t{128}, std::size_t{129}, std::size_t{20000}}) {
    std::vector<double> x, y;
    std::vector<std::uint8_t> active;
    grid_points(41 + n, n, x, y, active);
    test::GridBuffers cpu_grid(n);
    const kernels::GridView g = cpu_grid.build(6.0, x, y, active);
    for (int q = 0; q < 20; ++q) {
      const std::size_t pick = static_cast<std::size_t>(q) * 7919 % n;
      // Queries at random places, on agents (distance 0, duplicates tie by id), and NaN.
      const double qx = q % 3 == 0 ? x[pick] : (q == 19 ? std::nan("") : u(r));
      const double qy = q % 3 == 0 ? y[pick] : u(r);
      const std::int32_t exclude = q % 2 == 0 ? static_cast<std::int32_t>(pick) : -1;
      EXPECT_EQ(kernels::nearest(g, qx, qy, exclude), kernels.nearest({x, y, active}, qx, qy, exclude))
          << "n " << n << " q " << q;
    }
  }
  // Every agent on one spot: the smallest active id wins.
  std::vector<double> x(1000, 3.0), y(1000, 3.0);
  std::vector<std::uint8_t> active(1000, 1);
  active[0] = active[1] = 0;
  EXPECT_EQ(kernels.nearest({x, y, active}, 0.0, 0.0), 2);
  EXPECT_EQ(kernels.nearest({x, y, active}, 0.0, 0.0, 2), 3);
}

TEST(GpuChain, ThePerceptionStagesOfAFleetStepStayOnTheDeviceAndMatchTheCpu) {
  // A running fleet of the scale scene (10k agents, predator on): the cell list, the rows, the
  // food and predator diffusion and 30 substeps, chained on the device with no readback between
  // the stages, against the CPU kernels on the same state.
  SHOAL_NEED_GPU();
  sim::Scene scene = scene_file("scale/fleet_10k.toml");
  sim::Simulation simulation(scene);
  for (int i = 0; i < 3; ++i) simulation.step();
  sim::FleetState s = simulation.state();
  const sim::SceneParams& p = scene.params;
  const std::size_t n = s.n, n_max = static_cast<std::size_t>(p.navigation.n_max);
  const double range = p.navigation.range;
  std::vector<std::uint8_t> active(n);
  for (std::size_t i = 0; i < n; ++i) active[i] = s.mode[i] != static_cast<std::uint8_t>(Mode::kCaptured);
  const Weights w = p.navigation.weights;
  const auto seed = static_cast<std::uint64_t>(p.scene.seed);
  const SensingParams food{seed,
                           4,
                           Stream::kFoodDirection,
                           Stream::kFoodDistance,
                           p.sensing.noise_u,
                           p.sensing.noise_d,
                           p.navigation.mu,
                           p.food.x,
                           p.food.y};
  const SensingParams pred{seed,
                           4,
                           Stream::kPredatorDirection,
                           Stream::kPredatorDistance,
                           p.sensing.noise_u,
                           p.sensing.noise_d,
                           p.navigation.mu,
                           s.predator.x,
                           s.predator.y};
  // CPU.
  test::GridBuffers grid(n);
  const GridView g = grid.build(range, {s.x.begin(), s.x.end()}, {s.y.begin(), s.y.end()}, active);
  std::vector<std::int32_t> rows(n * n_max);
  std::vector<std::uint8_t> count(n);
  neighbors({range, n_max}, g, {rows, count, {}});
  std::vector<double> psi(2 * n), wf_x(s.wf_x.begin(), s.wf_x.end()), wf_y(s.wf_y.begin(), s.wf_y.end()),
      wp_x(s.wp_x.begin(), s.wp_x.end()), wp_y(s.wp_y.begin(), s.wp_y.end());
  adapt(food, {s.x, s.y, wf_x, wf_y, active, psi});
  combine(w, {rows, count, n_max, active, psi, wf_x, wf_y});
  adapt(pred, {s.x, s.y, wp_x, wp_y, active, psi});
  combine(w, {rows, count, n_max, active, psi, wp_x, wp_y});
  sim::FleetState cpu_zoh = s;
  const ControlParams cp = sim::control_params(p);
  const int cpu_first = zoh_substeps(cp, cpu_zoh.zoh_view(), 30, true);
  // GPU: one upload, the stages back to back, then the readback.
  gpu::GridKernels gk(*ctx);
  gpu::DiffusionKernels dk(*ctx);
  gpu::ZohKernel zk(*ctx);
  gpu::GridBuffers gb;
  gb.reshape(n);
  gb.position.upload(0, std::span<const double>(s.x)), gb.position.upload(1, std::span<const double>(s.y));
  gb.active.upload_bytes(0, active);
  gpu::NeighborBuffers nb;
  gpu::DiffusionBuffers food_b, pred_b;
  for (gpu::DiffusionBuffers* b : {&food_b, &pred_b}) {
    b->reshape(n, n_max);
    b->position.upload(0, std::span<const double>(s.x)), b->position.upload(1, std::span<const double>(s.y));
    b->active.upload_bytes(0, active);
  }
  food_b.estimate.upload(0, std::span<const double>(s.wf_x)),
      food_b.estimate.upload(1, std::span<const double>(s.wf_y));
  pred_b.estimate.upload(0, std::span<const double>(s.wp_x)),
      pred_b.estimate.upload(1, std::span<const double>(s.wp_y));
  sim::FleetState gpu_zoh = s;
  gpu::ZohBuffers zb;
  zb.upload(gpu_zoh.zoh_view());
  gk.build(range, gb, true);
  ASSERT_TRUE(gk.neighbors({range, n_max}, gb, nb));
  dk.adapt(food, food_b);
  dk.combine(w, food_b, {food_b.position, food_b.active, nb.rows, nb.counts, n_max});
  dk.adapt(pred, pred_b);
  dk.combine(w, pred_b, {pred_b.position, pred_b.active, nb.rows, nb.counts, n_max});
  const int gpu_first = zk.run(cp, zb, 30, true, !gpu_zoh.delta_x.empty());
  std::vector<std::int32_t> gpu_rows(n * n_max);
  std::vector<std::uint8_t> gpu_count(n);
  nb.rows.download(0, std::span<std::int32_t>(gpu_rows));
  nb.counts.download_bytes(0, gpu_count);
  std::vector<double> gx(n), gy(n), hx(n), hy(n);
  food_b.estimate.download(0, std::span<double>(gx)), food_b.estimate.download(1, std::span<double>(gy));
  pred_b.estimate.download(0, std::span<double>(hx)), pred_b.estimate.download(1, std::span<double>(hy));
  zb.download(gpu_zoh.zoh_view());
  // The inputs are a real step's: agents have neighbours, the estimates move, the fleet moves.
  EXPECT_GT(std::count_if(count.begin(), count.end(), [](std::uint8_t c) { return c > 0; }), static_cast<long>(n / 2));
  EXPECT_NE(first_difference(wf_x, s.wf_x), -1);
  EXPECT_NE(first_difference(cpu_zoh.x, s.x), -1);
  EXPECT_EQ(rows, gpu_rows);
  EXPECT_EQ(count, gpu_count);
  EXPECT_EQ(first_difference(wf_x, gx), -1);
  EXPECT_EQ(first_difference(wf_y, gy), -1);
  EXPECT_EQ(first_difference(wp_x, hx), -1);
  EXPECT_EQ(first_difference(wp_y, hy), -1);
  EXPECT_EQ(cpu_first, gpu_first);
  for (const auto& [a, b] : {std::pair{&cpu_zoh.x, &gpu_zoh.x},
                             {&cpu_zoh.y, &gpu_zoh.y},
                             {&cpu_zoh.theta, &gpu_zoh.theta},
                             {&cpu_zoh.xd, &gpu_zoh.xd},
                             {&cpu_zoh.u1, &gpu_zoh.u1},
                             {&cpu_zoh.u2, &gpu_zoh.u2}})
    EXPECT_TRUE(std::equal(a->begin(), a->end(), b->begin(), [](double u, double v) { return same(u, v); }));
  EXPECT_TRUE(std::equal(cpu_zoh.flags.begin(), cpu_zoh.flags.end(), gpu_zoh.flags.begin()));
}

namespace {

// A fleet for the navigation kernel: clusters (so agents have neighbours, edges and reunion
// partners beyond R), strays, coincident pairs, agents on cell borders, every mode, predator
// estimates near some agents (area IV, the hysteresis band, areas II and III), velocities that are
// zero (the heading frame), NaN at a few agents.
sim::FleetState navigation_fleet(std::size_t n, std::uint64_t seed) {
  sim::FleetState s;
  s.resize(n, true);
  std::mt19937_64 r(seed);
  std::uniform_real_distribution<double> u(-1, 1), p(0, 1), a(-3.1, 3.1);
  const double centres[4][2] = {{0, 0}, {40, 5}, {-30, 25}, {12, -60}};
  for (std::size_t i = 0; i < n; ++i) {
    const double* c = centres[i % 4];
    const double spread = i % 11 == 0 ? 60.0 : 12.0;
    s.x[i] = c[0] + spread * u(r), s.y[i] = c[1] + spread * u(r);
    if (i % 23 == 5) s.x[i] = 6.0 * std::round(s.x[i] / 6.0);            // on a cell border (R = 6)
    if (i % 31 == 7 && i > 0) s.x[i] = s.x[i - 1], s.y[i] = s.y[i - 1];  // coincident with the last
    s.theta[i] = a(r);
    s.wf_x[i] = 80 + 10 * u(r), s.wf_y[i] = 70 + 10 * u(r);
    if (i % 13 == 0) s.wf_x[i] = s.x[i] + 5 * u(r), s.wf_y[i] = s.y[i] + 5 * u(r);  // within the softening
    // The predator estimate: on top of some agents (evade), in the band r_p..r_p + margin, within
    // 2 r_p (areas II/III), far.
    const double d = i % 5 == 0 ? 4.0 : (i % 5 == 1 ? 14.0 : (i % 5 == 2 ? 21.0 : 200.0));
    const double phi = a(r);
    s.wp_x[i] = s.x[i] + d * std::cos(phi), s.wp_y[i] = s.y[i] + d * std::sin(phi);
    s.wp_prev_x[i] = s.wp_x[i] - 0.3 * u(r), s.wp_prev_y[i] = s.wp_y[i] - 0.3 * u(r);
    s.vg_x[i] = 0.5 * u(r), s.vg_y[i] = 0.5 * u(r);
    s.v_x[i] = i % 7 == 0 ? 0.0 : u(r), s.v_y[i] = i % 7 == 0 ? 0.0 : u(r);
    s.xd[i] = s.x[i] + u(r), s.yd[i] = s.y[i] + u(r), s.thetad[i] = a(r);
    if (i % 19 == 0) s.thetad[i] = 20.0 * u(r);  // unwrapped: the exact remainder
    s.vd[i] = p(r), s.wd[i] = u(r);
    s.mode[i] = static_cast<std::uint8_t>(i % 3 == 0 ? Mode::kEvade : (i % 17 == 4 ? Mode::kCaptured : Mode::kForage));
    if (p(r) < 0.003) s.wp_x[i] = std::numeric_limits<double>::quiet_NaN();
    if (p(r) < 0.003) s.v_x[i] = std::numeric_limits<double>::quiet_NaN();
  }
  return s;
}

}  // namespace

// gpu/shaders/navigation.comp against kernels::navigation_range: the same rows and cell list in,
// every column the kernel writes out bit for bit, with and without a predator, for each evasion
// choice, on fleets around the work-group size.
TEST(GpuNavigation, BitwiseTheCpuKernelOnStressInputs) {
  SHOAL_NEED_GPU();
  gpu::GridKernels grid_kernels(*ctx);
  gpu::NavigationKernels nav_kernels(*ctx);
  const double range = 6.0;
  const std::size_t n_max = 6;
  int evading = 0, reunions = 0;
  for (const std::size_t n :
       {std::size_t{1}, std::size_t{127}, std::size_t{128}, std::size_t{129}, std::size_t{3001}}) {
    for (int variant = 0; variant < 4; ++variant) {
      NavigationParams p;
      p.predator = variant != 3;
      p.replan = variant != 1;
      p.side_from_truth = variant != 2;
      p.predator_theta = 0.7 + variant;
      sim::FleetState cpu = navigation_fleet(n, 100 * n + static_cast<std::uint64_t>(variant));
      std::vector<std::uint8_t> active(n);
      for (std::size_t i = 0; i < n; ++i) active[i] = cpu.mode[i] != static_cast<std::uint8_t>(Mode::kCaptured);
      std::vector<double> vp_x(n), vp_y(n);
      for (std::size_t i = 0; i < n; ++i)
        vp_x[i] = (cpu.wp_x[i] - cpu.wp_prev_x[i]) * (1.0 / p.dt),
        vp_y[i] = (cpu.wp_y[i] - cpu.wp_prev_y[i]) * (1.0 / p.dt);
      // The device gets the same state.
      gpu::ZohBuffers zb;
      zb.upload(cpu.zoh_view());
      gpu::DiffusionBuffers food, pred, group;
      for (gpu::DiffusionBuffers* b : {&food, &pred, &group}) b->reshape(n, n_max);
      food.estimate.upload(0, std::span<const double>(cpu.wf_x)),
          food.estimate.upload(1, std::span<const double>(cpu.wf_y));
      pred.estimate.upload(0, std::span<const double>(cpu.wp_x)),
          pred.estimate.upload(1, std::span<const double>(cpu.wp_y));
      group.estimate.upload(0, std::span<const double>(cpu.vg_x)),
          group.estimate.upload(1, std::span<const double>(cpu.vg_y));
      group.velocity.upload(0, std::span<const double>(cpu.v_x)),
          group.velocity.upload(1, std::span<const double>(cpu.v_y));
      gpu::NavigationBuffers nb;
      nb.reshape(n);
      nb.nav.upload(0, std::span<const double>(vp_x)), nb.nav.upload(1, std::span<const double>(vp_y));
      nb.nav.upload(2, std::span<const double>(cpu.evade_x0)), nb.nav.upload(3, std::span<const double>(cpu.evade_y0));
      gpu::GridBuffers gb;
      gb.reshape(n);
      gb.position.upload(0, std::span<const double>(cpu.x)), gb.position.upload(1, std::span<const double>(cpu.y));
      gb.active.upload_bytes(0, active);
      grid_kernels.build(range, gb, true);
      gpu::NeighborBuffers rows;
      ASSERT_TRUE(grid_kernels.neighbors({range, n_max}, gb, rows));
      // CPU.
      test::GridBuffers cpu_grid(n);
      const GridView g = build_grid({range}, {cpu.x, cpu.y, active}, cpu_grid.storage());
      std::vector<std::int32_t> nbr(n * n_max);
      std::vector<std::uint8_t> count(n);
      neighbors({range, n_max}, g, {nbr, count, {}});
      const NavigationView v{.x = cpu.x,
                             .y = cpu.y,
                             .theta = cpu.theta,
                             .wf_x = cpu.wf_x,
                             .wf_y = cpu.wf_y,
                             .wp_x = cpu.wp_x,
                             .wp_y = cpu.wp_y,
                             .vp_x = vp_x,
                             .vp_y = vp_y,
                             .vg_x = cpu.vg_x,
                             .vg_y = cpu.vg_y,
                             .neighbors = nbr,
                             .count = count,
                             .n_max = n_max,
                             .grid = g,
                             .v_x = cpu.v_x,
                             .v_y = cpu.v_y,
                             .delta_x = cpu.delta_x,
                             .delta_y = cpu.delta_y,
                             .mode = cpu.mode,
                             .xd = cpu.xd,
                             .yd = cpu.yd,
                             .thetad = cpu.thetad,
                             .vd = cpu.vd,
                             .wd = cpu.wd,
                             .evade_x0 = cpu.evade_x0,
                             .evade_y0 = cpu.evade_y0};
      p.reunion_range = variant == 0 ? 25.0 : 6.0;  // a reunion search past R too
      navigation_range(p, v, 0, n);
      nav_kernels.navigate(p, {zb, food, pred, group, nb, rows, gb});
      // Compare.
      sim::FleetState dev = navigation_fleet(n, 100 * n + static_cast<std::uint64_t>(variant));
      zb.download(dev.zoh_view());
      zb.modes.download_bytes(0, dev.mode);
      zb.drive.download(0, dev.vd), zb.drive.download(1, dev.wd);
      zb.drive.download(2, dev.delta_x), zb.drive.download(3, dev.delta_y);
      group.velocity.download(0, dev.v_x), group.velocity.download(1, dev.v_y);
      nb.nav.download(2, dev.evade_x0), nb.nav.download(3, dev.evade_y0);
      const std::string at = "n " + std::to_string(n) + " variant " + std::to_string(variant);
      for (const auto& [name, a, b] : {std::tuple{"v_x", &cpu.v_x, &dev.v_x},
                                       {"v_y", &cpu.v_y, &dev.v_y},
                                       {"delta_x", &cpu.delta_x, &dev.delta_x},
                                       {"delta_y", &cpu.delta_y, &dev.delta_y},
                                       {"xd", &cpu.xd, &dev.xd},
                                       {"yd", &cpu.yd, &dev.yd},
                                       {"thetad", &cpu.thetad, &dev.thetad},
                                       {"vd", &cpu.vd, &dev.vd},
                                       {"wd", &cpu.wd, &dev.wd},
                                       {"evade_x0", &cpu.evade_x0, &dev.evade_x0},
                                       {"evade_y0", &cpu.evade_y0, &dev.evade_y0}}) {
        const long i = first_difference(*a, *b);
        EXPECT_EQ(i, -1) << at << ": " << name << "[" << i << "] "
                         << (i >= 0 ? std::to_string((*a)[static_cast<std::size_t>(i)]) + " vs " +
                                          std::to_string((*b)[static_cast<std::size_t>(i)])
                                    : "");
      }
      EXPECT_TRUE(cpu.mode == dev.mode) << at;
      EXPECT_TRUE(std::all_of(dev.flags.begin(), dev.flags.end(), [](std::uint8_t f) { return f == 0; })) << at;
      for (std::size_t i = 0; i < n; ++i) {
        evading += cpu.mode[i] == static_cast<std::uint8_t>(Mode::kEvade);
        reunions += cpu.v_x[i] != 0.0 && count[i] < 3;
      }
    }
  }
  // The inputs reached the branches: agents evade, and forage near edges.
  EXPECT_GT(evading, 1000);
  EXPECT_GT(reunions, 100);
}

// The captures kernel against the CPU backend's own routine (sim::capture_agents): the same agents
// caught, counted once, removed when the scene asks; inactive agents are not in the cell list and
// are never caught.
TEST(GpuNavigation, CapturesAreTheCpuCaptures) {
  SHOAL_NEED_GPU();
  gpu::NavigationKernels nav_kernels(*ctx);
  for (const bool remove : {false, true}) {
    const std::size_t n = 2000;
    sim::FleetState s = navigation_fleet(n, 7 + remove);
    std::vector<std::uint8_t> active(n);
    for (std::size_t i = 0; i < n; ++i) {
      active[i] = s.mode[i] != static_cast<std::uint8_t>(Mode::kCaptured);
      s.caught[i] = i % 9 == 0;
    }
    const double qx = s.x[10], qy = s.y[10], radius = 8.0;
    sim::FleetState cpu = s;
    test::GridBuffers cpu_grid(n);
    const GridView g = build_grid({6.0}, {s.x, s.y, active}, cpu_grid.storage());
    sim::SceneParams p;
    p.predator.capture_radius = radius;
    p.predator.remove_captured = remove;
    const std::int64_t cpu_new = sim::capture_agents(p, g, qx, qy, cpu.caught, cpu.mode);
    gpu::ZohBuffers zb;
    zb.upload(s.zoh_view());
    gpu::NavigationBuffers nb;
    nb.reshape(n);
    nb.caught.upload_bytes(0, s.caught);
    gpu::ColumnBuffer act(1, gpu::column_stride((n + 3) / 4), 4);
    act.upload_bytes(0, active);
    EXPECT_EQ(nav_kernels.captures(zb, act, nb, qx, qy, radius, remove), cpu_new);
    EXPECT_GT(cpu_new, 3);
    std::vector<std::uint8_t> caught(n), mode(n);
    nb.caught.download_bytes(0, caught);
    zb.modes.download_bytes(0, mode);
    EXPECT_TRUE(caught == std::vector<std::uint8_t>(cpu.caught.begin(), cpu.caught.end()));
    EXPECT_TRUE(mode == std::vector<std::uint8_t>(cpu.mode.begin(), cpu.mode.end()));
  }
}
