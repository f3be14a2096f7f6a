#pragma once
// Aligned, contiguous columns for the structure-of-arrays state.
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <span>
#include <vector>

#include "core/alloc_error.hpp"

namespace shoal::sim {

namespace detail {
/// The line offset within a 4 KiB page of the next large column (see AlignedAllocator).
inline std::atomic<unsigned> g_column_stagger{0};
}  // namespace detail

/// Allocator giving 64-byte (cache line) aligned storage, so SIMD loops start on a boundary.
///
/// A large column (64 KiB or more) also starts at its own line of a 4 KiB page, successive
/// columns on successive lines. Large blocks come from mmap at a page's start, so otherwise every
/// column starts at the same byte of its page and one agent's values share their low 12 address
/// bits in all columns: a loop over agents that reads and writes many columns (the substeps touch
/// about 25) then crowds the same cache sets and meets 4 KiB aliasing between its loads and
/// stores. The substeps ran 3 % slower on such a state at 10^6 (docs/performance-history.md, round 13).
/// Results never depend on addresses.
template <class T>
struct AlignedAllocator {
  using value_type = T;
  static constexpr std::size_t kAlign = 64;
  static constexpr std::size_t kStaggerFrom = std::size_t{1} << 16;  ///< bytes
  static constexpr std::size_t kPage = 4096;
  AlignedAllocator() = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > (std::numeric_limits<std::size_t>::max() - 2 * kPage) / sizeof(T))
      throw AllocationError(std::numeric_limits<std::size_t>::max(), "a column of the simulation state");
    const std::size_t bytes = ((n * sizeof(T) + kAlign - 1) / kAlign) * kAlign;
    if (bytes < kStaggerFrom) {
      void* p = std::aligned_alloc(kAlign, bytes == 0 ? kAlign : bytes);
      if (!p) throw AllocationError(bytes, "a column of the simulation state");
      return static_cast<T*>(p);
    }
    // A page more (aligned_alloc wants a multiple of its alignment), the block's own address kept
    // in the line before the column.
    void* base = std::aligned_alloc(kPage, (bytes + 2 * kPage - 1) / kPage * kPage);
    if (!base) throw AllocationError(bytes, "a column of the simulation state");
    const unsigned k = detail::g_column_stagger.fetch_add(1, std::memory_order_relaxed);
    const std::size_t line = 1 + k % (kPage / kAlign - 1);  // 1 to 63
    unsigned char* column = static_cast<unsigned char*>(base) + line * kAlign;
    std::memcpy(column - sizeof(void*), &base, sizeof(void*));
    return static_cast<T*>(static_cast<void*>(column));
  }
  void deallocate(T* p, std::size_t n) noexcept {
    const std::size_t bytes = ((n * sizeof(T) + kAlign - 1) / kAlign) * kAlign;
    if (bytes < kStaggerFrom) {
      std::free(p);
      return;
    }
    void* base = nullptr;
    std::memcpy(&base, static_cast<unsigned char*>(static_cast<void*>(p)) - sizeof(void*), sizeof(void*));
    std::free(base);
  }
  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept {
    return true;
  }
};

/// One SoA column: n values of T, cache-line aligned.
template <class T>
using Column = std::vector<T, AlignedAllocator<T>>;

}  // namespace shoal::sim
