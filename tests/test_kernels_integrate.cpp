// The plant integration: exact arcs, the convergence order of both schemes, the Pfaffian constraint.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "kernels/integrate.hpp"
#include "kernels/unicycle.hpp"
#include "sim/simulation.hpp"
#include "support.hpp"

using namespace shoal;
using kernels::Pose;

namespace {

// Classical RK4 of the open-loop plant with constant inputs.
Pose rk4_plant(Pose p, double v, double w, double t, int n) {
  const double h = t / n;
  auto f = [&](const Pose& q) { return Pose{v * std::cos(q.theta), v * std::sin(q.theta), w}; };
  for (int i = 0; i < n; ++i) {
    const Pose k1 = f(p);
    const Pose k2 = f({p.x + 0.5 * h * k1.x, p.y + 0.5 * h * k1.y, p.theta + 0.5 * h * k1.theta});
    const Pose k3 = f({p.x + 0.5 * h * k2.x, p.y + 0.5 * h * k2.y, p.theta + 0.5 * h * k2.theta});
    const Pose k4 = f({p.x + h * k3.x, p.y + h * k3.y, p.theta + h * k3.theta});
    p = {p.x + h / 6 * (k1.x + 2 * k2.x + 2 * k3.x + k4.x), p.y + h / 6 * (k1.y + 2 * k2.y + 2 * k3.y + k4.y),
         p.theta + h / 6 * (k1.theta + 2 * k2.theta + 2 * k3.theta + k4.theta)};
  }
  p.theta = kernels::wrap_angle(p.theta);
  return p;
}

// Final pose of the Q1 agent after `duration` s with the given integrator and substeps.
Pose q1_final(const std::string& integrator, int substeps, double duration) {
  sim::Scene s = test::repo_scene("thesis/single_q1.toml",
                                  {"scene.integrator=" + integrator, "scene.substeps=" + std::to_string(substeps),
                                   "scene.duration=" + std::to_string(duration)});
  sim::Simulation sim(s);
  for (std::int64_t i = 0; i < s.steps(); ++i) sim.step();
  return {sim.state().x[0], sim.state().y[0], sim.state().theta[0]};
}

double distance(const Pose& a, const Pose& b) {
  return std::hypot(a.x - b.x, a.y - b.y) + std::fabs(kernels::wrap_angle(a.theta - b.theta));
}

}  // namespace

TEST(Arc, IsTheExactSolutionForConstantInputs) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0), ang(-3.0, 3.0);
  for (int i = 0; i < 50; ++i) {
    const Pose p{u(rng), u(rng), ang(rng)};
    const double v = u(rng), w = (i % 5 == 0) ? 0.0 : u(rng), t = 0.5;
    const Pose a = kernels::arc_step(p, v, w, t);
    const Pose b = rk4_plant(p, v, w, t, 4000);
    EXPECT_LT(distance(a, b), 1e-11) << "v=" << v << " w=" << w;
    if (w != 0.0) {
      // Closed form of the circular arc.
      const Pose c{p.x + v / w * (std::sin(p.theta + w * t) - std::sin(p.theta)),
                   p.y - v / w * (std::cos(p.theta + w * t) - std::cos(p.theta)), kernels::wrap_angle(p.theta + w * t)};
      EXPECT_LT(distance(a, c), 1e-13);
    }
  }
}

TEST(Arc, FollowsAStraightLineExactly) {
  // docs/model.md s2: the reference point at time t is (x0 + v t cos th, y0 + v t sin th).
  std::vector<double> x{1.1}, y{1.1}, th{1.0471975511965976}, v{1.0}, w{0.0};
  const kernels::ArcView a{x, y, th, v, w};
  for (int k = 0; k < 4000; ++k) kernels::arc(a, 0.01);
  EXPECT_NEAR(x[0], 1.1 + 40.0 * std::cos(th[0]), 1e-11);
  EXPECT_NEAR(y[0], 1.1 + 40.0 * std::sin(th[0]), 1e-11);
}

TEST(Integrator, ZeroOrderHoldConvergesAtFirstOrder) {
  // The sampled-data loop (controller held over h, exact plant) tends to the continuous loop
  // with error O(h): halving h halves the error.
  const Pose ref = q1_final("rk4", 3000, 6.0);
  const double e1 = distance(q1_final("zoh", 30, 6.0), ref);
  const double e2 = distance(q1_final("zoh", 60, 6.0), ref);
  const double e3 = distance(q1_final("zoh", 120, 6.0), ref);
  EXPECT_NEAR(e1 / e2, 2.0, 0.25);
  EXPECT_NEAR(e2 / e3, 2.0, 0.25);
}

TEST(Integrator, Rk4ConvergesAtFourthOrder) {
  const Pose ref = q1_final("rk4", 3000, 6.0);
  const double e1 = distance(q1_final("rk4", 30, 6.0), ref);
  const double e2 = distance(q1_final("rk4", 60, 6.0), ref);
  const double e3 = distance(q1_final("rk4", 120, 6.0), ref);
  EXPECT_NEAR(std::log2(e1 / e2), 4.0, 0.4);
  EXPECT_NEAR(std::log2(e2 / e3), 4.0, 0.4);
}

TEST(Integrator, TrajectorySatisfiesThePfaffianConstraint) {
  // (3.2): x' sin(theta) - y' cos(theta) = 0, no sideways velocity. On an exact arc the chord of
  // every substep points along the mean heading, so the discrete form of (3.2),
  // dx sin(mean theta) - dy cos(mean theta), vanishes to round-off along the whole trajectory
  // (the transient turns at up to ~90 rad/s, so a slipping integrator would show at once).
  sim::Scene s = test::repo_scene("thesis/single_q1.toml", {"scene.duration=12"});
  sim::Simulation sim(s);
  std::vector<Pose> traj{{sim.state().x[0], sim.state().y[0], sim.state().theta[0]}};
  while (sim.substep_index() < s.steps() * s.params.scene.substeps) {
    sim.advance(1);  // one substep at a time: the same bits as whole steps
    traj.push_back({sim.state().x[0], sim.state().y[0], sim.state().theta[0]});
  }
  double worst = 0, longest = 0;
  for (std::size_t k = 0; k + 1 < traj.size(); ++k) {
    const double mean = traj[k].theta + 0.5 * kernels::wrap_angle(traj[k + 1].theta - traj[k].theta);
    const double dx = traj[k + 1].x - traj[k].x, dy = traj[k + 1].y - traj[k].y;
    worst = std::max(worst, std::fabs(dx * std::sin(mean) - dy * std::cos(mean)));
    longest = std::max(longest, std::hypot(dx, dy));
  }
  EXPECT_GT(longest, 0.005);
  EXPECT_LT(worst, 1e-13);
}
