// Evasion heading (4.28)-(4.31): the side rule against the literal quadrant table 4.3.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "kernels/evasion.hpp"

using namespace shoal::kernels;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
double deg_wrap(double d) { return wrap_angle(d * kDeg) / kDeg; }
}  // namespace

TEST(Evasion, SideRuleAgreesWithTheLiteralTableWhereTheTableIsUnambiguous) {
  // docs/model.md s5: draws where the predator approaches and its heading differs from the bearing
  // predator -> agent by less than 90 deg, without the two straddling the +-180 deg cut.
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> pos(-50, 50), ang(-180, 180), speed(0.1, 3);
  int compared = 0, disagree = 0;
  const double theta_c = 90.0;
  while (compared < 100000) {
    const double ax = pos(rng), ay = pos(rng), px = pos(rng), py = pos(rng);
    const double theta_p = ang(rng), s = speed(rng);
    const double vx = s * std::cos(theta_p * kDeg), vy = s * std::sin(theta_p * kDeg);
    const double to_agent = std::atan2(ay - py, ax - px) / kDeg;  // bearing predator -> agent
    const double theta_np = std::atan2(py - ay, px - ax) / kDeg;  // bearing agent -> predator
    if (vx * (ax - px) + vy * (ay - py) <= 0) continue;           // not approaching
    if (std::fabs(theta_p - to_agent) >= 90.0) continue;          // also excludes straddling the cut
    ++compared;
    const double rule = evasion_heading(ax, ay, px, py, vx, vy, theta_c * kDeg) / kDeg;
    const double table = deg_wrap(evasion_heading_table_deg(theta_p, theta_np, theta_c));
    if (std::fabs(deg_wrap(rule - table)) > 1e-9) ++disagree;
  }
  EXPECT_EQ(disagree, 0) << "of " << compared;
}

TEST(Evasion, LiteralTablePicksTheWrongSideAcrossTheCut) {
  // Predator heading 170 deg, agent just left of its line of travel, bearing predator -> agent
  // -175 deg (across the cut): the agent should turn left (theta_p + theta_c), the table says right.
  const double theta_p = 170.0, to_agent = -175.0;
  const double ax = 10 * std::cos(to_agent * kDeg), ay = 10 * std::sin(to_agent * kDeg);
  const double vx = std::cos(theta_p * kDeg), vy = std::sin(theta_p * kDeg);
  const double rule = evasion_heading(ax, ay, 0, 0, vx, vy, 90 * kDeg) / kDeg;
  const double table = deg_wrap(evasion_heading_table_deg(theta_p, to_agent + 180.0, 90.0));
  EXPECT_NEAR(rule, deg_wrap(theta_p + 90.0), 1e-9);
  EXPECT_NEAR(table, deg_wrap(theta_p - 90.0), 1e-9);
}

TEST(Evasion, EscapesPerpendicularAndAwayFromTheLineOfTravel) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> pos(-20, 20), ang(-3.14, 3.14);
  for (int i = 0; i < 10000; ++i) {
    const double ax = pos(rng), ay = pos(rng), px = pos(rng), py = pos(rng), th = ang(rng);
    const double vx = std::cos(th), vy = std::sin(th);
    const double d = evasion_heading(ax, ay, px, py, vx, vy, std::numbers::pi / 2);
    EXPECT_NEAR(std::fabs(wrap_angle(d - th)), std::numbers::pi / 2, 1e-12);
    // Moving along d increases the agent's distance from the predator's line of travel.
    const double side = vx * (ay - py) - vy * (ax - px);
    const double moves = vx * std::sin(d) - vy * std::cos(d);
    if (std::fabs(side) > 1e-9) {
      EXPECT_GT(side * moves, 0.0);
    }
  }
}

TEST(Evasion, WithoutAPredatorVelocityAssumesItHeadsAtTheAgent) {
  // Table 4.3 row 2: theta_d = theta_p + theta_c with theta_p the bearing predator -> agent.
  const double d = evasion_heading(3, 4, 0, 0, 0, 0, std::numbers::pi / 2);
  EXPECT_NEAR(d, wrap_angle(std::atan2(4.0, 3.0) + std::numbers::pi / 2), 1e-15);
}
