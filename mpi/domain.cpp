#include "mpi/domain.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>
#include <string_view>
#include <type_traits>

#include "mpi/comm.hpp"
#include "sim/grid_buffers.hpp"
#include "sim/initial_state.hpp"
#include "sim/navigator.hpp"

namespace shoal::mpi {
namespace {

// ---- agent records: global id, then every column of the registry (then rows when asked) --------

bool column_used(const sim::ColumnInfo& c, bool nav) { return nav || c.tag != sim::ColumnTag::kNavigation; }

std::size_t columns_bytes(bool nav) {
  sim::FleetState probe;
  std::size_t b = 0;
  sim::FleetState::for_each_column(probe, [&](const sim::ColumnInfo& c, auto& col) {
    if (column_used(c, nav)) b += sizeof(typename std::decay_t<decltype(col)>::value_type);
  });
  return b;
}

void pack_columns(const sim::FleetState& s, std::size_t i, bool nav, char*& out) {
  sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, const auto& col) {
    if (!column_used(c, nav)) return;
    using T = typename std::decay_t<decltype(col)>::value_type;
    std::memcpy(out, &col[i], sizeof(T));
    out += sizeof(T);
  });
}

void unpack_columns(sim::FleetState& s, std::size_t i, bool nav, const char*& in) {
  sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, auto& col) {
    if (!column_used(c, nav)) return;
    using T = typename std::decay_t<decltype(col)>::value_type;
    std::memcpy(&col[i], in, sizeof(T));
    in += sizeof(T);
  });
}

// The registry's columns as (pointer, element size) for fast per-record and per-column copies;
// `ghost`: the columns an owned agent reads of a ghost (positions and mode for the cell list,
// kNN and reunion; the estimates and velocities whose psi_l = adapt(own columns) its combine
// reads). A ghost's other columns are not sent: its own results are discarded.
struct Col {
  char* p;
  std::size_t size;
  bool ghost;
};

bool ghost_column(std::string_view name) {
  for (const char* g : {"x", "y", "mode", "wf_x", "wf_y", "wp_x", "wp_y", "vg_x", "vg_y", "v_x", "v_y"})
    if (name == g) return true;
  return false;
}

std::vector<Col> columns_of(const sim::FleetState& cs, bool nav) {
  auto& s = const_cast<sim::FleetState&>(cs);
  std::vector<Col> v;
  sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, auto& col) {
    if (!column_used(c, nav)) return;
    using T = typename std::decay_t<decltype(col)>::value_type;
    v.push_back({reinterpret_cast<char*>(col.data()), sizeof(T), ghost_column(c.name)});
  });
  return v;
}

std::size_t record_bytes(const std::vector<Col>& cols, bool full) {
  std::size_t b = sizeof(std::uint64_t) + 1;
  for (const Col& c : cols)
    if (full || c.ghost) b += c.size;
  return b;
}

inline void copy_elem(char* dst, const char* src, std::size_t size) {
  if (size == 8)
    std::memcpy(dst, src, 8);
  else
    std::memcpy(dst, src, 1);
}

// Sizes the used columns to m agents keeping their memory (no zeroing of what is kept).
void fit(sim::FleetState& s, std::size_t m, bool nav) {
  s.n = m;
  sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, auto& col) {
    if (column_used(c, nav)) col.resize(m);
  });
}

std::uint64_t record_id(const char* rec) {
  std::uint64_t id;
  std::memcpy(&id, rec, sizeof id);
  return id;
}

// The predator's fields (replicated on every rank) as doubles.
std::vector<double> pack_predator(const sim::PredatorState& q) {
  std::vector<double> v{q.active ? 1.0 : 0.0, static_cast<double>(q.target)};
  sim::PredatorState::for_each_field(q, [&](const sim::ColumnInfo&, const double& f) { v.push_back(f); });
  return v;
}

