#include "kernels/integrate.hpp"

#include <atomic>
#include <cmath>

#include "kernels/control_law.hpp"
#include "kernels/parallel.hpp"
#include "kernels/sincos.hpp"
#include "kernels/unicycle.hpp"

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

LoopRate loop_rate(const ControlParams& p, Mode mode, const LoopState& s, const Reference& r,
                   double delta_x, double delta_y) {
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

void closed_loop_rk4_range(const ControlParams& p, const ControlView& v, const PoseColumns& out,
                           std::size_t begin, std::size_t end) {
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
  for_blocks(v.x.size(), [&](std::size_t, std::size_t b, std::size_t e) {
    closed_loop_rk4_range(p, v, out, b, e);
  });
}

namespace {

// The arc factors of arc_step for phi = w h: sin(phi)/phi, (1 - cos(phi))/phi (Taylor below 1e-4,
// as in arc_step), and the rotation (cos phi, sin phi) that advances the unit heading.
struct ArcFactors {
  double sinc, cosc, cp, sp;
};
inline ArcFactors arc_factors(double phi) {
  ArcFactors f;
  if (std::fabs(phi) <= 0.78) {
    // No reduction needed: the fdlibm polynomials of sincos_poly give sin(phi)/phi and
    // (1 - cos(phi))/phi directly, with no division and exact (1, 0) on a straight line.
    const double z = phi * phi;
    const double sr = 8.33333333332248946124e-03 +
                      z * (-1.98412698298579493134e-04 +
                           z * (2.75573137070700676789e-06 +
                                z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)));
    const double cr = z * (4.16666666666666019037e-02 +
                           z * (-1.38888888888741095749e-03 +
                                z * (2.48015872894767294178e-05 +
                                     z * (-2.75573143513906633035e-07 +
                                          z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
    const double sp = -1.66666666666666324348e-01 + z * sr;  // sin = phi + phi z sp
    const double hz = 0.5 * z, w = 1.0 - hz;                  // cos = 1 - z/2 + z cr
    f.sinc = 1.0 + z * sp;
    f.cosc = phi * (0.5 - cr);
    f.sp = phi + (z * phi) * sp;
    f.cp = w + (((1.0 - w) - hz) + z * cr);
    return f;
  }
  sincos_poly(phi, f.sp, f.cp);
  f.sinc = f.sp / phi;
  f.cosc = (1.0 - f.cp) / phi;
  return f;
}

}  // namespace

int zoh_substeps_range(const ControlParams& p, const ZohView& v, int substeps, bool resync, std::size_t begin,
                       std::size_t end) {
  const bool has_delta = !v.delta_x.empty();
  const InputLimits& lim = p.limits;
  const double h = p.h;
  const double du1 = lim.du1_max * h, du2 = lim.du2_max * h;
  int first_flag = -1;
  for (std::size_t i = begin; i < end; ++i) {
    const auto mode = static_cast<Mode>(v.mode[i]);
    double x = v.x[i], y = v.y[i], th = v.theta[i];
    double xd = v.xd[i], yd = v.yd[i], thd = v.thetad[i];
    double c, s, cd, sd;
    if (resync) {
      sincos_poly(th, s, c);
      sincos_poly(thd, sd, cd);
    } else {
      c = v.cos_theta[i], s = v.sin_theta[i], cd = v.cos_thetad[i], sd = v.sin_thetad[i];
    }
    const double vd = v.vd[i], wd = v.wd[i];
    // The reference's inputs are constant over the navigation step: its arc factors once per call.
    const ArcFactors rf = arc_factors(wd * h);
    const double phid = wd * h, dd = vd * h;
    const bool captured = mode == Mode::kCaptured;
    const BacksteppingGains& k = mode == Mode::kEvade ? p.evade : p.forage;
    const bool push = mode == Mode::kEvade && has_delta;
    const double pdx = push ? v.delta_x[i] : 0.0, pdy = push ? v.delta_y[i] : 0.0;
    double u1 = v.u1[i], u2 = v.u2[i];
    std::uint8_t flag = 0;
    int k_sub = 0;
    for (; k_sub < substeps; ++k_sub) {
      // Controller (zero-order hold): control_range's backstepping with the trig as products.
      double in1 = 0.0, in2 = 0.0;
      if (!captured) {
        const double ex = xd - x, ey = yd - y;
        const double zx = c * ex + s * ey, zy = -s * ex + c * ey;
        const double czt = cd * c + sd * s;  // cos(thetad - theta)
        const double szt = sd * c - cd * s;  // sin(thetad - theta)
        in1 = vd * czt + k.k1 * zx;                       // (5.12) / (5.31)
        in2 = k.k2 * vd * zy + wd + k.k3 * vd * szt;
        if (push) in1 += p.gamma2 * (pdx * c + pdy * s);  // (5.30), as in control_range
        if (lim.enabled) {
          in1 = clamp_to(in1, u1 - du1, u1 + du1);
          in2 = clamp_to(in2, u2 - du2, u2 + du2);
          in1 = clamp_to(in1, -lim.u1_max, lim.u1_max);
          in2 = clamp_to(in2, -lim.u2_max, lim.u2_max);
        }
        if (!std::isfinite(in1) || !std::isfinite(in2)) flag |= kFlagNonFinite;
      }
      u1 = in1;
      u2 = in2;
      // Plant on its exact arc (arc_step), heading rotated by (cos phi, sin phi).
      const double phi = u2 * h;
      const ArcFactors f = arc_factors(phi);
      const double d = u1 * h;
      x = x + d * (c * f.sinc - s * f.cosc);
      y = y + d * (s * f.sinc + c * f.cosc);
      th = wrap_angle(th + phi);
      const double cn = c * f.cp - s * f.sp, sn = s * f.cp + c * f.sp;
      c = cn;
      s = sn;
      // Reference on its exact arc.
      xd = xd + dd * (cd * rf.sinc - sd * rf.cosc);
      yd = yd + dd * (sd * rf.sinc + cd * rf.cosc);
      thd = wrap_angle(thd + phid);
      const double cdn = cd * rf.cp - sd * rf.sp, sdn = sd * rf.cp + cd * rf.sp;
      cd = cdn;
      sd = sdn;
      if (flag) break;
    }
    v.x[i] = x;
    v.y[i] = y;
    v.theta[i] = th;
    v.cos_theta[i] = c;
    v.sin_theta[i] = s;
    v.xd[i] = xd;
    v.yd[i] = yd;
    v.thetad[i] = thd;
    v.cos_thetad[i] = cd;
    v.sin_thetad[i] = sd;
    v.u1[i] = u1;
    v.u2[i] = u2;
    if (captured) v.x3[i] = 0.0;
    if (flag) {
      v.flags[i] |= flag;
      if (first_flag < 0 || k_sub < first_flag) first_flag = k_sub;
    }
  }
  return first_flag;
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
