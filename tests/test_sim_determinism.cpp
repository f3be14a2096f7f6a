// Determinism by construction: thread count and repetition change nothing, bit for bit.
#include <gtest/gtest.h>
#include <omp.h>
#include <sys/wait.h>

#include <filesystem>

#include "sim/simulation.hpp"
#include "sim/state_hash.hpp"
#include "support.hpp"

using namespace shoal;
using test::slurp;
namespace fs = std::filesystem;

namespace {

// 10,000 agents with the predator inside the fleet, so that diffusion, evasion and reunion all
// run across many kernel blocks.
const std::vector<std::string> kBusy = {"predator.x=200", "predator.y=200", "scene.duration=3"};

std::uint64_t hash_after(int threads, const std::vector<std::string>& sets) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  sim::Simulation s(test::repo_scene("scale/fleet_10k.toml", sets));
  for (std::int64_t i = 0; i < s.scene().steps(); ++i) s.step();
  omp_set_num_threads(saved);
  EXPECT_GT(s.frame().counts.evade, 0) << "the scene should exercise evasion";
  return sim::state_hash(s.state());
}

}  // namespace

TEST(Determinism, OneTwoAndSevenThreadsGiveTheSameState) {
  const std::uint64_t h1 = hash_after(1, kBusy);
  EXPECT_EQ(hash_after(2, kBusy), h1);
  EXPECT_EQ(hash_after(7, kBusy), h1);
}

TEST(Determinism, SameSeedSameStateOtherSeedOtherState) {
  EXPECT_EQ(hash_after(2, kBusy), hash_after(2, kBusy));
  std::vector<std::string> other = kBusy;
  other.push_back("scene.seed=2");
  EXPECT_NE(hash_after(2, other), hash_after(2, kBusy));
}

TEST(Determinism, AgentsCsvIsBitwiseIdenticalAcrossThreadCounts) {
  std::string first;
  for (int threads : {1, 2, 7}) {
    const fs::path d =
        fs::temp_directory_path() / ("shoal_det_" + std::to_string(threads) + "_" + std::to_string(getpid()));
    fs::remove_all(d);
    const std::string cmd =
        std::string(SHOAL_BINARY) + " run " + SHOAL_SOURCE_DIR +
        "/scenes/scale/fleet_10k.toml --quiet --no-plots --threads " + std::to_string(threads) + " --out " +
        d.string() +
        " --set output.agents=true --set predator.x=200 --set predator.y=200 --set scene.duration=1.5"
        " > /dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string csv = slurp(d / "agents.csv") + slurp(d / "metrics.csv");
    ASSERT_GT(csv.size(), 1000000u);
    if (first.empty())
      first = csv;
    else
      EXPECT_TRUE(csv == first) << threads << " threads differ";
    fs::remove_all(d);
  }
}

TEST(Determinism, ThesisSceneCsvRepeatsExactly) {
  std::string first;
  for (int rep = 0; rep < 2; ++rep) {
    const fs::path d =
        fs::temp_directory_path() / ("shoal_rep_" + std::to_string(rep) + "_" + std::to_string(getpid()));
    fs::remove_all(d);
    const std::string cmd = std::string(SHOAL_BINARY) + " run " + SHOAL_SOURCE_DIR +
                            "/scenes/thesis/predator_q1_49.toml --quiet --no-plots --threads " +
                            std::to_string(1 + 6 * rep) + " --out " + d.string() +
                            " --set scene.duration=60 > /dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string csv = slurp(d / "agents.csv") + slurp(d / "metrics.csv") + slurp(d / "predator.csv");
    if (first.empty())
      first = csv;
    else
      EXPECT_TRUE(csv == first);
    fs::remove_all(d);
  }
}
