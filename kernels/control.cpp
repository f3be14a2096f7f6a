#include "kernels/control.hpp"

#include <cmath>

#include "kernels/control_law.hpp"
#include "kernels/parallel.hpp"
#include "kernels/types.hpp"

namespace shoal::kernels {

void control_range(const ControlParams& p, const ControlView& v, std::size_t begin, std::size_t end) {
  const bool has_delta = !v.delta_x.empty();
  const InputLimits& lim = p.limits;
  for (std::size_t i = begin; i < end; ++i) {
    const auto mode = static_cast<Mode>(v.mode[i]);
    if (mode == Mode::kCaptured) {
      v.u1[i] = 0.0;
      v.u2[i] = 0.0;
      v.x3[i] = 0.0;
      continue;
    }
    const Pose q{v.x[i], v.y[i], v.theta[i]};
    const Reference r{v.xd[i], v.yd[i], v.thetad[i], v.vd[i], v.wd[i]};
    Inputs in;
    if (p.law == ControlLaw::kBackstepping) {
      in = backstepping(mode == Mode::kEvade ? p.evade : p.forage, q, r);
    } else if (!feedback_linearization(p, q, v.x3[i], r, in)) {
      v.flags[i] |= kFlagFlSingular;
    }
    if (mode == Mode::kEvade && has_delta) {
      // (5.30) [choice]: delta is a vector and u1 a scalar; add its component along the heading.
      in.u1 += p.gamma2 * (v.delta_x[i] * std::cos(q.theta) + v.delta_y[i] * std::sin(q.theta));
    }
    if (lim.enabled) {
      // 5.4: rate bound first (relative to the input held over the last substep), then magnitude.
      const double du1 = lim.du1_max * p.h, du2 = lim.du2_max * p.h;
      if (p.law == ControlLaw::kFeedbackLinearization) {
        in.u3 = clamp_to(in.u3, -lim.du1_max, lim.du1_max);
      } else {
        in.u1 = clamp_to(in.u1, v.u1[i] - du1, v.u1[i] + du1);
      }
      in.u2 = clamp_to(in.u2, v.u2[i] - du2, v.u2[i] + du2);
      in.u1 = clamp_to(in.u1, -lim.u1_max, lim.u1_max);
      in.u2 = clamp_to(in.u2, -lim.u2_max, lim.u2_max);
    }
    if (p.law == ControlLaw::kFeedbackLinearization) {
      // The plant moves with the x3 held over this substep; the extension state then advances.
      double x3 = v.x3[i] + p.h * in.u3;
      if (lim.enabled) x3 = clamp_to(x3, -lim.u1_max, lim.u1_max);
      v.x3[i] = x3;
    }
    if (!std::isfinite(in.u1) || !std::isfinite(in.u2)) v.flags[i] |= kFlagNonFinite;
    v.u1[i] = in.u1;
    v.u2[i] = in.u2;
  }
}

void control(const ControlParams& p, const ControlView& v) {
  for_blocks(v.x.size(), [&](std::size_t, std::size_t b, std::size_t e) { control_range(p, v, b, e); });
}

}  // namespace shoal::kernels
