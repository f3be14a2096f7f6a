#include "sim/frame.hpp"

#include <algorithm>

namespace shoal::sim {

double interest_near2(double r_p) {
  const double rp = r_p > 0 ? r_p : 10.0;
  return 4.0 * rp * rp;
}

kernels::SummaryPart summarize(const FrameView& f) {
  const std::size_t n = f.x.size(), block = static_cast<std::size_t>(kernels::kSummaryBlock);
  const int predator = f.has_predator ? 1 : 0;
  const double near2 = interest_near2(f.r_p);
  kernels::SummaryPart total;
  kernels::summary_start(total);
  for (std::size_t b = 0; b < n; b += block) {
    kernels::SummaryPart part;
    kernels::summary_start(part);
    for (std::size_t i = b; i < std::min(n, b + block); ++i)
      kernels::summary_add(part, f.x[i], f.y[i], f.mode.empty() ? 0 : f.mode[i], predator, f.predator_x, f.predator_y,
                           near2);
    kernels::summary_join(total, part);
  }
  return total;
}

}  // namespace shoal::sim