void unpack_predator(const std::vector<double>& v, sim::PredatorState& q) {
  q.active = v[0] != 0.0;
  q.target = static_cast<std::int64_t>(v[1]);
  std::size_t i = 2;
  sim::PredatorState::for_each_field(q, [&](const sim::ColumnInfo&, double& f) { f = v[i++]; });
}

// The reductions of the shared steps (sim::FleetParts) over the ranks, each one collective.
class RankParts final : public sim::FleetParts {
 public:
  explicit RankParts(int size) : size_(static_cast<std::size_t>(size)) {}
  int first_flagged_substep(int mine) override {
    int local = mine < 0 ? std::numeric_limits<int>::max() : mine, global = 0;
    {
      CommTimer t;
      check(MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD), "MPI_Allreduce (flags)");
    }
    return global == std::numeric_limits<int>::max() ? -1 : global;
  }
  sim::PredatorTarget nearest(const sim::PredatorTarget& mine) override {
    const double local[4] = {mine.d2, static_cast<double>(mine.id), mine.x, mine.y};
    std::vector<double> all(4 * size_);
    {
      CommTimer t;
      check(MPI_Allgather(local, 4, MPI_DOUBLE, all.data(), 4, MPI_DOUBLE, MPI_COMM_WORLD), "MPI_Allgather (nearest)");
    }
    std::size_t best = size_;
    for (std::size_t r = 0; r < size_; ++r) {
      if (all[4 * r + 1] < 0) continue;
      if (best == size_ || all[4 * r] < all[4 * best] ||
          (all[4 * r] == all[4 * best] && all[4 * r + 1] < all[4 * best + 1]))
        best = r;
    }
    if (best == size_) return {};
    return {all[4 * best], static_cast<std::int64_t>(all[4 * best + 1]), all[4 * best + 2], all[4 * best + 3]};
  }
  std::int64_t captures(std::int64_t mine) override {
    std::int64_t total = 0;
    CommTimer t;
    check(MPI_Allreduce(&mine, &total, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce (captures)");
    return total;
  }

 private:
  std::size_t size_;
};

}  // namespace

// ---- Domain -------------------------------------------------------------------------------------

Domain::Domain(const sim::SceneParams& p, const sim::FleetState& initial) : p_(p), substeps_(p) {
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  n_ = initial.n;
  nav_ = p.navigation.enabled;
  n_max_ = nav_ ? static_cast<std::size_t>(p.navigation.n_max) : 0;
  // Ghost width W [choice]: an owned agent reads the positions of agents within R (neighbours)
  // and the reunion range, and the combine step reads a neighbour's count |N_l| (Metropolis
  // weights), which is right only if all of the neighbour's own neighbours are here: 2R. The
  // ghosts' intermediate estimates psi_l (adapt is per agent) are computed here from their own
  // columns, so no exchange is needed between adapt and combine. A margin covers rounding.
  const double r = std::max(p.navigation.range, p.navigation.reunion_range);
  halo_ = 2.0 * std::max(r, p.navigation.range) * (1.0 + 1e-9) + 1e-6;
  std::vector<double> xs(initial.x.begin(), initial.x.end());
  set_cuts(std::move(xs));
  std::vector<std::int32_t> rows(n_ * n_max_, -1);
  std::vector<std::uint8_t> counts(n_, 0);
  keep_owned(initial, rows.data(), counts.data());
}

Domain::~Domain() = default;

int Domain::owner(double x) const {
  // The number of cuts <= x: rank r owns [cuts[r-1], cuts[r]); an agent on a cut belongs to the
  // rank above it. NaN compares false with every cut: the last rank.
  return static_cast<int>(std::upper_bound(cuts_.begin(), cuts_.end(), x) - cuts_.begin());
}

