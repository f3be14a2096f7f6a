// Single-UAV tracking (s6.1): convergence of Q1-Q4, the Lyapunov function, FL, limits.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/unicycle.hpp"
#include "sim/simulation.hpp"
#include "support.hpp"

using namespace shoal;

namespace {

kernels::TrackingError error_of(const sim::Simulation& s) {
  const sim::FleetState& f = s.state();
  return kernels::tracking_error({f.x[0], f.y[0], f.theta[0]}, f.xd[0], f.yd[0], f.thetad[0]);
}

// Runs the scene to `t_end`, calling f after every substep.
template <class F>
void run_until(sim::Simulation& s, double t_end, F&& f) {
  while (s.time() < t_end - 1e-9) {
    s.advance(1);
    f(s);
  }
}

}  // namespace

class ThesisSingle : public ::testing::TestWithParam<const char*> {};

TEST_P(ThesisSingle, BacksteppingErrorsFallBelow1e3By40s) {
  sim::Simulation s(test::repo_scene(std::string("thesis/single_") + GetParam() + ".toml"));
  run_until(s, 40.0, [](const sim::Simulation&) {});
  const kernels::TrackingError e = error_of(s);
  EXPECT_LT(std::fabs(e.zx), 1e-3);
  EXPECT_LT(std::fabs(e.zy), 1e-3);
  EXPECT_LT(std::fabs(e.ztheta), 1e-3);
}

TEST_P(ThesisSingle, LyapunovFunctionNeverIncreasesOnAFineStep) {
  // (5.26): V' = -k1 zx^2 - (k3/k2) v sin^2(zt) <= 0 for the continuous loop. RK4 at h = 1e-3
  // follows it to ~1e-13 per step, so any increase beyond round-off is a real violation.
  sim::Simulation s(test::repo_scene(std::string("thesis/single_") + GetParam() + ".toml",
                                     {"scene.integrator=rk4", "scene.substeps=300"}));
  const double k2 = s.scene().params.control.k2;
  double v = kernels::lyapunov(error_of(s), k2), worst = -1e300;
  const double v0 = v;
  run_until(s, 40.0, [&](const sim::Simulation& m) {
    const double vn = kernels::lyapunov(error_of(m), k2);
    worst = std::max(worst, vn - v);
    v = vn;
  });
  EXPECT_LT(worst, 1e-12);
  EXPECT_LT(v, 1e-5 * v0);
}

TEST_P(ThesisSingle, LyapunovFunctionOfTheSampledLoopDecreasesAtTheDefaultStep) {
  // The default zero-order-hold loop at h = 0.01 s: V may only rise by the O(h^2) sampling error.
  sim::Simulation s(test::repo_scene(std::string("thesis/single_") + GetParam() + ".toml"));
  const double k2 = s.scene().params.control.k2;
  double v = kernels::lyapunov(error_of(s), k2), worst = -1e300;
  run_until(s, 40.0, [&](const sim::Simulation& m) {
    const double vn = kernels::lyapunov(error_of(m), k2);
    worst = std::max(worst, (vn - v) / std::max(v, 1e-300));
    v = vn;
  });
  EXPECT_LT(worst, 1e-3);  // relative rise per substep
}

INSTANTIATE_TEST_SUITE_P(Quadrants, ThesisSingle, ::testing::Values("q1", "q2", "q3", "q4"));

TEST(FeedbackLinearization, TracksAStraightLineWithExponentialDecay) {
  // Start 1 m beside a line along +x, at speed 1, heading 30 deg; gains a1 = 2, a2 = 1 give a
  // double pole at -1: error ~ (A + B t) e^-t.
  sim::Simulation s(sim::parse_scene(test::single_agent_toml(0, 1, 30, 0, 0, 0, 1.0, ""), "fl",
                                     {"control.law=feedback_linearization"}));
  auto err = [&] {
    const sim::FleetState& f = s.state();
    return std::hypot(f.x[0] - f.xd[0], f.y[0] - f.yd[0]);
  };
  run_until(s, 10.0, [](const sim::Simulation&) {});
  const double e10 = err();
  run_until(s, 20.0, [](const sim::Simulation&) {});
  const double e20 = err();
  EXPECT_LT(e10, 5e-3);
  EXPECT_LT(e20, 1e-6);
  const double rate = std::log(e20 / e10) / 10.0;  // ~ -1 + log(20/10)/10 for (A + Bt) e^-t
  EXPECT_NEAR(rate, -1.0 + std::log(2.0) / 10.0, 0.15);
}

TEST(FeedbackLinearization, LiteralFormLagsTheMovingReference) {
  // docs/model.md s7: (5.10) drops x_d', so the loop settles at zeta = -a1 x_d' / a2 behind the point.
  sim::Simulation s(sim::parse_scene(test::single_agent_toml(0, 1, 30, 0, 0, 0, 1.0, ""), "fl",
                                     {"control.law=feedback_linearization", "control.fl_variant=literal"}));
  run_until(s, 40.0, [](const sim::Simulation&) {});
  const sim::FleetState& f = s.state();
  EXPECT_NEAR(f.x[0] - f.xd[0], -2.0 * 1.0 / 1.0, 1e-3);
  EXPECT_NEAR(f.y[0] - f.yd[0], 0.0, 1e-3);
}

TEST(FeedbackLinearization, ReportsTheSingularityInsteadOfDividingByZero) {
  // A static reference and a zero start speed: u1 = x3 = 0, the decoupling matrix is singular.
  sim::Simulation s(sim::parse_scene(test::single_agent_toml(0, 1, 30, 0, 0, 0, 0.0, ""), "fl",
                                     {"control.law=feedback_linearization"}));
  try {
    s.step();
    FAIL() << "expected a SimulationError";
  } catch (const sim::SimulationError& e) {
    EXPECT_NE(std::string(e.what()).find("feedback linearisation singular"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("agent 0"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::isfinite(s.state().x[0]));
}

TEST(Limits, NoInputOrRateExceedsItsBound) {
  const double u1_max = 0.8, u2_max = 1.5, du1 = 0.5, du2 = 5.0;
  for (const char* law : {"backstepping", "feedback_linearization"}) {
    sim::Simulation s(test::repo_scene("thesis/single_q2.toml",
                                       {std::string("control.law=") + law, "control.limits=true", "control.u1_max=0.8",
                                        "control.u2_max=1.5", "control.du1_max=0.5", "control.du2_max=5"}));
    const double h = s.scene().h();
    double u1p = 0, u2p = 0, worst_u1 = 0, worst_u2 = 0, worst_du1 = 0, worst_du2 = 0;
    bool first = true;
    run_until(s, 20.0, [&](const sim::Simulation& m) {
      const double u1 = m.state().u1[0], u2 = m.state().u2[0];
      worst_u1 = std::max(worst_u1, std::fabs(u1));
      worst_u2 = std::max(worst_u2, std::fabs(u2));
      if (!first) {
        worst_du1 = std::max(worst_du1, std::fabs(u1 - u1p) / h);
        worst_du2 = std::max(worst_du2, std::fabs(u2 - u2p) / h);
      }
      first = false;
      u1p = u1;
      u2p = u2;
    });
    EXPECT_LE(worst_u1, u1_max) << law;
    EXPECT_LE(worst_u2, u2_max) << law;
    EXPECT_LE(worst_du1, du1 * (1 + 1e-9)) << law;
    EXPECT_LE(worst_du2, du2 * (1 + 1e-9)) << law;
    if (std::string(law) == "backstepping") {
      EXPECT_GT(worst_u2, 0.99 * u2_max) << "the bound should be active here";
    }
  }
}
