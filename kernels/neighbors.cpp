#include "kernels/neighbors.hpp"

#include <algorithm>

#include "kernels/parallel.hpp"
#include "kernels/types.hpp"

namespace shoal::kernels {

void neighbors_range(const NeighborParams& p, const GridView& g, const NeighborView& v, std::size_t begin,
                     std::size_t end) {
  const std::size_t n_max = p.n_max;
  if (n_max == 0 || n_max > kMaxNearest) return;
  const std::int32_t* __restrict eid = g.id.data();
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  std::int32_t* __restrict out = v.neighbors.data();
  std::uint8_t* __restrict cnt = v.count.data();
  double d2s[kMaxNearest];
  for (std::size_t s = begin; s < end; ++s) {
    const std::int32_t self = eid[s];
    std::int32_t* __restrict row = out + static_cast<std::size_t>(self) * n_max;
    std::size_t k = 0;
    // Insertion into a row kept sorted by (d2, id): the kept set and its order are a function of
    // the candidates alone, not of the order the cells are visited in.
    for_each_within(g, ex[s], ey[s], p.radius, [&](std::int32_t id, double, double, double d2) {
      if (id == self) return;
      if (k == n_max && !(d2 < d2s[k - 1] || (d2 == d2s[k - 1] && id < row[k - 1]))) return;
      std::size_t j = k < n_max ? k++ : n_max - 1;
      while (j > 0 && (d2 < d2s[j - 1] || (d2 == d2s[j - 1] && id < row[j - 1]))) {
        d2s[j] = d2s[j - 1];
        row[j] = row[j - 1];
        --j;
      }
      d2s[j] = d2;
      row[j] = id;
    });
    for (std::size_t j = k; j < n_max; ++j) row[j] = -1;
    cnt[self] = static_cast<std::uint8_t>(k);
  }
}

void neighbors(const NeighborParams& p, const GridView& g, const NeighborView& v) {
  const std::size_t n = v.count.size();
  const std::size_t n_max = p.n_max;
  if (n_max > kMaxNearest) {
    // A real capacity problem: the count is one byte. Report it on every agent, write empty rows.
    for_blocks(n, [&](std::size_t, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        v.count[i] = 0;
        if (!v.flags.empty()) v.flags[i] |= kFlagNeighborOverflow;
      }
    });
    return;
  }
  if (g.size() < n || n_max == 0) {
    // Some agents are not in the grid (inactive, or the grid failed): clear every row first.
    for_blocks(n, [&](std::size_t, std::size_t b, std::size_t e) {
      std::fill(v.neighbors.begin() + static_cast<std::ptrdiff_t>(b * n_max),
                v.neighbors.begin() + static_cast<std::ptrdiff_t>(e * n_max), -1);
      std::fill(v.count.begin() + static_cast<std::ptrdiff_t>(b), v.count.begin() + static_cast<std::ptrdiff_t>(e),
                std::uint8_t{0});
    });
  }
  if (n_max == 0) return;
  for_blocks(g.size(), [&](std::size_t, std::size_t b, std::size_t e) { neighbors_range(p, g, v, b, e); });
}

}  // namespace shoal::kernels
