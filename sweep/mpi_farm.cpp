#include "sweep/mpi_farm.hpp"

#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <exception>

#include "run/signals.hpp"
#include "scene/scene.hpp"

namespace shoal::sweep {

namespace {

// Rank 0 hands out members one at a time to every rank (itself included): a rank with a free
// slot says "ready" (with the member that ended there, if any) and gets a member or "no more".
struct Msg {
  std::int64_t member;  // ready: the member that ended (-1: none); assign: the member (-1: no more)
  std::int32_t action;
  std::int32_t exit_code;
  double wall;
  char error[400];
};
constexpr int kTagReady = 1, kTagAssign = 2, kTagStop = 3, kTagStopRequest = 4;

Msg make_msg(const Finished* f, std::int64_t member, Action a) {
  Msg m{};
  m.member = f ? f->member : member;
  m.action = static_cast<std::int32_t>(a);
  m.exit_code = f ? f->exit_code : 0;
  m.wall = f ? f->wall : 0;
  if (f) std::snprintf(m.error, sizeof m.error, "%s", f->error.c_str());
  return m;
}

void send(const Msg& m, int to, int tag) { MPI_Send(&m, sizeof m, MPI_BYTE, to, tag, MPI_COMM_WORLD); }

bool probe(int tag, int& from) {
  int flag = 0;
  MPI_Status st;
  MPI_Iprobe(MPI_ANY_SOURCE, tag, MPI_COMM_WORLD, &flag, &st);
  from = st.MPI_SOURCE;
  return flag != 0;
}

Msg recv(int from, int tag) {
  Msg m{};
  MPI_Recv(&m, sizeof m, MPI_BYTE, from, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return m;
}

// Rank 0: dispatches and runs members; returns the signal that stopped the sweep, or 0.
int run_rank0(const Context& c, const Todo& todo, int jobs, int ranks, std::map<std::int64_t, Finished>& ran) {
  Pool pool(c, jobs);
  std::size_t next = 0;
  int stopping = 0;
  int open_remote = (ranks - 1) * jobs;  // worker slots not yet told "no more"
  auto stop_all = [&](int sig) {
    stopping = sig;
    pool.forward(sig);
    const Msg m = make_msg(nullptr, sig, Action::kSkip);
    for (int r = 1; r < ranks; ++r) send(m, r, kTagStop);
  };
  auto record = [&](const Finished& f) {
    if (f.exit_code == -2) return;  // handed out as the sweep stopped: not run
    ran[f.member] = f;
    report(c, f, ran.size(), todo.size());
  };
  while (true) {
    if (const int sig = sim::stop_signal(); sig != 0 && stopping == 0) stop_all(sig);
    int from = 0;
    while (probe(kTagStopRequest, from)) {
      const Msg m = recv(from, kTagStopRequest);
      if (stopping == 0) stop_all(static_cast<int>(m.member));
    }
    while (probe(kTagReady, from)) {
      const Msg m = recv(from, kTagReady);
      if (m.member >= 0) record(Finished{m.member, m.exit_code, m.wall, m.error, from});
      if (stopping == 0 && next < todo.size()) {
        send(make_msg(nullptr, todo[next].first, todo[next].second), from, kTagAssign);
        ++next;
      } else {
        send(make_msg(nullptr, -1, Action::kSkip), from, kTagAssign);
        --open_remote;
      }
    }
    while (stopping == 0 && next < todo.size() && pool.has_slot()) {
      pool.start(todo[next].first, todo[next].second);
      ++next;
    }
    for (const Finished& f : pool.reap()) record(f);
    if (pool.empty() && open_remote == 0 && (stopping != 0 || next == todo.size())) return stopping;
    short_pause();
  }
}

// Ranks 1..P-1: ask for members, run them, report them.
void run_worker(const Context& c, int jobs) {
  Pool pool(c, jobs);
  int waiting = jobs;  // "ready" messages without an answer yet
  bool closed = false;
  int stopping = 0;
  for (int s = 0; s < jobs; ++s) send(make_msg(nullptr, -1, Action::kSkip), 0, kTagReady);
  int open = jobs;
  while (true) {
    int from = 0;
    if (const int sig = sim::stop_signal(); sig != 0 && stopping == 0) {
      stopping = sig;
      pool.forward(sig);
      send(make_msg(nullptr, sig, Action::kSkip), 0, kTagStopRequest);
    }
    while (probe(kTagStop, from)) {
      const Msg m = recv(from, kTagStop);
      if (stopping == 0) {
        stopping = static_cast<int>(m.member);
        pool.forward(stopping);
      }
    }
    while (probe(kTagAssign, from)) {
      const Msg m = recv(from, kTagAssign);
      --waiting;
      if (m.member < 0) {
        --open;
        closed = open == 0;
      } else if (stopping != 0) {
        Finished f{m.member, -2, 0.0, "", 0};
        send(make_msg(&f, 0, Action::kSkip), 0, kTagReady);
        ++waiting;
      } else {
        pool.start(m.member, static_cast<Action>(m.action));
      }
    }
    for (const Finished& f : pool.reap()) {
      send(make_msg(&f, 0, Action::kSkip), 0, kTagReady);
      ++waiting;
    }
    if (closed && waiting == 0 && pool.empty()) return;
    short_pause();
  }
}

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

}  // namespace

bool under_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") || std::getenv("PMI_RANK");
}

int sweep_mpi(const Options& o) {
  MPI_Init(nullptr, nullptr);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  // Every rank reads the plan (the same file); rank 0 alone speaks and prepares the folder.
  int code = 0;
  std::string message;
  int jobs = 1;
  Context c;
  std::optional<sim::FolderLock> lock;  // rank 0: the sweep folder's
  try {
    c = make_context(o, env_int("OMPI_COMM_WORLD_LOCAL_SIZE", 1), jobs);
    if (rank == 0) prepare_sweep_dir(c, lock);
  } catch (const Refusal& r) {
    code = r.code;
    message = r.message;
  } catch (const sim::SceneError& e) {
    code = 2;
    message = e.what();
  } catch (const std::exception& e) {
    code = 1;
    message = e.what();
  }
  int worst = 0;
  MPI_Allreduce(&code, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (worst != 0) {
    if (rank == 0)
      std::fprintf(stderr, "shoal: error: %s\n",
                   message.empty() ? "the plan was refused on another rank" : message.c_str());
    MPI_Finalize();
    return worst;
  }
  sim::install_stop_handlers();
  if (rank == 0) {
    std::size_t skipped = 0;
    const Todo todo = todo_list(c, skipped);
    print_start(c, todo, skipped, jobs, ranks);
    std::map<std::int64_t, Finished> ran;
    const int sig = run_rank0(c, todo, jobs, ranks, ran);
    try {
      code = finish(c, ran, sig);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "shoal: error: %s\n", e.what());
      code = 1;
    }
    lock.reset();
  } else {
    run_worker(c, jobs);
  }
  MPI_Bcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return code;
}

}  // namespace shoal::sweep
