// The output thread (io/output_worker.hpp) and the snapshots it writes from: jobs run in the order
// handed in, each after its snapshot is ready; a failing job's error comes back on the run's thread
// and the jobs after it are not run; a host snapshot is a copy that the state changing later does
// not touch; and a run's files are the same whatever the output thread's timing.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <stdexcept>
#include <thread>
#include <vector>

#include "io/output_worker.hpp"
#include "sim/row_snapshot.hpp"
#include "sim/simulation.hpp"
#include "support.hpp"

using namespace shoal;
using namespace std::chrono_literals;

TEST(OutputWorker, RunsJobsInOrderAndReportsEachOneDone) {
  std::vector<int> ran;
  std::vector<std::uint64_t> done;
  {
    sim::OutputWorker w([&](std::uint64_t seq) { done.push_back(seq); });
    for (int i = 0; i < 50; ++i)
      EXPECT_EQ(w.submit({}, [&ran, i] { ran.push_back(i); }), static_cast<std::uint64_t>(i + 1));
    w.wait_idle();
    EXPECT_EQ(w.submitted(), 50u);
  }
  ASSERT_EQ(ran.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(ran[static_cast<std::size_t>(i)], i);
  ASSERT_EQ(done.size(), 50u);
  EXPECT_EQ(done.back(), 50u);
}

TEST(OutputWorker, AJobWaitsForItsSnapshotAndTheWaitIsNotBusyTime) {
  sim::OutputWorker w([](std::uint64_t) {});
  std::promise<void> copied;
  std::atomic<bool> ran{false};
  w.submit(copied.get_future().share(), [&] { ran = true; });
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(ran) << "the job ran before its snapshot was ready";
  copied.set_value();
  w.wait_idle();
  EXPECT_TRUE(ran);
  EXPECT_LT(w.busy_seconds(), 0.05);
}

TEST(OutputWorker, AFailedJobsErrorComesBackAndTheJobsAfterItDoNotRun) {
  sim::OutputWorker w([](std::uint64_t) {});
  std::atomic<int> after{0};
  std::promise<void> go;
  w.submit(go.get_future().share(), [] { throw std::runtime_error("disk full"); });
  w.submit({}, [&] { ++after; });  // queued behind the failing job
  go.set_value();
  try {
    w.wait_idle();
    FAIL() << "wait_idle did not throw the job's error";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "disk full");
  }
  EXPECT_THROW(w.submit({}, [&] { ++after; }), std::runtime_error);
  EXPECT_EQ(after, 0);
}

TEST(OutputWorker, ASnapshotWhoseBackendWentAwayIsAnErrorNotAHang) {
  sim::OutputWorker w([](std::uint64_t) {});
  std::atomic<bool> ran{false};
  {
    std::promise<void> gone;
    w.submit(gone.get_future().share(), [&] { ran = true; });
  }  // broken promise
  EXPECT_THROW(w.wait_idle(), std::future_error);
  EXPECT_FALSE(ran);
}

TEST(RowSnapshot, AHostSnapshotIsACopyOfItsInstant) {
  sim::Simulation s(sim::load_scene(std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/predator_q1_49.toml"));
  for (int i = 0; i < 3; ++i) s.step();
  const sim::FleetState before = s.state();
  const sim::RowSnapshot& snap =
      s.backend().snapshot_rows(s.step_index(), s.time(), {.agents = true, .estimates = true});
  for (int i = 0; i < 3; ++i) s.step();
  ASSERT_EQ(snap.ready.wait_for(0s), std::future_status::ready);
  ASSERT_EQ(snap.n, before.n);
  EXPECT_EQ(snap.step, 3);
  const auto want = sim::row_columns(before, true);
  for (std::size_t c = 0; c < sim::RowSnapshot::kColumns; ++c) {
    ASSERT_EQ(snap.col[c].size(), before.n) << c;
    EXPECT_TRUE(std::equal(want[c].begin(), want[c].end(), snap.col[c].begin())) << "column " << c;
  }
  EXPECT_TRUE(std::equal(before.mode.begin(), before.mode.end(), snap.mode.begin()));
  EXPECT_EQ(snap.predator.x, before.predator.x);
  // Without the agents: the predator alone.
  const sim::RowSnapshot& q = s.backend().snapshot_rows(s.step_index(), s.time(), {.agents = false});
  EXPECT_EQ(q.n, 0u);
  EXPECT_TRUE(q.col[sim::RowSnapshot::kX].empty());
  EXPECT_EQ(q.predator.x, s.state().predator.x);
}
