#pragma once
// The one way kernels go parallel: a fixed block partition run by an OpenMP parallel for.
#include <algorithm>
#include <cstddef>

namespace shoal::kernels {

/// Items per block handed to one range call. Fixed, so any per-block partial result (a reduction)
/// is combined in the same order whatever the thread count.
inline constexpr std::size_t kBlock = 2048;

/// Number of blocks of `block` items that cover n items.
constexpr std::size_t block_count(std::size_t n, std::size_t block = kBlock) { return (n + block - 1) / block; }

/// Runs f(block, begin, end) for every block of `block` items of [0, n) on the OpenMP team (static
/// schedule). A pass whose per-block partials cost more than its items (a histogram per block)
/// takes blocks of a multiple of kBlock; everything else takes kBlock.
template <class F>
void for_blocks(std::size_t n, std::size_t block, F&& f) {
  const auto nb = static_cast<std::ptrdiff_t>(block_count(n, block));
  // One block runs inline: an OpenMP region per call would dominate small fleets.
#pragma omp parallel for schedule(static) if (nb > 1)
  for (std::ptrdiff_t b = 0; b < nb; ++b) {
    const std::size_t begin = static_cast<std::size_t>(b) * block;
    f(static_cast<std::size_t>(b), begin, std::min(n, begin + block));
  }
}

/// for_blocks over blocks of kBlock items.
template <class F>
void for_blocks(std::size_t n, F&& f) {
  for_blocks(n, kBlock, static_cast<F&&>(f));
}

}  // namespace shoal::kernels
