#include "sim/state_hash.hpp"

#include <cstring>

namespace shoal::sim {
namespace {

struct Fnv {
  std::uint64_t h = 0xcbf29ce484222325ull;
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
  }
  template <class C>
  void column(const C& c) {
    const std::uint64_t n = c.size();
    bytes(&n, sizeof n);
    bytes(c.data(), c.size() * sizeof(typename C::value_type));
  }
};

}  // namespace

std::uint64_t state_hash(const FleetState& s) {
  Fnv f;
  for (const Column<double>* c : {&s.x, &s.y, &s.theta, &s.u1, &s.u2, &s.x3, &s.xd, &s.yd, &s.thetad, &s.vd, &s.wd,
                                  &s.wf_x, &s.wf_y, &s.wp_x, &s.wp_y, &s.wp_prev_x, &s.wp_prev_y, &s.vg_x, &s.vg_y,
                                  &s.v_x, &s.v_y, &s.delta_x, &s.delta_y, &s.evade_x0, &s.evade_y0})
    f.column(*c);
  f.column(s.mode);
  f.column(s.flags);
  f.column(s.caught);
  const PredatorState& q = s.predator;
  const double pq[] = {q.x, q.y, q.theta, q.u1, q.u2, q.xd, q.yd, q.thetad, q.vd, q.wd, q.wn_x, q.wn_y};
  f.bytes(pq, sizeof pq);
  f.bytes(&q.target, sizeof q.target);
  return f.h;
}

}  // namespace shoal::sim
