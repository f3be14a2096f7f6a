// Pinned determinism: the state hash of every thesis scene after a fixed number of navigation
// steps is the same on 1, 2 and 7 threads, and equals the value pinned in tests/pinned_hashes.txt.
// A change of the numbers on purpose (new kernel arithmetic) is recorded by regenerating the file:
//   SHOAL_UPDATE_PINNED_HASHES=1 build/bin/test_robust_hashes      (or scripts/update-pinned-hashes.sh)
// and committing it with the change that explains it.
#include <gtest/gtest.h>
#include <omp.h>

#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sim/simulation.hpp"
#include "sim/state_hash.hpp"
#include "support.hpp"

using namespace shoal;

namespace {

const std::string kFile = std::string(SHOAL_SOURCE_DIR) + "/tests/pinned_hashes.txt";

struct Pin {
  std::string scene;
  std::int64_t steps;
  std::uint64_t hash;
};

// The scenes and step counts pinned (the file must list exactly these).
const std::vector<std::pair<std::string, std::int64_t>> kScenes = {
    {"thesis/single_q1.toml", 100},     {"thesis/single_q2.toml", 100}, {"thesis/single_q3.toml", 100},
    {"thesis/single_q4.toml", 100},     {"thesis/forage_49.toml", 40},  {"thesis/predator_q1_49.toml", 40},
    {"thesis/predator_q3_49.toml", 40},
};

std::vector<Pin> read_pins() {
  std::vector<Pin> pins;
  std::ifstream in(kFile);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    Pin p;
    std::string hex;
    f >> p.scene >> p.steps >> hex;
    p.hash = std::strtoull(hex.c_str(), nullptr, 16);
    pins.push_back(p);
  }
  return pins;
}

std::uint64_t hash_after(const std::string& scene, std::int64_t steps, int threads) {
  omp_set_num_threads(threads);
  sim::Simulation s(test::repo_scene(scene));
  for (std::int64_t i = 0; i < steps && s.step_index() < s.scene().steps(); ++i) s.step();
  return sim::state_hash(s.state());
}

}  // namespace

TEST(PinnedHashes, SameOnOneTwoAndSevenThreadsAndAsPinned) {
  const bool update = std::getenv("SHOAL_UPDATE_PINNED_HASHES") != nullptr;
  const std::vector<Pin> pins = read_pins();
  std::vector<Pin> now;
  for (const auto& [scene, steps] : kScenes) {
    const std::uint64_t h1 = hash_after(scene, steps, 1);
    EXPECT_EQ(hash_after(scene, steps, 2), h1) << scene << ": 2 threads differ from 1";
    EXPECT_EQ(hash_after(scene, steps, 7), h1) << scene << ": 7 threads differ from 1";
    now.push_back({scene, steps, h1});
  }
  if (update) {
    ASSERT_FALSE(HasFailure()) << "thread counts disagree: not pinning";
    std::ofstream out(kFile);
    out << "# sim::state_hash after <steps> navigation steps, identical on 1, 2 and 7 threads.\n"
           "# Regenerate on purpose: SHOAL_UPDATE_PINNED_HASHES=1 build/bin/test_robust_hashes\n"
           "# scene steps hash\n";
    for (const Pin& p : now) {
      char hex[32];
      std::snprintf(hex, sizeof hex, "%016" PRIx64, p.hash);
      out << p.scene << " " << p.steps << " " << hex << "\n";
    }
    ASSERT_TRUE(out.good()) << "cannot write " << kFile;
    return;
  }
  ASSERT_EQ(pins.size(), now.size()) << kFile << " lists other scenes: regenerate it (see its header)";
  for (std::size_t i = 0; i < now.size(); ++i) {
    EXPECT_EQ(pins[i].scene, now[i].scene);
    EXPECT_EQ(pins[i].steps, now[i].steps);
    EXPECT_EQ(pins[i].hash, now[i].hash) << now[i].scene << ": the state after " << now[i].steps
                                         << " steps changed; if on purpose, regenerate " << kFile
                                         << " (SHOAL_UPDATE_PINNED_HASHES=1 test_robust_hashes)";
  }
}
