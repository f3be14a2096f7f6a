#pragma once
// The steps of `shoal sweep` (sweep/sweep.cpp) that the MPI farm (sweep/mpi_farm.cpp) runs too:
// the context from the options, the sweep folder and its lock, what to do with each member, the
// progress lines, and runs.csv / summary.csv / the plots at the end.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/folder_lock.hpp"
#include "sweep/pool.hpp"

namespace shoal::sweep {

/// A refusal before any member starts: one line, exit code `code`.
struct Refusal {
  int code;
  std::string message;
};

/// What the command line asked of `shoal sweep`.
struct Options {
  std::string plan;
  std::string out;
  int jobs = 0;
  int threads = 0;
  bool quiet = false;
};

/// The members to run or resume, in plan order.
using Todo = std::vector<std::pair<std::int64_t, Action>>;

/// The plan, the folder, this binary and the threads per member; `jobs` gets the members run at
/// once by this process. `procs_per_node`: the ranks sharing this node's cores.
Context make_context(const Options& o, int procs_per_node, int& jobs);

/// Makes the sweep folder ready: a new one gets sweep.json, plan.toml and logs/; an existing one
/// must hold a sweep of the same members of the same base scene. `lock` then holds the folder's
/// lock (core/folder_lock.hpp) against a second sweep. Throws Refusal or OutputError.
void prepare_sweep_dir(const Context& c, std::optional<sim::FolderLock>& lock);

/// The members that are not complete yet, and how many are (`skipped`).
Todo todo_list(const Context& c, std::size_t& skipped);

/// The line that starts a sweep (stderr; none when quiet).
void print_start(const Context& c, const Todo& todo, std::size_t skipped, int jobs, int ranks);

/// The line for a member that ended (stderr; none when quiet): `done` of `all`.
void report(const Context& c, const Finished& f, std::size_t done, std::size_t all);

/// Writes runs.csv, summary.csv and the plots from the member folders (`ran`: the members that
/// ran now, by index; `stop_sig`: the signal that stopped the sweep, or 0); returns the sweep's
/// exit code.
int finish(const Context& c, const std::map<std::int64_t, Finished>& ran, int stop_sig);

/// Waits a little between two looks at the members (and the MPI messages).
void short_pause();

}  // namespace shoal::sweep
