// sim/metrics.cpp against a plain O(N^2) recomputation of docs/model.md s9 on running fleets (counts,
// components and the minimum pair distance exactly; the float sums to rounding), and bitwise the
// same on 1, 2 and 7 threads.
#include <gtest/gtest.h>
#include <omp.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "kernels/types.hpp"
#include "sim/grid_buffers.hpp"
#include "sim/metrics.hpp"
#include "sim/output_schema.hpp"
#include "sim/simulation.hpp"
#include "sim/state_hash.hpp"
#include "support.hpp"

using namespace shoal;

namespace {

struct Plain {
  std::int64_t close = 0, components = 0, forage = 0, evade = 0, captured = 0;
  double min_pair = NAN, spacing = NAN, polarization = NAN, rms_zx = NAN, rms_ztheta = NAN, centroid = NAN;
};

std::int32_t root(std::vector<std::int32_t>& p, std::int32_t a) {
  while (p[a] != a) a = p[a] = p[p[a]];
  return a;
}

// The definitions, written out with libm and a double loop.
Plain plain_metrics(const sim::Simulation& sim, const std::vector<std::uint8_t>& in_grid) {
  const sim::FleetState& s = sim.state();
  const sim::SceneParams& p = sim.scene().params;
  const double r2 = p.navigation.range * p.navigation.range;
  const double safety2 = p.metrics.safety_distance * p.metrics.safety_distance;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  Plain m;
  std::vector<std::int32_t> parent(s.n);
  std::iota(parent.begin(), parent.end(), 0);
  double min2 = INFINITY, sp = 0, vx = 0, vy = 0, vs = 0, zx2 = 0, zt2 = 0, cx = 0, cy = 0;
  std::int64_t pairs = 0, active = 0;
  const auto nb = sim.neighbors();
  const std::size_t stride = nb.size() / s.n;
  for (std::size_t i = 0; i < s.n; ++i) {
    if (s.mode[i] == captured) {
      ++m.captured;
      continue;
    }
    ++active;
    (s.mode[i] == static_cast<std::uint8_t>(kernels::Mode::kEvade) ? m.evade : m.forage) += 1;
    cx += s.x[i];
    cy += s.y[i];
    vx += s.u1[i] * std::cos(s.theta[i]);
    vy += s.u1[i] * std::sin(s.theta[i]);
    vs += std::fabs(s.u1[i]);
    const double zx = std::cos(s.theta[i]) * (s.xd[i] - s.x[i]) + std::sin(s.theta[i]) * (s.yd[i] - s.y[i]);
    zx2 += zx * zx;
    const double zt = kernels::wrap_angle(s.thetad[i] - s.theta[i]);
    zt2 += zt * zt;
    for (std::size_t j = 0; j < stride && nb[i * stride + j] >= 0; ++j) {
      const auto l = static_cast<std::size_t>(nb[i * stride + j]);
      sp += std::fabs(std::hypot(s.x[l] - s.x[i], s.y[l] - s.y[i]) - p.navigation.spacing);
      ++pairs;
    }
    for (std::size_t j = i + 1; j < s.n; ++j) {
      // The grid holds the agents active at the last navigation step (captured ones included).
      if (!in_grid[j]) continue;
      const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], d2 = dx * dx + dy * dy;
      if (d2 >= r2) continue;
      min2 = std::min(min2, d2);
      if (d2 < safety2) ++m.close;
      parent[root(parent, static_cast<std::int32_t>(i))] = root(parent, static_cast<std::int32_t>(j));
    }
  }
  for (std::size_t i = 0; i < s.n; ++i)
    if (s.mode[i] != captured && root(parent, static_cast<std::int32_t>(i)) == static_cast<std::int32_t>(i))
      ++m.components;
  const double na = static_cast<double>(active);
  m.min_pair = std::isfinite(min2) ? std::sqrt(min2) : NAN;
  m.spacing = pairs ? sp / static_cast<double>(pairs) : NAN;
  m.polarization = vs > 0 ? std::hypot(vx, vy) / vs : NAN;
  m.rms_zx = std::sqrt(zx2 / na);
  m.rms_ztheta = std::sqrt(zt2 / na);
  m.centroid = std::hypot(cx / na - p.food.x, cy / na - p.food.y);
  return m;
}

void expect_near_rel(double got, double want, const char* what) {
  EXPECT_NEAR(got, want, 1e-12 * std::max(1.0, std::fabs(want))) << what;
}

