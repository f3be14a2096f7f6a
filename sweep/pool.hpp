#pragma once
// The members of a sweep as child processes of this binary (`shoal run` or `shoal resume`), so
// that a crashing member cannot take the sweep down: their command lines, an environment without
// the MPI launcher's variables, the spawn itself (own process group, SIGTERM if the sweep dies),
// and the pool that keeps --jobs of them running on this machine (docs/sweeps.md).
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sweep/sweep_plan.hpp"

namespace shoal::sweep {

/// What a sweep does with a member: skip it (complete), run it from the start, or resume it.
enum class Action : std::int32_t { kSkip = 0, kFresh = 1, kResume = 2 };

/// How one member process ended.
struct Finished {
  std::int64_t member = -1;
  int exit_code = -1;  ///< 128 + signal when killed; -2: not started (the sweep was stopping)
  double wall = 0;     ///< s
  std::string error;   ///< its last error line
  int rank = 0;        ///< the MPI rank that ran it
};

/// What every member needs to know about the sweep.
struct Context {
  sim::SweepPlan plan;
  std::filesystem::path out;
  std::string exe;
  int threads = 1;
  bool quiet = false;
  std::vector<std::string> env;

  /// The member's run folder.
  std::filesystem::path member_dir(std::int64_t m) const;
  /// The member's log (stdout and stderr of its processes, appended).
  std::filesystem::path log_path(std::int64_t m) const;
};

/// This binary (/proc/self/exe), for the members' command lines.
std::string self_exe();
/// Our environment without the MPI launcher's variables, so that a member never takes itself
/// for an MPI rank.
std::vector<std::string> child_environment();
/// Cores this process may run on (its affinity mask).
int cpu_count();

/// The members this process runs at once.
class Pool {
 public:
  Pool(const Context& c, int slots) : c_(c), slots_(slots) {}
  bool has_slot() const { return static_cast<int>(running_.size()) < slots_; }
  bool empty() const { return running_.empty(); }

  /// Starts member m (a fresh run gets an emptied folder); a member that cannot start is
  /// reported by the next reap().
  void start(std::int64_t m, Action a);
  /// Members that ended since the last call.
  std::vector<Finished> reap();
  /// Sends `sig` once to every running member: each stops at its next step boundary and writes
  /// a checkpoint.
  void forward(int sig);

 private:
  using Clock = std::chrono::steady_clock;
  struct Child {
    pid_t pid;
    std::int64_t member;
    Clock::time_point start;
    std::uint64_t log_from;
    bool signalled;
  };
  const Context& c_;
  int slots_;
  std::vector<Child> running_;
  std::vector<Finished> failed_;
};

}  // namespace shoal::sweep
