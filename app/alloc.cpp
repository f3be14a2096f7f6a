// The program's operator new: the default one, except that a failure says how much could not be
// allocated (sim::AllocationError, a std::bad_alloc) instead of a bare std::bad_alloc, so that
// `ulimit -v` ends a run with a line saying what was asked for.
#include <cstdlib>
#include <new>

#include "core/alloc_error.hpp"

// ThreadSanitizer's runtime (linked statically by clang) defines these itself: a TSan build keeps
// its own (scripts/sanitize.sh tsan), with the plain std::bad_alloc.
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SHOAL_TSAN_NEW 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define SHOAL_TSAN_NEW 1
#endif

#ifndef SHOAL_TSAN_NEW
void* operator new(std::size_t n) {
  if (n == 0) n = 1;
  while (true) {
    if (void* p = std::malloc(n)) return p;
    std::new_handler h = std::get_new_handler();
    if (h == nullptr) throw shoal::sim::AllocationError(n, nullptr);
    h();
  }
}

void* operator new[](std::size_t n) { return ::operator new(n); }

void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#endif  // SHOAL_TSAN_NEW
