// The vectorised zero-order-hold substeps (zoh_substeps_range of kernels/integrate.hpp): blocks
// of agents, one lane each, every substep for all lanes in one `omp simd` loop, compiled once per
// instruction set (kernels/isa.hpp). Each lane runs the operations of kernels/zoh_agent.hpp (the
// one source of the scalar reference and the GPU kernel) in the same order, spelled out with the
// branches as selects, and its arc polynomial is that header's arc_factors_small; the tests
// compare it bitwise against zoh_substeps_reference_range.
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>

#include "kernels/control.hpp"
#include "kernels/integrate.hpp"
#include "kernels/parallel.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"
#include "kernels/zoh_agent.hpp"

namespace shoal::kernels {

namespace {

// c ? a : b as a bit blend: GCC sinks an operand computed only for one arm into that arm, and
// with -ftrapping-math it then will not if-convert the FP operation back out (the loop stays
// scalar); a blend of bits uses both operands, so they stay unconditional.
inline double select_bits(bool c, double a, double b) {
  const std::uint64_t m = 0 - static_cast<std::uint64_t>(c);
  return std::bit_cast<double>((std::bit_cast<std::uint64_t>(a) & m) | (std::bit_cast<std::uint64_t>(b) & ~m));
}

// wrap_angle for |a| <= kWrapNear, branch-free: there remainder(a, 2 pi) takes n in {-1, 0, 1},
// and a -/+ 2 pi is exact (Sterbenz), so the result is bitwise wrap_angle's.
constexpr double kWrapNear = 9.0;  // < 3 pi
inline double wrap_near(double a) {
  constexpr double kPi = std::numbers::pi, kTwoPi = 2.0 * std::numbers::pi;
  // Both arms and both compares unconditionally: with -ftrapping-math GCC will not speculate an
  // FP operation out of a branch, so a conditional one would keep the lane loop scalar.
  // up = a + 2 pi spelled -(-a - 2 pi): the same value (rounding is symmetric), but -0 for
  // a = -2 pi, as remainder gives (wrap_angle(-2 pi) = -0, not +0).
  const double down = a - kTwoPi, up = -(-a - kTwoPi);
  const bool above = a > kPi, below = a <= -kPi;
  return select_bits(above, down, select_bits(below, up, a));
}

// clamp_to spelled as std::min(std::max(x, lo), hi) is defined: (hi < m) ? hi : m of (x < lo) ? lo : x,
// as values, so the lane loop if-converts.
inline double clamp_sel(double x, double lo, double hi) {
  const double m = select_bits(x < lo, lo, x);
  return select_bits(hi < m, hi, m);
}

// Agents per block of the vectorised kernel: one lane each, the same substep for all lanes in an
// `omp simd` loop. One substep of one lane is a dependent chain of about 40 operations (the
// controller, the clamps, the arc polynomial, the rotation), 100+ cycles of latency, and the
// block's 30 substeps are far more than the out-of-order window holds, so with one AVX-512
// vector per column (8 lanes, as the round-5 kernel had) the core waits on that chain: a block of
// kLanes = 32 gives each substep four independent vectors per column to overlap (AVX-512). The
// lanes never mix, so the width changes no bit.
constexpr int kLanes = 32;
// The width of the AVX2 and SSE2 copies (see zoh_substeps_range_isa).
constexpr int kLanesNarrow = 16;

// The state of a block's lanes that a substep changes, every column a W array.
template <int W>
struct alignas(64) LaneState {
  double x[W], y[W], th[W], c[W], s[W];
  double xd[W], yd[W], thd[W], cd[W], sd[W];
  double u1[W], u2[W];
};

// The lanes of one block: every column a W array, masks as 0.0 / 1.0 so the lane loop is
// all doubles. The state is double-buffered: a substep reads one copy and writes every lane of the
// other (even substeps now -> next, odd ones next -> now), so the lane loop stores its results
// unconditionally and a lane that must keep its state (a rare one, redone in scalar, or a stopped
// one) is put right in the scalar pass after it. Where the loop kept the old values by a select
// per column, that select cost two vector operations (a masked zeroing and an OR) of each 12.
template <int W>
struct alignas(64) Lanes {
  LaneState<W> now, next;
  double vd[W], wd[W];
  double k1[W], k2v[W], k3v[W], pdx[W], pdy[W], push[W], capt[W];
  double rsinc[W], rcosc[W], rcp[W], rsp[W], phid[W], dd[W];
  double alive[W], kflag[W], event[W];
};

// Bits of Lanes::event, the one column the lane loop writes besides the state: what the scalar
// pass after it does for the lane.
constexpr double kEventRare = 1.0;     // redo the plant and reference arcs in scalar
constexpr double kEventFlagged = 2.0;  // a non-finite input: the agent stops at this substep
constexpr double kEventStopped = 4.0;  // stopped at an earlier substep: its state stays as it is

// The controller of one lane in the lane loop (zoh_controller of kernels/zoh_agent.hpp, the branches
// as selects): the inputs (in1, in2) and whether one of them is not finite, from the lane's state S
// before the substep. A pure function of that state, so the scalar pass recomputes it for a lane
// the loop's results do not stand for, with the same operations and so the same bits.
template <bool Limits, bool Plain, int kLanes>
[[gnu::always_inline]] inline void lane_inputs(const ControlParams& p, const Lanes<kLanes>& L,
                                               const LaneState<kLanes>& S, int l, double& in1, double& in2,
                                               bool& nonfinite) {
  constexpr double kMax = std::numeric_limits<double>::max();
  const double x = S.x[l], y = S.y[l], c = S.c[l], s = S.s[l];
  const double xd = S.xd[l], yd = S.yd[l], cd = S.cd[l], sd = S.sd[l];
  const double vd = L.vd[l], wd = L.wd[l];
  const double ex = xd - x, ey = yd - y;
  const double zx = c * ex + s * ey, zy = -s * ex + c * ey;
  const double czt = cd * c + sd * s;
  const double szt = sd * c - cd * s;
  in1 = vd * czt + L.k1[l] * zx;  // (5.12) / (5.31)
  in2 = L.k2v[l] * zy + wd + L.k3v[l] * szt;
  if constexpr (!Plain) {
    const double pushed = in1 + p.gamma2 * (L.pdx[l] * c + L.pdy[l] * s);  // (5.30)
    in1 = select_bits(L.push[l] != 0.0, pushed, in1);
  }
  if constexpr (Limits) {
    const InputLimits& lim = p.limits;
    const double du1 = lim.du1_max * p.h, du2 = lim.du2_max * p.h;
    const double u1 = S.u1[l], u2 = S.u2[l];
    in1 = clamp_sel(in1, u1 - du1, u1 + du1);
    in2 = clamp_sel(in2, u2 - du2, u2 + du2);
    in1 = clamp_sel(in1, -lim.u1_max, lim.u1_max);
    in2 = clamp_sel(in2, -lim.u2_max, lim.u2_max);
  }
  // !isfinite(in1) || !isfinite(in2), as compares (NaN fails <=).
  nonfinite = !((std::fabs(in1) <= kMax) & (std::fabs(in2) <= kMax));
  if constexpr (!Plain) {
    const bool capt = L.capt[l] != 0.0;
    nonfinite = !capt & nonfinite;
    in1 = select_bits(capt, 0.0, in1);
    in2 = select_bits(capt, 0.0, in2);
  }
}

// One substep of a block's lanes from state F into state T (zoh_block_substeps). Every lane of T
// is written: by the lane loop, or by the scalar pass after it for a lane with an event.
template <bool Limits, bool Plain, int kLanes>
[[gnu::always_inline]] inline void zoh_lanes_substep(const ControlParams& p, int ks, Lanes<kLanes>& L,
                                                     const LaneState<kLanes>& F, LaneState<kLanes>& T) {
  const double h = p.h;
  // The lanes with an event, counted in the lane loop (a vector sum: a count, so any order gives it).
  double events = 0.0;
#pragma omp simd reduction(+ : events)
  for (int l = 0; l < kLanes; ++l) {
    const double x = F.x[l], y = F.y[l], c = F.c[l], s = F.s[l];
    const double xd = F.xd[l], yd = F.yd[l], cd = F.cd[l], sd = F.sd[l];
    double in1, in2;
    bool nonfinite;
    lane_inputs<Limits, Plain, kLanes>(p, L, F, l, in1, in2, nonfinite);
    // Plant on its exact arc, heading rotated by (cos phi, sin phi).
    const double phi = in2 * h;
    double sinc, cosc, cp, sp;
    arc_factors_small(phi, sinc, cosc, cp, sp);
    const double d = in1 * h;
    const double a = F.th[l] + phi;
    T.x[l] = x + d * (c * sinc - s * cosc);
    T.y[l] = y + d * (s * sinc + c * cosc);
    T.th[l] = wrap_near(a);
    T.c[l] = c * cp - s * sp;
    T.s[l] = s * cp + c * sp;
    // Reference on its exact arc.
    const double dd = L.dd[l];
    const double ad = F.thd[l] + L.phid[l];
    T.xd[l] = xd + dd * (cd * L.rsinc[l] - sd * L.rcosc[l]);
    T.yd[l] = yd + dd * (sd * L.rsinc[l] + cd * L.rcosc[l]);
    T.thd[l] = wrap_near(ad);
    T.cd[l] = cd * L.rcp[l] - sd * L.rsp[l];
    T.sd[l] = sd * L.rcp[l] + cd * L.rsp[l];
    T.u1[l] = in1;
    T.u2[l] = in2;
    const bool alive = L.alive[l] != 0.0;
    const bool rare =
        alive & !((std::fabs(phi) <= kSmallPhi) & (std::fabs(a) <= kWrapNear) & (std::fabs(ad) <= kWrapNear));
    const bool flagged = alive & nonfinite;
    const double event = select_bits(rare, kEventRare, 0.0) + select_bits(flagged, kEventFlagged, 0.0) +
                         select_bits(!alive, kEventStopped, 0.0);
    L.event[l] = event;
    events += event;
  }
  if (events == 0.0) return;
  for (int l = 0; l < kLanes; ++l) {
    const double event = L.event[l];
    if (event == 0.0) continue;
    if (event == kEventStopped) {
      // Stopped at an earlier substep: the state it stopped with.
      T.x[l] = F.x[l], T.y[l] = F.y[l], T.th[l] = F.th[l], T.c[l] = F.c[l], T.s[l] = F.s[l];
      T.xd[l] = F.xd[l], T.yd[l] = F.yd[l], T.thd[l] = F.thd[l], T.cd[l] = F.cd[l], T.sd[l] = F.sd[l];
      T.u1[l] = F.u1[l], T.u2[l] = F.u2[l];
      continue;
    }
    if (event != kEventFlagged) {
      // A rare lane, whose loop results do not stand: its controller again from the same state,
      // then the plant and reference arcs, in scalar.
      double u1, u2;
      bool nonfinite;
      lane_inputs<Limits, Plain, kLanes>(p, L, F, l, u1, u2, nonfinite);
      const double c = F.c[l], s = F.s[l], cd = F.cd[l], sd = F.sd[l];
      T.u1[l] = u1;
      T.u2[l] = u2;
      const double phi = u2 * h;
      const ArcFactors f = arc_factors(phi);
      const double d = u1 * h;
      T.x[l] = F.x[l] + d * (c * f.sinc - s * f.cosc);
      T.y[l] = F.y[l] + d * (s * f.sinc + c * f.cosc);
      T.th[l] = wrap_angle(F.th[l] + phi);
      T.c[l] = c * f.cp - s * f.sp;
      T.s[l] = s * f.cp + c * f.sp;
      const double dd = L.dd[l];
      T.xd[l] = F.xd[l] + dd * (cd * L.rsinc[l] - sd * L.rcosc[l]);
      T.yd[l] = F.yd[l] + dd * (sd * L.rsinc[l] + cd * L.rcosc[l]);
      T.thd[l] = wrap_angle(F.thd[l] + L.phid[l]);
      T.cd[l] = cd * L.rcp[l] - sd * L.rsp[l];
      T.sd[l] = sd * L.rcp[l] + cd * L.rsp[l];
    }
    if (event >= kEventFlagged) {
      L.kflag[l] = static_cast<double>(ks);
      L.alive[l] = 0.0;
    }
  }
}

// The substeps of one block (zoh_block): Plain = no lane is pushed or captured. The lane loop
// stores the new state and one event word per lane, nothing else; lanes with an event (rare ones:
// an arc or a heading the loop does not cover; flagged ones: a non-finite input; stopped ones)
// are then finished in scalar, when the block has any. Returns the copy that holds the state after
// the last substep.
template <bool Limits, bool Plain, int kLanes>
[[gnu::always_inline]] inline const LaneState<kLanes>& zoh_block_substeps(const ControlParams& p, int substeps,
                                                                          Lanes<kLanes>& L) {
  int ks = 0;
  for (; ks + 1 < substeps; ks += 2) {
    zoh_lanes_substep<Limits, Plain, kLanes>(p, ks, L, L.now, L.next);
    zoh_lanes_substep<Limits, Plain, kLanes>(p, ks + 1, L, L.next, L.now);
  }
  if (ks < substeps) {
    zoh_lanes_substep<Limits, Plain, kLanes>(p, ks, L, L.now, L.next);
    return L.next;
  }
  return L.now;
}

// zoh_substeps_reference_range for agents [i0, i0 + n), n <= kLanes, all lanes at once: the same
// operations in the same order per lane (so bitwise the same results), with the branches turned
// into selects. Lanes past n are captured dummies. The rare cases the lane loop does not cover
// (|phi| > kSmallPhi, a heading beyond kWrapNear, NaN) are flagged per lane and that lane's plant
// and reference are redone in scalar from the same inputs. An agent that raises a flag stops: its
// lanes are no longer committed. Returns the first flagged substep, or -1.
template <bool Limits, int kLanes>
[[gnu::always_inline]] inline int zoh_block(const ControlParams& p, const ZohView& v, int substeps, bool resync,
                                            std::size_t i0, std::size_t n, Lanes<kLanes>& L) {
  const bool has_delta = !v.delta_x.empty();
  const double h = p.h;
  LaneState<kLanes>& S = L.now;
  for (std::size_t l = 0; l < static_cast<std::size_t>(kLanes); ++l) {
    if (l >= n) {  // a dummy lane: captured at the origin, nothing moves
      S.x[l] = S.y[l] = S.th[l] = S.s[l] = S.xd[l] = S.yd[l] = S.thd[l] = S.sd[l] = 0.0;
      S.c[l] = S.cd[l] = 1.0;
      S.u1[l] = S.u2[l] = L.vd[l] = L.wd[l] = L.k1[l] = L.k2v[l] = L.k3v[l] = L.pdx[l] = L.pdy[l] = 0.0;
      L.push[l] = 0.0;
      L.capt[l] = 1.0;
      L.rsinc[l] = L.rcp[l] = 1.0;
      L.rcosc[l] = L.rsp[l] = L.phid[l] = L.dd[l] = 0.0;
      L.alive[l] = 1.0;
      L.kflag[l] = -1.0;
      continue;
    }
    const std::size_t i = i0 + l;
    const auto mode = static_cast<Mode>(v.mode[i]);
    S.x[l] = v.x[i], S.y[l] = v.y[i], S.th[l] = v.theta[i];
    S.xd[l] = v.xd[i], S.yd[l] = v.yd[i], S.thd[l] = v.thetad[i];
    if (!resync) {
      S.c[l] = v.cos_theta[i], S.s[l] = v.sin_theta[i], S.cd[l] = v.cos_thetad[i], S.sd[l] = v.sin_thetad[i];
    }
    L.vd[l] = v.vd[i], L.wd[l] = v.wd[i];
    L.phid[l] = L.wd[l] * h, L.dd[l] = L.vd[l] * h;
    const BacksteppingGains& k = mode == Mode::kEvade ? p.evade : p.forage;
    // k2 vd and k3 vd: the first products of (5.12)'s k2 vd zy and k3 vd szt (left to right), the
    // same over the call, so computed once (the same operation on the same operands).
    L.k1[l] = k.k1, L.k2v[l] = k.k2 * L.vd[l], L.k3v[l] = k.k3 * L.vd[l];
    const bool push = mode == Mode::kEvade && has_delta;
    L.push[l] = push ? 1.0 : 0.0;
    L.pdx[l] = push ? v.delta_x[i] : 0.0, L.pdy[l] = push ? v.delta_y[i] : 0.0;
    L.capt[l] = mode == Mode::kCaptured ? 1.0 : 0.0;
    S.u1[l] = v.u1[i], S.u2[l] = v.u2[i];
    L.alive[l] = 1.0;
    L.kflag[l] = -1.0;
  }
  // The unit headings (at a step's start) and the reference's arc factors of the n agents in one
  // branch-free lane loop: sincos_poly's and arc_factors' polynomial paths, for every lane, then
  // their other paths (a heading beyond kSincosPolyLimit, an arc beyond kSmallPhi, NaN) in scalar
  // for the lanes that take them: the same operations per lane, so the same bits.
  const int nn = static_cast<int>(n);
#pragma omp simd
  for (int l = 0; l < nn; ++l) {
    if (resync) {
      // The reduced argument only where it is used (a heading past the limit may be NaN or huge).
      const double th = S.th[l], thd = S.thd[l];
      sincos_reduced(std::fabs(th) < kSincosPolyLimit ? th : 0.0, S.s[l], S.c[l]);
      sincos_reduced(std::fabs(thd) < kSincosPolyLimit ? thd : 0.0, S.sd[l], S.cd[l]);
    }
    arc_factors_small(L.phid[l], L.rsinc[l], L.rcosc[l], L.rcp[l], L.rsp[l]);
  }
  for (int l = 0; l < nn; ++l) {
    if (resync && !(std::fabs(S.th[l]) < kSincosPolyLimit)) sincos_poly(S.th[l], S.s[l], S.c[l]);
    if (resync && !(std::fabs(S.thd[l]) < kSincosPolyLimit)) sincos_poly(S.thd[l], S.sd[l], S.cd[l]);
    if (!(std::fabs(L.phid[l]) <= kSmallPhi)) {
      const ArcFactors rf = arc_factors(L.phid[l]);
      L.rsinc[l] = rf.sinc, L.rcosc[l] = rf.cosc, L.rcp[l] = rf.cp, L.rsp[l] = rf.sp;
    }
  }
  // A block with no pushed and no captured lane (dummy lanes are captured) skips those selects:
  // they would keep every value, so both loops give the same bits.
  bool plain = n == static_cast<std::size_t>(kLanes);
  for (int l = 0; l < kLanes; ++l) plain = plain & (L.push[l] == 0.0) & (L.capt[l] == 0.0);
  const LaneState<kLanes>& E = plain ? zoh_block_substeps<Limits, true, kLanes>(p, substeps, L)
                                     : zoh_block_substeps<Limits, false, kLanes>(p, substeps, L);
  int first_flag = -1;
  for (std::size_t l = 0; l < n; ++l) {
    const std::size_t i = i0 + l;
    v.x[i] = E.x[l];
    v.y[i] = E.y[l];
    v.theta[i] = E.th[l];
    v.cos_theta[i] = E.c[l];
    v.sin_theta[i] = E.s[l];
    v.xd[i] = E.xd[l];
    v.yd[i] = E.yd[l];
    v.thetad[i] = E.thd[l];
    v.cos_thetad[i] = E.cd[l];
    v.sin_thetad[i] = E.sd[l];
    v.u1[i] = E.u1[l];
    v.u2[i] = E.u2[l];
    if (L.capt[l] != 0.0) v.x3[i] = 0.0;
    if (L.kflag[l] >= 0.0) {
      v.flags[i] |= kFlagNonFinite;
      const int kf = static_cast<int>(L.kflag[l]);
      if (first_flag < 0 || kf < first_flag) first_flag = kf;
    }
  }
  return first_flag;
}

template <bool Limits, int kLanes>
[[gnu::always_inline]] inline int zoh_blocks(const ControlParams& p, const ZohView& v, int substeps, bool resync,
                                             std::size_t begin, std::size_t end) {
  Lanes<kLanes> lanes;
  int first_flag = -1;
  for (std::size_t i = begin; i < end; i += kLanes) {
    const std::size_t n = std::min<std::size_t>(kLanes, end - i);
    const int f = zoh_block<Limits, kLanes>(p, v, substeps, resync, i, n, lanes);
    if (f >= 0 && (first_flag < 0 || f < first_flag)) first_flag = f;
  }
  return first_flag;
}

template <int W>
[[gnu::always_inline]] inline int zoh_range(const ControlParams& p, const ZohView& v, int substeps, bool resync,
                                            std::size_t begin, std::size_t end) {
  return p.limits.enabled ? zoh_blocks<true, W>(p, v, substeps, resync, begin, end)
                          : zoh_blocks<false, W>(p, v, substeps, resync, begin, end);
}

// One copy per instruction set: the same source, so the same operations in the same order; no FMA
// is enabled (and -ffp-contract=off), so every copy gives the same bits.
template <int W>
int zoh_range_sse2(const ControlParams& p, const ZohView& v, int substeps, bool resync, std::size_t begin,
                   std::size_t end) {
  return zoh_range<W>(p, v, substeps, resync, begin, end);
}

template <int W>
SHOAL_TARGET_AVX2 int zoh_range_avx2(const ControlParams& p, const ZohView& v, int substeps, bool resync,
                                     std::size_t begin, std::size_t end) {
  return zoh_range<W>(p, v, substeps, resync, begin, end);
}

template <int W>
SHOAL_TARGET_AVX512 int zoh_range_avx512(const ControlParams& p, const ZohView& v, int substeps, bool resync,
                                         std::size_t begin, std::size_t end) {
  return zoh_range<W>(p, v, substeps, resync, begin, end);
}

template <int W>
int zoh_range_width_isa(SimdIsa isa, const ControlParams& p, const ZohView& v, int substeps, bool resync,
                        std::size_t begin, std::size_t end) {
  switch (resolve_simd_isa(isa)) {
    case SimdIsa::kAvx512:
      return zoh_range_avx512<W>(p, v, substeps, resync, begin, end);
    case SimdIsa::kAvx2:
      return zoh_range_avx2<W>(p, v, substeps, resync, begin, end);
    default:
      return zoh_range_sse2<W>(p, v, substeps, resync, begin, end);
  }
}

}  // namespace

int zoh_substeps_range_isa(SimdIsa isa, const ControlParams& p, const ZohView& v, int substeps, bool resync,
                           std::size_t begin, std::size_t end) {
  // AVX2 and SSE2 have two and four vectors per column at 16 lanes already; 32 measured slower
  // with AVX2 at 10^6 (more L1 traffic, no latency left to hide).
  switch (resolve_simd_isa(isa)) {
    case SimdIsa::kAvx512:
      return zoh_range_avx512<kLanes>(p, v, substeps, resync, begin, end);
    case SimdIsa::kAvx2:
      return zoh_range_avx2<kLanesNarrow>(p, v, substeps, resync, begin, end);
    default:
      return zoh_range_sse2<kLanesNarrow>(p, v, substeps, resync, begin, end);
  }
}

int zoh_substeps_range_lanes_isa(SimdIsa isa, int lanes, const ControlParams& p, const ZohView& v, int substeps,
                                 bool resync, std::size_t begin, std::size_t end) {
  switch (lanes) {
    case 8:
      return zoh_range_width_isa<8>(isa, p, v, substeps, resync, begin, end);
    case 16:
      return zoh_range_width_isa<16>(isa, p, v, substeps, resync, begin, end);
    default:
      return zoh_range_width_isa<kLanes>(isa, p, v, substeps, resync, begin, end);
  }
}

int zoh_substeps_range(const ControlParams& p, const ZohView& v, int substeps, bool resync, std::size_t begin,
                       std::size_t end) {
  return zoh_substeps_range_isa(SimdIsa::kAuto, p, v, substeps, resync, begin, end);
}

int zoh_substeps(const ControlParams& p, const ZohView& v, int substeps, bool resync) {
  // A minimum is the same whatever order the blocks finish in.
  std::atomic<int> first{-1};
  for_blocks(v.x.size(), [&](std::size_t, std::size_t b, std::size_t e) {
    const int f = zoh_substeps_range(p, v, substeps, resync, b, e);
    if (f < 0) return;
    int cur = first.load();
    while ((cur < 0 || f < cur) && !first.compare_exchange_weak(cur, f)) {
    }
  });
  return first.load();
}

}  // namespace shoal::kernels