void check(const std::string& scene, const std::vector<std::string>& sets, int steps) {
  sim::Simulation s(test::repo_scene(scene, sets));
  for (int k = 0; k < steps; ++k) {
    // The cell list holds the agents active when the step began (captured ones included).
    std::vector<std::uint8_t> in_grid(s.state().n);
    for (std::size_t i = 0; i < in_grid.size(); ++i)
      in_grid[i] = s.state().mode[i] != static_cast<std::uint8_t>(kernels::Mode::kCaptured);
    s.step();
    const Plain want = plain_metrics(s, in_grid);
    const sim::StepMetrics got = sim::compute_metrics(s);
    SCOPED_TRACE(scene + " step " + std::to_string(k));
    EXPECT_EQ(got.close_pairs, want.close);
    EXPECT_EQ(got.components, want.components);
    EXPECT_EQ(got.forage, want.forage);
    EXPECT_EQ(got.evade, want.evade);
    EXPECT_EQ(got.captured, want.captured);
    if (std::isnan(want.min_pair)) {
      EXPECT_TRUE(std::isnan(got.min_pair_dist));
    } else {
      EXPECT_EQ(got.min_pair_dist, want.min_pair);
    }
    expect_near_rel(got.spacing_error, want.spacing, "spacing");
    expect_near_rel(got.polarization, want.polarization, "polarization");
    expect_near_rel(got.rms_zx, want.rms_zx, "rms_zx");
    expect_near_rel(got.rms_ztheta, want.rms_ztheta, "rms_ztheta");
    expect_near_rel(got.centroid_food_dist, want.centroid, "centroid");
  }
}

TEST(SimMetrics, MatchThePlainDefinitions) {
  check("thesis/forage_49.toml", {}, 5);
  check("thesis/predator_q1_49.toml", {}, 5);
  // A larger fleet of the scale scene: many blocks, pairs across block and tile borders.
  check("scale/fleet_1m.toml", {"fleet.count=6000"}, 2);
  // Captures with removal: captured agents drop out of the sums.
  check("thesis/predator_q3_49.toml", {"predator.remove_captured=true", "predator.capture_radius=4.0"}, 8);
}

TEST(SimMetrics, BitwiseTheSameOnOneTwoAndSevenThreads) {
  sim::Simulation s(test::repo_scene("scale/fleet_1m.toml", {"fleet.count=9000"}));
  s.step();
  s.step();
  std::vector<sim::StepMetrics> m;
  for (int t : {1, 2, 7}) {
    omp_set_num_threads(t);
    m.push_back(sim::compute_metrics(s));
  }
  omp_set_num_threads(omp_get_num_procs());
  for (std::size_t k = 1; k < m.size(); ++k) EXPECT_EQ(std::memcmp(&m[0], &m[k], sizeof(sim::StepMetrics)), 0) << k;
}

TEST(SimMetrics, LanePairPassBitwiseTheScalarOne) {
  // The AVX-512 pair pass (8 partners per step) against the scalar grid_pairs: the whole row
  // bitwise, on a large fleet (many blocks, pairs across block and tile borders), on a fleet with
  // captures removed (agents left out of the grid), and on a crowded one (many pairs per entry).
  if (!kernels::simd_isa_supported(kernels::SimdIsa::kAvx512)) GTEST_SKIP() << "no AVX-512 on this CPU";
  struct Case {
    const char* scene;
    std::vector<std::string> sets;
    int steps;
    double cell = 1.0;  // the cell list's cell, in units of R
  };
  const std::vector<Case> cases = {
      {"scale/fleet_1m.toml", {"fleet.count=9000"}, 2},
      // Cells of R / 4: several runs a row of the half window. Cells of R / 40: more runs than the
      // lane pass keeps, so each entry takes the scalar pass.
      {"scale/fleet_1m.toml", {"fleet.count=3000", "navigation.range=14.0"}, 1, 0.25},
      {"scale/fleet_1m.toml", {"fleet.count=3000", "navigation.range=14.0"}, 1, 0.025},
      {"thesis/predator_q3_49.toml", {"predator.remove_captured=true", "predator.capture_radius=4.0"}, 8},
      {"scale/fleet_1m.toml", {"fleet.count=3000", "navigation.range=14.0"}, 1},
      // About 1,200 partners a window: the pair pass's partner list fills and is joined early.
      {"scale/fleet_1m.toml", {"fleet.count=2000", "fleet.spacing=0.5", "navigation.range=14.0"}, 1},
      // Rows longer than the 8 lanes: slots 8 and on wrap onto the spacing accumulators.
      {"scale/fleet_1m.toml", {"fleet.count=3000", "navigation.range=14.0", "navigation.n_max=20"}, 1},
  };
  for (const Case& c : cases) {
    sim::Simulation s(test::repo_scene(c.scene, c.sets));
    for (int k = 0; k < c.steps; ++k) s.step();
    const sim::FleetState& st = s.state();
    std::vector<std::uint8_t> in_grid(st.n);
    for (std::size_t i = 0; i < st.n; ++i)
      in_grid[i] = st.mode[i] != static_cast<std::uint8_t>(kernels::Mode::kCaptured);
    sim::GridBuffers buf(st.n);
    const sim::MetricsInput in{.p = s.scene().params,
                               .s = st,
                               .neighbors = s.neighbors(),
                               .grid = buf.build(c.cell * s.scene().params.navigation.range, st.x, st.y, in_grid),
                               .step = 3,
                               .t = 1.5,
                               .captures = 0};
    const sim::StepMetrics scalar = sim::cpu_metrics_isa(in, kernels::SimdIsa::kSse2);
    const sim::StepMetrics lanes = sim::cpu_metrics_isa(in, kernels::SimdIsa::kAvx512);
    SCOPED_TRACE(c.scene);
    EXPECT_GT(scalar.close_pairs + scalar.components, 0);
    EXPECT_EQ(lanes.close_pairs, scalar.close_pairs);
    EXPECT_EQ(lanes.components, scalar.components);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(lanes.min_pair_dist), std::bit_cast<std::uint64_t>(scalar.min_pair_dist));
    EXPECT_EQ(std::memcmp(&lanes, &scalar, sizeof(sim::StepMetrics)), 0);
  }
}

