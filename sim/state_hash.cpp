#include "sim/state_hash.hpp"

#include <cstring>
#include <type_traits>

namespace shoal::sim {
namespace {

struct Fnv {
  std::uint64_t h = 0xcbf29ce484222325ull;
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
  }
  template <class C>
  void column(const C& c) {
    const std::uint64_t n = c.size();
    bytes(&n, sizeof n);
    bytes(c.data(), c.size() * sizeof(typename C::value_type));
  }
};

}  // namespace

std::uint64_t state_hash(const FleetState& s) {
  Fnv f;
  // Every column of the registry but the derived ones (unit headings are recomputed from the
  // angles): the real-valued columns first, then the byte columns (the order the pinned hashes use).
  auto columns_of = [&](auto type_tag) {
    using Want = decltype(type_tag);
    FleetState::for_each_column(s, [&](const ColumnInfo& c, const auto& col) {
      if constexpr (std::is_same_v<typename std::decay_t<decltype(col)>::value_type, Want>)
        if (c.tag != ColumnTag::kDerived) f.column(col);
    });
  };
  columns_of(double{});
  columns_of(std::uint8_t{});
  PredatorState::for_each_field(s.predator, [&](const ColumnInfo& c, const double& v) {
    if (c.tag != ColumnTag::kDerived) f.bytes(&v, sizeof v);
  });
  f.bytes(&s.predator.target, sizeof s.predator.target);
  return f.h;
}

}  // namespace shoal::sim
