#pragma once
// Helpers shared by the test suites: scenes from the repository or from text.
#include <string>
#include <vector>

#include "sim/scene.hpp"

namespace shoal::test {

/// Loads scenes/<rel> from the source tree with overrides.
inline sim::Scene repo_scene(const std::string& rel, const std::vector<std::string>& sets = {}) {
  return sim::load_scene(std::string(SHOAL_SOURCE_DIR) + "/scenes/" + rel, sets);
}

/// A single agent at (x, y, theta_deg) tracking a line from (rx, ry) at rtheta_deg with speed v.
inline std::string single_agent_toml(double x, double y, double theta_deg, double rx, double ry, double rtheta_deg,
                                     double v, const std::string& extra = "") {
  return "[scene]\nduration = 40.0\n" + extra + "\n[fleet]\nlayout = \"list\"\n[navigation]\nenabled = false\n" +
         "[[agents]]\nx = " + std::to_string(x) + "\ny = " + std::to_string(y) + "\ntheta_deg = " +
         std::to_string(theta_deg) + "\nref_x = " + std::to_string(rx) + "\nref_y = " + std::to_string(ry) +
         "\nref_theta_deg = " + std::to_string(rtheta_deg) + "\nref_v = " + std::to_string(v) + "\nref_w = 0.0\n";
}

}  // namespace shoal::test
