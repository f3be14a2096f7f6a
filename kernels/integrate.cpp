#include "kernels/integrate.hpp"

#include <cmath>

#include "kernels/control_law.hpp"
#include "kernels/parallel.hpp"
#include "kernels/unicycle.hpp"
#include "kernels/zoh_agent.hpp"

namespace shoal::kernels {

void arc_range(const ArcView& a, double h, std::size_t begin, std::size_t end) {
  for (std::size_t i = begin; i < end; ++i) {
    const Pose p = arc_step({a.x[i], a.y[i], a.theta[i]}, a.v[i], a.w[i], h);
    a.x[i] = p.x;
    a.y[i] = p.y;
    a.theta[i] = p.theta;
  }
}

void arc(const ArcView& a, double h) {
  for_blocks(a.x.size(), [&](std::size_t, std::size_t b, std::size_t e) { arc_range(a, h, b, e); });
}

namespace {

// State of the continuous closed loop for one agent: pose and, for FL, the extension x3.
struct LoopState {
  double x, y, theta, x3;
};

struct LoopRate {
  double dx, dy, dtheta, dx3;
  Inputs in;
  bool singular;
};

LoopRate loop_rate(const ControlParams& p, Mode mode, const LoopState& s, const Reference& r, double delta_x,
                   double delta_y) {
  const Pose q{s.x, s.y, s.theta};
  LoopRate d{};
  if (p.law == ControlLaw::kBackstepping) {
    d.in = backstepping(mode == Mode::kEvade ? p.evade : p.forage, q, r);
  } else {
    d.singular = !feedback_linearization(p, q, s.x3, r, d.in);
  }
  if (mode == Mode::kEvade) d.in.u1 += p.gamma2 * (delta_x * std::cos(s.theta) + delta_y * std::sin(s.theta));
  if (p.limits.enabled) {
    d.in.u1 = clamp_to(d.in.u1, -p.limits.u1_max, p.limits.u1_max);
    d.in.u2 = clamp_to(d.in.u2, -p.limits.u2_max, p.limits.u2_max);
  }
  d.dx = d.in.u1 * std::cos(s.theta);
  d.dy = d.in.u1 * std::sin(s.theta);
  d.dtheta = d.in.u2;
  d.dx3 = d.in.u3;
  return d;
}

LoopState add(const LoopState& s, const LoopRate& d, double f) {
  return {s.x + f * d.dx, s.y + f * d.dy, s.theta + f * d.dtheta, s.x3 + f * d.dx3};
}

Reference at(const Reference& r, double tau) {
  const Pose p = arc_step({r.x, r.y, r.theta}, r.v, r.w, tau);
  return {p.x, p.y, p.theta, r.v, r.w};
}

}  // namespace

void closed_loop_rk4_range(const ControlParams& p, const ControlView& v, const PoseColumns& out, std::size_t begin,
                           std::size_t end) {
  const bool has_delta = !v.delta_x.empty();
  const double h = p.h;
  for (std::size_t i = begin; i < end; ++i) {
    const auto mode = static_cast<Mode>(v.mode[i]);
    if (mode == Mode::kCaptured) {
      v.u1[i] = v.u2[i] = v.x3[i] = 0.0;
      continue;
    }
    const Reference r0{v.xd[i], v.yd[i], v.thetad[i], v.vd[i], v.wd[i]};
    const Reference rh = at(r0, 0.5 * h), r1 = at(r0, h);
    const double dx = has_delta ? v.delta_x[i] : 0.0, dy = has_delta ? v.delta_y[i] : 0.0;
    const LoopState s0{v.x[i], v.y[i], v.theta[i], v.x3[i]};
    const LoopRate k1 = loop_rate(p, mode, s0, r0, dx, dy);
    const LoopRate k2 = loop_rate(p, mode, add(s0, k1, 0.5 * h), rh, dx, dy);
    const LoopRate k3 = loop_rate(p, mode, add(s0, k2, 0.5 * h), rh, dx, dy);
    const LoopRate k4 = loop_rate(p, mode, add(s0, k3, h), r1, dx, dy);
    if (k1.singular || k2.singular || k3.singular || k4.singular) v.flags[i] |= kFlagFlSingular;
    const double w = h / 6.0;
    out.x[i] = s0.x + w * (k1.dx + 2.0 * k2.dx + 2.0 * k3.dx + k4.dx);
    out.y[i] = s0.y + w * (k1.dy + 2.0 * k2.dy + 2.0 * k3.dy + k4.dy);
    out.theta[i] = wrap_angle(s0.theta + w * (k1.dtheta + 2.0 * k2.dtheta + 2.0 * k3.dtheta + k4.dtheta));
    if (p.law == ControlLaw::kFeedbackLinearization) {
      v.x3[i] = s0.x3 + w * (k1.dx3 + 2.0 * k2.dx3 + 2.0 * k3.dx3 + k4.dx3);
    }
    v.u1[i] = k1.in.u1;
    v.u2[i] = k1.in.u2;
    if (!std::isfinite(out.x[i]) || !std::isfinite(out.y[i]) || !std::isfinite(out.theta[i])) {
      v.flags[i] |= kFlagNonFinite;
    }
  }
}

void closed_loop_rk4(const ControlParams& p, const ControlView& v, const PoseColumns& out) {
  for_blocks(v.x.size(), [&](std::size_t, std::size_t b, std::size_t e) { closed_loop_rk4_range(p, v, out, b, e); });
}

namespace {

// What zoh_agent_substeps holds constant for agent i: the reference's inputs, the gains of the
// agent's mode, the push (5.30) and the input limits (5.4).
ZohDrive zoh_drive(const ControlParams& p, const ZohView& v, bool has_delta, std::size_t i) {
  const auto mode = static_cast<Mode>(v.mode[i]);
  const BacksteppingGains& k = mode == Mode::kEvade ? p.evade : p.forage;
  ZohDrive d{};
  d.h = p.h;
  d.vd = v.vd[i];
  d.wd = v.wd[i];
  d.k1 = k.k1;
  d.k2 = k.k2;
  d.k3 = k.k3;
  d.captured = mode == Mode::kCaptured;
  d.push = mode == Mode::kEvade && has_delta;
  d.pdx = d.push ? v.delta_x[i] : 0.0;
  d.pdy = d.push ? v.delta_y[i] : 0.0;
  d.gamma2 = p.gamma2;
  d.limits = p.limits.enabled;
  d.u1_max = p.limits.u1_max;
  d.u2_max = p.limits.u2_max;
  d.du1_max = p.limits.du1_max;
  d.du2_max = p.limits.du2_max;
  zoh_drive_derive(d);
  return d;
}

}  // namespace

int zoh_substeps_reference_range(const ControlParams& p, const ZohView& v, int substeps, bool resync, std::size_t begin,
                                 std::size_t end) {
  const bool has_delta = !v.delta_x.empty();
  int first_flag = -1;
  for (std::size_t i = begin; i < end; ++i) {
    ZohAgent a{};
    a.x = v.x[i], a.y = v.y[i], a.th = v.theta[i];
    a.xd = v.xd[i], a.yd = v.yd[i], a.thd = v.thetad[i];
    if (resync) {
      zoh_agent_resync(a);
    } else {
      a.c = v.cos_theta[i], a.s = v.sin_theta[i], a.cd = v.cos_thetad[i], a.sd = v.sin_thetad[i];
    }
    a.u1 = v.u1[i], a.u2 = v.u2[i];
    const ZohDrive d = zoh_drive(p, v, has_delta, i);
    bool nonfinite = false;
    const int k_sub = zoh_agent_substeps(d, substeps, a, nonfinite);
    v.x[i] = a.x;
    v.y[i] = a.y;
    v.theta[i] = a.th;
    v.cos_theta[i] = a.c;
    v.sin_theta[i] = a.s;
    v.xd[i] = a.xd;
    v.yd[i] = a.yd;
    v.thetad[i] = a.thd;
    v.cos_thetad[i] = a.cd;
    v.sin_thetad[i] = a.sd;
    v.u1[i] = a.u1;
    v.u2[i] = a.u2;
    if (d.captured) v.x3[i] = 0.0;
    if (nonfinite) {
      v.flags[i] |= kFlagNonFinite;
      if (first_flag < 0 || k_sub < first_flag) first_flag = k_sub;
    }
  }
  return first_flag;
}

}  // namespace shoal::kernels