TEST(SimMetrics, MetricsBetweenStepsLeaveTheRunAsItWas) {
  // The next step reuses the metrics' cell list when no agent was captured and no agent moved in
  // between, and rebuilds it otherwise: either way the run is bitwise the run without metrics. The
  // capture scene changes the mask on some steps; metrics twice in a row share one list.
  struct Case {
    const char* scene;
    std::vector<std::string> sets;
    int steps;
  };
  const std::vector<Case> cases = {
      {"thesis/predator_q3_49.toml",
       {"predator.remove_captured=true", "predator.capture_radius=4.0", "predator.x=8.0", "predator.y=8.0"},
       30},
      {"scale/fleet_1m.toml", {"fleet.count=6000"}, 3},
      // Fast agents (8 m a step against the spacing of 4): stale positions would change the rows.
      {"scale/fleet_1m.toml", {"fleet.count=6000", "navigation.v_max=8.0", "scene.dt=1.0"}, 3},
  };
  for (const Case& c : cases) {
    sim::Simulation plain(test::repo_scene(c.scene, c.sets)), measured(test::repo_scene(c.scene, c.sets));
    std::int64_t captured = 0;
    for (int k = 0; k < c.steps; ++k) {
      plain.step();
      measured.step();
      const sim::StepMetrics a = sim::compute_metrics(measured);
      const sim::StepMetrics b = sim::compute_metrics(measured);
      EXPECT_EQ(std::memcmp(&a, &b, sizeof(a)), 0) << c.scene << " step " << k;
      captured = std::max(captured, a.captured);
      EXPECT_EQ(sim::state_hash(measured.state()), sim::state_hash(plain.state())) << c.scene << " step " << k;
    }
    if (std::string(c.scene).find("q3") != std::string::npos) {
      EXPECT_GT(captured, 0) << "no capture: no mask change";
    }
    // Metrics in the middle of a step: the substeps after them move the agents, so the next
    // navigation step must not take the list built before they ran.
    plain.advance(13);
    measured.advance(13);
    (void)sim::compute_metrics(measured);
    plain.advance(17);
    measured.advance(17);
    for (int k = 0; k < 2; ++k) {
      plain.step();
      measured.step();
      EXPECT_EQ(sim::state_hash(measured.state()), sim::state_hash(plain.state())) << c.scene << " mid-step";
    }
  }
}

