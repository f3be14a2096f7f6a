#pragma once
// Aligned, contiguous columns for the structure-of-arrays state.
#include <cstddef>
#include <cstdlib>
#include <new>
#include <span>
#include <vector>

#include "sim/alloc_error.hpp"

namespace shoal::sim {

/// Allocator giving 64-byte (cache line) aligned storage, so SIMD loops start on a boundary.
template <class T>
struct AlignedAllocator {
  using value_type = T;
  static constexpr std::size_t kAlign = 64;
  AlignedAllocator() = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    const std::size_t bytes = ((n * sizeof(T) + kAlign - 1) / kAlign) * kAlign;
    void* p = std::aligned_alloc(kAlign, bytes == 0 ? kAlign : bytes);
    if (!p) throw AllocationError(bytes, "a column of the simulation state");
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }
  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept { return true; }
};

/// One SoA column: n values of T, cache-line aligned.
template <class T>
using Column = std::vector<T, AlignedAllocator<T>>;

}  // namespace shoal::sim