void Domain::set_cuts(std::vector<double> xs) {
  // [choice] cuts at the quantiles of the agents' x (finite ones), so strips hold about n / P
  // agents each; equal x go to one side, so a column of agents on one x makes empty strips.
  xs.erase(std::remove_if(xs.begin(), xs.end(), [](double v) { return !std::isfinite(v); }), xs.end());
  std::sort(xs.begin(), xs.end());
  cuts_.assign(static_cast<std::size_t>(size_ - 1), 0.0);
  const std::size_t m = xs.size();
  for (int r = 1; r < size_; ++r)
    if (m > 0)
      cuts_[static_cast<std::size_t>(r - 1)] = xs[(static_cast<std::size_t>(r) * m) / static_cast<std::size_t>(size_)];
}

void Domain::keep_owned(const sim::FleetState& all, const std::int32_t* rows, const std::uint8_t* counts) {
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < all.n; ++i)
    if (owner(all.x[i]) == rank_) mine.push_back(i);
  own_ = sim::FleetState{};
  own_.resize(mine.size(), nav_);
  own_.n = mine.size();
  own_.predator = all.predator;
  own_id_.resize(mine.size());
  own_rows_.assign(mine.size() * n_max_, -1);
  own_count_.assign(mine.size(), 0);
  own_active_.assign(mine.size(), 1);
  std::vector<char> rec(columns_bytes(nav_));
  for (std::size_t j = 0; j < mine.size(); ++j) {
    const std::size_t i = mine[j];
    char* o = rec.data();
    pack_columns(all, i, nav_, o);
    const char* in = rec.data();
    unpack_columns(own_, j, nav_, in);
    own_id_[j] = i;
    if (n_max_ > 0)
      std::copy(rows + i * n_max_, rows + (i + 1) * n_max_,
                own_rows_.begin() + static_cast<std::ptrdiff_t>(j * n_max_));
    own_count_[j] = counts[i];
  }
}

void Domain::maybe_rebalance() {
  // [choice] the load drifts as agents migrate: when the largest strip holds more than 10 % (and
  // 16 agents) above the mean, every rank gathers all x and the cuts move to the new quantiles. A
  // pure function of the state, so every rank decides the same.
  const int mine = static_cast<int>(own_.n);
  std::vector<int> counts(static_cast<std::size_t>(size_));
  {
    CommTimer t;
    check(MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD), "MPI_Allgather (counts)");
  }
  const double mean = static_cast<double>(n_) / size_;
  const int most = *std::max_element(counts.begin(), counts.end());
  // SHOAL_MPI_REBALANCE=always (tests): new cuts every step, the results must not change.
  static const bool always = [] {
    const char* e = std::getenv("SHOAL_MPI_REBALANCE");
    return e != nullptr && std::string(e) == "always";
  }();
  if (size_ == 1 || (!always && static_cast<double>(most) <= 1.1 * mean + 16.0)) return;
  std::vector<int> displs(static_cast<std::size_t>(size_), 0);
  std::partial_sum(counts.begin(), counts.end() - 1, displs.begin() + 1);
  std::vector<double> xs(n_);
  {
    CommTimer t;
    check(MPI_Allgatherv(own_.x.data(), mine, MPI_DOUBLE, xs.data(), counts.data(), displs.data(), MPI_DOUBLE,
                         MPI_COMM_WORLD),
          "MPI_Allgatherv (x)");
  }
  set_cuts(std::move(xs));
  ++stats_.rebalances;
}

