#pragma once
// A cell list's run of entries in AVX-512 lanes: the one cell test every lane walk over a
// window's runs makes (the kNN query's, kernels/neighbors.cpp; the metrics' pair pass,
// sim/metrics.cpp). x86-64 only; callers run on CPUs with AVX-512F/VL.
#if defined(__x86_64__)
#include <immintrin.h>

#include <cstdint>

#include "kernels/grid.hpp"
#include "kernels/isa.hpp"

namespace shoal::kernels::detail {

/// A run's cells as vectors: its cell row and columns [lo, lo + span].
struct RunCells {
  __m256i row, lo, span;
};

SHOAL_TARGET_AVX512 [[gnu::always_inline]] inline RunCells run_cells(const CellRun& run) {
  return {_mm256_set1_epi32(run.row), _mm256_set1_epi32(static_cast<std::int32_t>(run.lo)),
          _mm256_set1_epi32(static_cast<std::int32_t>(run.span))};
}

/// The lanes of the eight entries from t on that are in the run (t < run end r1).
SHOAL_TARGET_AVX512 [[gnu::always_inline]] inline __mmask8 run_tail(std::int32_t t, std::int32_t r1) {
  const std::int32_t rem = r1 - t;
  return static_cast<__mmask8>(rem >= 8 ? 0xffu : (1u << rem) - 1u);
}

/// The lanes of m whose entries lie in the run's cells (colliding tiles hold others): cell row
/// equal, column in [lo, lo + span] as one unsigned test (it wraps below lo), as query_range's.
SHOAL_TARGET_AVX512 [[gnu::always_inline]] inline __mmask8 in_run_cells(const RunCells& c, __mmask8 m, __m256i cx,
                                                                        __m256i cy) {
  return _mm256_mask_cmpeq_epi32_mask(m, cy, c.row) &
         _mm256_mask_cmple_epu32_mask(m, _mm256_sub_epi32(cx, c.lo), c.span);
}

}  // namespace shoal::kernels::detail
#endif