TEST(SimMetrics, LaneAgentPassesBitwiseTheScalarOnRandomInputs) {
  // The agent blocks' lanes (headings' sine and cosine per chunk, the spacing rows 8 slots at a
  // time) against the scalar loops on random states: headings beyond the polynomial's range (libm
  // path), neighbour sides beyond 2^500 and below 2^-500, NaN and infinite positions (hypot_poly's
  // special cases), rows of every length up to 20 with -1 padding, captured agents; no cell list,
  // so the pairs come from the plain double loop.
  if (!kernels::simd_isa_supported(kernels::SimdIsa::kAvx512)) GTEST_SKIP() << "no AVX-512 on this CPU";
  sim::Simulation sim(test::repo_scene("thesis/forage_49.toml", {}));
  const sim::SceneParams& p = sim.scene().params;
  const std::size_t n = 5000, stride = 20;
  sim::FleetState s;
  s.resize(n, true);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 99);
  for (std::size_t i = 0; i < n; ++i) {
    const int kind = pick(rng);
    s.x[i] = 50.0 * u(rng), s.y[i] = 50.0 * u(rng);
    if (kind == 0) s.x[i] = 1e160 * u(rng);                    // sides beyond 2^500
    if (kind == 1) s.y[i] = s.y[0], s.x[i] = s.x[0] + 1e-160;  // sides below 2^-500
    if (kind == 2) s.x[i] = std::numeric_limits<double>::quiet_NaN();
    if (kind == 3) s.y[i] = std::numeric_limits<double>::infinity();
    s.theta[i] = kind == 4 ? 3e5 * u(rng) : 4.0 * u(rng);  // beyond kSincosPolyLimit
    s.u1[i] = u(rng), s.xd[i] = s.x[i] + u(rng), s.yd[i] = s.y[i] + u(rng), s.thetad[i] = 4.0 * u(rng);
    s.mode[i] = static_cast<std::uint8_t>(kind < 90 ? kernels::Mode::kForage
                                                    : (kind < 95 ? kernels::Mode::kEvade : kernels::Mode::kCaptured));
  }
  std::vector<std::int32_t> rows(n * stride, -1);
  std::uniform_int_distribution<std::int32_t> agent(0, static_cast<std::int32_t>(n) - 1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t len = i % (stride + 1);
    for (std::size_t j = 0; j < len; ++j) rows[i * stride + j] = (i % 7 == 0) ? 0 : agent(rng);
  }
  const sim::MetricsInput in{.p = p, .s = s, .neighbors = rows, .grid = {}, .step = 1, .t = 0.3, .captures = 0};
  const sim::StepMetrics scalar = sim::cpu_metrics_isa(in, kernels::SimdIsa::kSse2);
  const sim::StepMetrics lanes = sim::cpu_metrics_isa(in, kernels::SimdIsa::kAvx512);
  EXPECT_TRUE(std::isnan(scalar.spacing_error));  // the NaN partners reach the sum
  EXPECT_GT(scalar.spacing_in_band, 0.0);
  EXPECT_EQ(std::memcmp(&lanes, &scalar, sizeof(sim::StepMetrics)), 0);
  // Without the special positions the sums are finite, and still bitwise.
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) s.x[i] = s.y[i] = 1.0;
  const sim::StepMetrics scalar2 = sim::cpu_metrics_isa(in, kernels::SimdIsa::kSse2);
  const sim::StepMetrics lanes2 = sim::cpu_metrics_isa(in, kernels::SimdIsa::kAvx512);
  EXPECT_TRUE(std::isfinite(scalar2.spacing_error));
  EXPECT_TRUE(std::isfinite(scalar2.rms_ztheta));
  EXPECT_EQ(std::memcmp(&lanes2, &scalar2, sizeof(sim::StepMetrics)), 0);
}

}  // namespace

// The output schema (sim/output_schema.hpp) is what the files and the GPU's partials follow: the
// metrics.csv header lists StepMetrics' fields, a partial packed by the schema's offsets comes back
// field for field (as gpu_backend unpacks metrics.comp's), and metrics.comp stores every field at
// its PART_<NAME> offset.
TEST(SimMetrics, OutputSchemaDrivesTheHeaderThePartialsAndTheShaderOffsets) {
  EXPECT_EQ(sim::metrics_csv_header(),
            "step,t,centroid_food_dist,reach_fraction,min_pair_dist,close_pairs,spacing_error,spacing_in_band,"
            "components,polarization,forage,evade,captured,min_predator_dist,captures,rms_zx,rms_zy,rms_ztheta");
  EXPECT_EQ(sim::predator_csv_header(), "step,t,x,y,theta,xd,yd");
  const auto& fields = sim::kMetricsPartialFields;
  std::vector<double> packed(fields.size());
  for (std::size_t k = 0; k < fields.size(); ++k) packed[k] = static_cast<double>(3 * k + 1);
  const sim::MetricsPartial m = sim::metrics_partial_from(packed.data());
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const double got = fields[k].real ? m.*fields[k].real : static_cast<double>(m.*fields[k].count);
    EXPECT_EQ(got, packed[k]) << fields[k].name;
  }
  const std::string shader = test::slurp(std::string(SHOAL_SOURCE_DIR) + "/gpu/shaders/metrics.comp");
  const std::vector<std::string> defines = sim::metrics_partial_defines();
  ASSERT_EQ(defines.size(), fields.size() + 1);
  EXPECT_EQ(defines.back(), "PART_FIELDS " + std::to_string(fields.size()) + "u");
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const std::string name = defines[k].substr(0, defines[k].find(' '));
    EXPECT_EQ(defines[k], name + " " + std::to_string(k) + "u");
    EXPECT_NE(shader.find("part[o + " + name + "] = "), std::string::npos) << "metrics.comp does not store " << name;
  }
}