std::int64_t Domain::navigate(std::int64_t step) {
  g_comm_s = 0;
  const double t_start = MPI_Wtime();
  maybe_rebalance();
  // 1. Migration and ghosts in one exchange: each owned agent goes to every rank whose strip
  // widened by W holds it, as a full record to its owner, as a ghost record to the others. Ranks
  // are contiguous along x. A record: global id, kind (1 = owned there), columns.
  const std::vector<Col> oc = columns_of(own_, nav_);
  const std::size_t full_b = record_bytes(oc, true), ghost_b = record_bytes(oc, false);
  const auto P = static_cast<std::size_t>(size_);
  std::vector<int> bytes_out(P, 0), bytes_in(P, 0);
  std::vector<std::array<int, 3>> span(own_.n);  // first rank, last rank, owner
  for (std::size_t i = 0; i < own_.n; ++i) {
    const double x = own_.x[i];
    const int o = owner(x);
    span[i] = std::isfinite(x) ? std::array{owner(x - halo_), owner(x + halo_), o} : std::array{o, o, o};
    for (int r = span[i][0]; r <= span[i][1]; ++r)
      bytes_out[static_cast<std::size_t>(r)] += static_cast<int>(r == o ? full_b : ghost_b);
  }
  std::vector<int> send_off(P + 1, 0), recv_off(P + 1, 0);
  for (std::size_t r = 0; r < P; ++r) send_off[r + 1] = send_off[r] + bytes_out[r];
  std::vector<char>& sendbuf = sendbuf_;
  sendbuf.resize(static_cast<std::size_t>(send_off[P]));
  {
    std::vector<int> fill(send_off.begin(), send_off.end() - 1);
    for (std::size_t i = 0; i < own_.n; ++i)
      for (int r = span[i][0]; r <= span[i][1]; ++r) {
        const bool full = r == span[i][2];
        char* o = sendbuf.data() + fill[static_cast<std::size_t>(r)];
        std::memcpy(o, &own_id_[i], sizeof(std::uint64_t));
        o += sizeof(std::uint64_t);
        *o++ = full ? 1 : 0;
        for (const Col& c : oc)
          if (full || c.ghost) {
            copy_elem(o, c.p + i * c.size, c.size);
            o += c.size;
          }
        fill[static_cast<std::size_t>(r)] += static_cast<int>(full ? full_b : ghost_b);
      }
  }
  {
    CommTimer t;
    check(MPI_Alltoall(bytes_out.data(), 1, MPI_INT, bytes_in.data(), 1, MPI_INT, MPI_COMM_WORLD),
          "MPI_Alltoall (halo sizes)");
  }
  for (std::size_t r = 0; r < P; ++r) recv_off[r + 1] = recv_off[r] + bytes_in[r];
  std::vector<char>& recvbuf = recvbuf_;
  recvbuf.resize(static_cast<std::size_t>(recv_off[P]));
  {
    CommTimer t;
    check(MPI_Alltoallv(sendbuf.data(), bytes_out.data(), send_off.data(), MPI_BYTE, recvbuf.data(), bytes_in.data(),
                        recv_off.data(), MPI_BYTE, MPI_COMM_WORLD),
          "MPI_Alltoallv (migration and halo)");
  }
  for (std::size_t r = 0; r < P; ++r)
    if (static_cast<int>(r) != rank_) stats_.halo_bytes_sent += bytes_out[r];

  // 2. The local fleet: owned and ghosts in increasing global id, so every tie broken by index
  // (cell list, neighbour rows, nearest) is broken by global id as in one process.
  struct Rec {
    std::uint64_t id;
    std::size_t at;
  };
  std::vector<Rec> recs;
  for (std::size_t r = 0; r < P; ++r)
    for (std::size_t at = static_cast<std::size_t>(recv_off[r]); at < static_cast<std::size_t>(recv_off[r + 1]);) {
      const std::uint64_t id = record_id(recvbuf.data() + at);
      recs.push_back({id, at});
      if (recvbuf[at + sizeof(std::uint64_t)] != 0 && static_cast<int>(r) != rank_) ++stats_.migrated_in;
      at += recvbuf[at + sizeof(std::uint64_t)] != 0 ? full_b : ghost_b;
    }
  std::sort(recs.begin(), recs.end(), [](const Rec& a, const Rec& b) { return a.id < b.id; });
  const std::size_t m = recs.size();
  sim::FleetState& L = local_;
  fit(L, m, nav_);
  L.predator = own_.predator;
  const std::vector<Col> lc = columns_of(L, nav_);
  std::vector<std::uint64_t> lid(m);
  std::vector<std::uint8_t> owned(m);
  std::size_t n_owned = 0;
  for (std::size_t j = 0; j < m; ++j) {
    lid[j] = recs[j].id;
    const char* in = recvbuf.data() + recs[j].at + sizeof(std::uint64_t);
    const bool full = *in++ != 0;
    for (const Col& c : lc)
      if (full || c.ghost) {
        copy_elem(c.p + j * c.size, in, c.size);
        in += c.size;
      }
    owned[j] = full;
    n_owned += owned[j];
  }
  stats_.owned_sum += static_cast<double>(n_owned);
  stats_.ghost_sum += static_cast<double>(m - n_owned);

  // 3. The fleet's navigation on owned + ghosts, then the predator: its nearest active agent over
  // all ranks by (d^2, id), captures of owned agents summed (RankParts); its reference,
  // replicated on every rank.
  if (!navigator_)
    navigator_ = std::make_unique<sim::Navigator>(p_, m);
  else
    navigator_->resize(m);
  sim::Navigator& navigator = *navigator_;
  navigator.set_agent_ids(lid);
  std::int64_t captures = 0;
  RankParts parts(size_);
  navigator.navigate(L, step, captures, owned, &parts);

  // 4. Keep the owned agents (the new ownership), their rows in global ids.
  fit(own_, n_owned, nav_);
  own_.predator = L.predator;
  own_id_.resize(n_owned);
  own_rows_.assign(n_owned * n_max_, -1);
  own_count_.assign(n_owned, 0);
  own_active_.assign(n_owned, 1);
  const std::span<const std::int32_t> rows = navigator.neighbors();
  const std::span<const std::uint8_t> counts = navigator.counts(), active = navigator.active();
  std::vector<std::size_t> keep;
  keep.reserve(n_owned);
  for (std::size_t j = 0; j < m; ++j)
    if (owned[j]) keep.push_back(j);
  const std::vector<Col> nc = columns_of(own_, nav_);
  for (std::size_t c = 0; c < nc.size(); ++c) {
    const std::size_t sz = nc[c].size;
    for (std::size_t k = 0; k < n_owned; ++k) copy_elem(nc[c].p + k * sz, lc[c].p + keep[k] * sz, sz);
  }
  for (std::size_t k = 0; k < n_owned; ++k) {
    const std::size_t j = keep[k];
    own_id_[k] = lid[j];
    for (std::size_t c = 0; c < n_max_; ++c) {
      const std::int32_t l = rows[j * n_max_ + c];
      own_rows_[k * n_max_ + c] = l < 0 ? -1 : static_cast<std::int32_t>(lid[static_cast<std::size_t>(l)]);
    }
    own_count_[k] = counts[j];
    own_active_[k] = active[j];
  }
  ++stats_.steps;
  stats_.comm_s += g_comm_s;
  stats_.navigate_s += MPI_Wtime() - t_start - g_comm_s;
  return captures;
}

