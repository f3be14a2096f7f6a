#include "kernels/neighbors_reference.hpp"

#include <limits>

namespace shoal::kernels {

namespace {

bool present(const ReferencePoints& pts, std::size_t j) { return pts.active.empty() || pts.active[j] != 0; }

// (a_d2, a_id) < (b_d2, b_id) lexicographically.
bool before(double a_d2, std::int32_t a_id, double b_d2, std::int32_t b_id) {
  return a_d2 < b_d2 || (a_d2 == b_d2 && a_id < b_id);
}

}  // namespace

void neighbors_reference(const ReferencePoints& pts, double radius, std::size_t n_max,
                         std::span<std::int32_t> neighbors, std::span<std::uint8_t> count) {
  const std::size_t n = pts.x.size();
  const double r2 = radius * radius;
  double d2s[256];
  for (std::size_t i = 0; i < n; ++i) {
    std::int32_t* row = neighbors.data() + i * n_max;
    std::size_t k = 0;
    if (present(pts, i)) {
      for (std::size_t j = 0; j < n; ++j) {
        if (j == i || !present(pts, j)) continue;
        const double dx = pts.x[j] - pts.x[i];
        const double dy = pts.y[j] - pts.y[i];
        const double d2 = dx * dx + dy * dy;
        if (!(d2 <= r2)) continue;
        const auto id = static_cast<std::int32_t>(j);
        // Plain sorted insertion; a full row drops its last (largest) element.
        if (k == n_max && (n_max == 0 || !before(d2, id, d2s[k - 1], row[k - 1]))) continue;
        std::size_t pos = 0;
        while (pos < k && before(d2s[pos], row[pos], d2, id)) ++pos;
        if (k < n_max) ++k;
        for (std::size_t m = k - 1; m > pos; --m) {
          d2s[m] = d2s[m - 1];
          row[m] = row[m - 1];
        }
        d2s[pos] = d2;
        row[pos] = id;
      }
    }
    for (std::size_t m = k; m < n_max; ++m) row[m] = -1;
    count[i] = static_cast<std::uint8_t>(k);
  }
}

std::size_t within_reference(const ReferencePoints& pts, double qx, double qy, double radius,
                             std::span<std::int32_t> out) {
  const double r2 = radius * radius;
  std::size_t k = 0;
  for (std::size_t j = 0; j < pts.x.size(); ++j) {
    if (!present(pts, j)) continue;
    const double dx = pts.x[j] - qx;
    const double dy = pts.y[j] - qy;
    if (dx * dx + dy * dy <= r2) {
      if (k < out.size()) out[k] = static_cast<std::int32_t>(j);
      ++k;
    }
  }
  return k;
}

std::int32_t nearest_reference(const ReferencePoints& pts, double qx, double qy, std::int32_t exclude_id) {
  double best_d2 = std::numeric_limits<double>::infinity();
  std::int32_t best = -1;
  for (std::size_t j = 0; j < pts.x.size(); ++j) {
    const auto id = static_cast<std::int32_t>(j);
    if (id == exclude_id || !present(pts, j)) continue;
    const double dx = pts.x[j] - qx;
    const double dy = pts.y[j] - qy;
    const double d2 = dx * dx + dy * dy;
    // The first comparable candidate wins outright (even at an infinite distance); NaN never does.
    if (best < 0 ? d2 <= best_d2 : before(d2, id, best_d2, best)) {
      best_d2 = d2;
      best = id;
    }
  }
  return best;
}

}  // namespace shoal::kernels
