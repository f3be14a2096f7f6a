// Chained form (3.9)-(3.12): round trip and the chained dynamics.
#include <gtest/gtest.h>

#include <random>

#include "kernels/chained_form.hpp"

using namespace shoal::kernels;

TEST(ChainedForm, RoundTripsPosesAndInputsTo1e12) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-100.0, 100.0), ang(-3.14159, 3.14159), in(-5.0, 5.0);
  for (int i = 0; i < 10000; ++i) {
    const Pose p{pos(rng), pos(rng), ang(rng)};
    const ChainedState c = to_chained(p);
    const Pose q = from_chained(c);
    EXPECT_NEAR(q.x, p.x, 1e-12);
    EXPECT_NEAR(q.y, p.y, 1e-12);
    EXPECT_NEAR(q.theta, p.theta, 1e-12);
    const double u1 = in(rng), u2 = in(rng);
    double r1 = 0, r2 = 0;
    from_chained_inputs(c, to_chained_inputs(c, u1, u2), r1, r2);
    EXPECT_NEAR(r1, u1, 1e-12);
    EXPECT_NEAR(r2, u2, 1e-12);
  }
}

TEST(ChainedForm, SatisfiesTheChainedDynamics) {
  // (3.12): x1' = v2, x2' = v1, x3' = x2 v2, checked by central differences along an exact arc.
  const Pose p{3.0, -2.0, 0.7};
  const double u1 = 1.3, u2 = -0.4, h = 1e-5;
  const ChainedState c0 = to_chained(p);
  const ChainedState cp = to_chained(arc_step(p, u1, u2, h));
  const ChainedState cm = to_chained(arc_step(p, u1, u2, -h));
  const ChainedInputs v = to_chained_inputs(c0, u1, u2);
  EXPECT_NEAR((cp.x1 - cm.x1) / (2 * h), v.v2, 1e-8);
  EXPECT_NEAR((cp.x2 - cm.x2) / (2 * h), v.v1, 1e-8);
  EXPECT_NEAR((cp.x3 - cm.x3) / (2 * h), c0.x2 * v.v2, 1e-8);
}