int Domain::advance(int k, bool first) {
  g_comm_s = 0;
  const double t_start = MPI_Wtime();
  RankParts parts(size_);
  const int flagged = substeps_.advance(own_, k, first, &parts);
  stats_.comm_s += g_comm_s;
  stats_.advance_s += MPI_Wtime() - t_start - g_comm_s;
  return flagged;
}

std::optional<sim::FlaggedAgent> Domain::first_flag() {
  // own_ is in increasing id: the first flagged owned agent is this rank's lowest.
  double local[2] = {std::numeric_limits<double>::infinity(), 0};
  if (const auto i = sim::first_flagged(std::span<const std::uint8_t>(own_.flags).first(own_.n))) {
    local[0] = static_cast<double>(own_id_[*i]);
    local[1] = own_.flags[*i];
  }
  std::vector<double> all(2 * static_cast<std::size_t>(size_));
  {
    CommTimer t;
    check(MPI_Allgather(local, 2, MPI_DOUBLE, all.data(), 2, MPI_DOUBLE, MPI_COMM_WORLD), "MPI_Allgather (flags)");
  }
  std::size_t best = 0;
  for (std::size_t r = 1; r < static_cast<std::size_t>(size_); ++r)
    if (all[2 * r] < all[2 * best]) best = r;
  if (!std::isfinite(all[2 * best])) return std::nullopt;
  return sim::FlaggedAgent{static_cast<std::size_t>(all[2 * best]), static_cast<std::uint8_t>(all[2 * best + 1])};
}

std::optional<sim::NonFinite> Domain::first_non_finite() {
  // Each rank's first (lowest id owned, then registry order); the lowest id over ranks wins.
  const std::optional<sim::NonFinite> mine = sim::find_non_finite(own_);
  struct Found {
    double id, column, value;
  } local{std::numeric_limits<double>::infinity(), 0, 0};
  std::vector<std::string> names;
  sim::FleetState::for_each_column(own_, [&](const sim::ColumnInfo& c, const auto&) { names.emplace_back(c.name); });
  if (mine && mine->agent >= 0) {
    local.id = static_cast<double>(own_id_[static_cast<std::size_t>(mine->agent)]);
    local.column = static_cast<double>(std::find(names.begin(), names.end(), mine->column) - names.begin());
    local.value = mine->value;
  }
  std::vector<Found> all(static_cast<std::size_t>(size_));
  {
    CommTimer t;
    check(MPI_Allgather(&local, 3, MPI_DOUBLE, all.data(), 3, MPI_DOUBLE, MPI_COMM_WORLD), "MPI_Allgather (guard)");
  }
  const Found* best = &all[0];
  for (const Found& f : all)
    if (f.id < best->id) best = &f;
  if (std::isfinite(best->id))
    return sim::NonFinite{names[static_cast<std::size_t>(best->column)], static_cast<std::int64_t>(best->id),
                          best->value};
  // The predator is replicated: every rank finds the same.
  if (mine && mine->agent < 0) return mine;
  return std::nullopt;
}

void Domain::gather(sim::FleetState* g, std::vector<std::int32_t>* rows, std::vector<std::uint8_t>* counts,
                    std::vector<std::uint8_t>* active) {
  g_comm_s = 0;
  const std::size_t rb = sizeof(std::uint64_t) + columns_bytes(nav_) + n_max_ * sizeof(std::int32_t) + 2;
  std::vector<char> buf(own_.n * rb);
  for (std::size_t i = 0; i < own_.n; ++i) {
    char* o = buf.data() + i * rb;
    std::memcpy(o, &own_id_[i], sizeof(std::uint64_t));
    o += sizeof(std::uint64_t);
    pack_columns(own_, i, nav_, o);
    std::memcpy(o, own_rows_.data() + i * n_max_, n_max_ * sizeof(std::int32_t));
    o += n_max_ * sizeof(std::int32_t);
    *o++ = static_cast<char>(own_count_[i]);
    *o++ = static_cast<char>(own_active_[i]);
  }
  const int mine = static_cast<int>(buf.size());
  std::vector<int> sizes(static_cast<std::size_t>(size_)), displs(static_cast<std::size_t>(size_) + 1, 0);
  {
    CommTimer t;
    check(MPI_Gather(&mine, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Gather (sizes)");
  }
  for (std::size_t r = 0; r < sizes.size(); ++r) displs[r + 1] = displs[r] + sizes[r];
  std::vector<char> all(rank_ == 0 ? static_cast<std::size_t>(displs.back()) : 0);
  {
    CommTimer t;
    check(MPI_Gatherv(buf.data(), mine, MPI_BYTE, all.data(), sizes.data(), displs.data(), MPI_BYTE, 0, MPI_COMM_WORLD),
          "MPI_Gatherv (state)");
  }
  if (rank_ != 0) stats_.gather_bytes += mine;
  stats_.comm_s += g_comm_s;
  if (rank_ != 0 || g == nullptr) return;
  // Rank 0: every agent into its id's slot.
  const std::size_t m = all.size() / rb;
  g->predator = own_.predator;
  rows->assign(n_ * n_max_, -1);
  counts->assign(n_, 0);
  active->assign(n_, 1);
  for (std::size_t j = 0; j < m; ++j) {
    const char* in = all.data() + j * rb;
    const std::uint64_t id = record_id(in);
    in += sizeof(std::uint64_t);
    unpack_columns(*g, id, nav_, in);
    std::memcpy(rows->data() + id * n_max_, in, n_max_ * sizeof(std::int32_t));
    in += n_max_ * sizeof(std::int32_t);
    (*counts)[id] = static_cast<std::uint8_t>(*in++);
    (*active)[id] = static_cast<std::uint8_t>(*in++);
  }
}

void Domain::restore(const sim::FleetState* g, const std::int32_t* rows, const std::uint8_t* counts) {
  // Rank 0 sends the whole checkpointed state to every rank once; each keeps its strip.
  const std::size_t rb = columns_bytes(nav_);
  std::vector<char> buf;
  std::vector<double> pred;
  if (rank_ == 0) {
    buf.resize(n_ * rb);
    for (std::size_t i = 0; i < n_; ++i) {
      char* o = buf.data() + i * rb;
      pack_columns(*g, i, nav_, o);
    }
    pred = pack_predator(g->predator);
  } else {
    buf.resize(n_ * rb);
    pred = pack_predator(own_.predator);
  }
  std::vector<std::int32_t> r(n_ * n_max_);
  std::vector<std::uint8_t> c(n_);
  if (rank_ == 0) {
    std::copy(rows, rows + n_ * n_max_, r.begin());
    std::copy(counts, counts + n_, c.begin());
  }
  {
    CommTimer t;
    check(MPI_Bcast(buf.data(), static_cast<int>(buf.size()), MPI_BYTE, 0, MPI_COMM_WORLD), "MPI_Bcast (restore)");
    check(MPI_Bcast(pred.data(), static_cast<int>(pred.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD), "MPI_Bcast (restore)");
    check(MPI_Bcast(r.data(), static_cast<int>(r.size()), MPI_INT32_T, 0, MPI_COMM_WORLD), "MPI_Bcast (restore)");
    check(MPI_Bcast(c.data(), static_cast<int>(c.size()), MPI_UINT8_T, 0, MPI_COMM_WORLD), "MPI_Bcast (restore)");
  }
  sim::FleetState all;
  all.resize(n_, nav_);
  all.n = n_;
  for (std::size_t i = 0; i < n_; ++i) {
    const char* in = buf.data() + i * rb;
    unpack_columns(all, i, nav_, in);
  }
  unpack_predator(pred, all.predator);
  set_cuts(std::vector<double>(all.x.begin(), all.x.end()));
  keep_owned(all, r.data(), c.data());
}

void Domain::report_stats() {
  const DomainStats& s = stats_;
  const double steps = s.steps > 0 ? static_cast<double>(s.steps) : 1.0;
  double mine[9] = {s.owned_sum / steps,
                    s.ghost_sum / steps,
                    s.halo_bytes_sent / steps,
                    s.comm_s,
                    s.navigate_s,
                    s.advance_s,
                    s.gather_bytes,
                    static_cast<double>(s.rebalances),
                    static_cast<double>(s.migrated_in)};
  std::vector<double> all(9 * static_cast<std::size_t>(size_));
  MPI_Gather(mine, 9, MPI_DOUBLE, all.data(), 9, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  if (rank_ != 0) return;
  for (int r = 0; r < size_; ++r) {
    const double* v = all.data() + 9 * r;
    std::fprintf(stderr,
                 "shoal: mpi stats: rank %d: %lld steps, %.0f owned and %.0f ghosts per step, %.0f halo bytes sent "
                 "per step, %.3f s in MPI, %.3f s navigate, %.3f s advance, %.0f bytes gathered to rank 0, %.0f "
                 "rebalances, %.0f agents migrated in\n",
                 r, static_cast<long long>(s.steps), v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
  }
}

}  // namespace shoal::mpi
