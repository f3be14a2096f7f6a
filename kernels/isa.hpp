#pragma once
// The one instruction-set dispatch of the vectorised kernels (the kNN query in neighbors.cpp, the
// substeps in zoh_lanes.cpp, the ATC adapt in diffusion.cpp, the potential field and reunion row in
// navigation.cpp, the metrics' pair pass in sim/metrics.cpp): which copies exist, the CPU feature
// test that picks one, and the target attributes each copy is compiled with. Every copy is the
// same source compiled for a wider vector unit, or intrinsics doing the same IEEE operations, with
// no FMA (and -ffp-contract=off), so every copy gives the same bits; tests run each copy the CPU
// supports against the scalar reference.
#include <cstdint>

namespace shoal::kernels {

/// Instruction sets the vectorised kernels are compiled for (function multiversioning).
enum class SimdIsa : std::uint8_t {
  kAuto = 0,    ///< the widest one the CPU supports (what the kernels' plain entry points use)
  kSse2 = 1,    ///< baseline x86-64
  kAvx2 = 2,    ///< AVX2, no FMA
  kAvx512 = 3,  ///< AVX-512F with VL (256- and 128-bit forms of the AVX-512 instructions) and DQ, no FMA
};

/// The attributes of each copy (on a function definition). AVX-512 copies get VL too: GCC then
/// uses the masked 256-bit forms for short loops and the 64-bit compares for blends.
#define SHOAL_TARGET_AVX2 [[gnu::target("avx2")]]
#define SHOAL_TARGET_AVX512 [[gnu::target("avx512f,avx512vl")]]
/// The AVX-512 copy of a kernel whose lanes multiply and convert 64-bit integers (the ATC adapt's
/// noise): DQ has those as single instructions (vpmullq, vcvtuqq2pd), which F emulates in three
/// to five. Every CPU with AVX-512VL has DQ too. The other kernels keep F and VL: with DQ and BW
/// the kNN query measured 4 % slower and the step no faster.
#define SHOAL_TARGET_AVX512_DQ [[gnu::target("avx512f,avx512vl,avx512dq")]]
/// The AVX2 copy of a kernel that counts mask bits (every AVX2 CPU has POPCNT; integer only).
#define SHOAL_TARGET_AVX2_POPCNT [[gnu::target("avx2,popcnt")]]
/// The AVX-512 copy of a kernel that counts mask bits (every AVX-512 CPU has POPCNT; integer only).
#define SHOAL_TARGET_AVX512_POPCNT [[gnu::target("avx512f,avx512vl,popcnt")]]

/// True when this CPU can run `isa` (kAuto and kSse2 always): the feature tests matching the
/// SHOAL_TARGET_* attributes above.
inline bool simd_isa_supported(SimdIsa isa) {
  switch (isa) {
    case SimdIsa::kAvx2:
      return __builtin_cpu_supports("avx2") != 0 && __builtin_cpu_supports("popcnt") != 0;
    case SimdIsa::kAvx512:
      return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512vl") != 0 &&
             __builtin_cpu_supports("avx512dq") != 0 && __builtin_cpu_supports("popcnt") != 0;
    default:
      return true;
  }
}

/// The widest supported copy, tested once per process.
inline SimdIsa best_simd_isa() {
  static const SimdIsa best = simd_isa_supported(SimdIsa::kAvx512) ? SimdIsa::kAvx512
                              : simd_isa_supported(SimdIsa::kAvx2) ? SimdIsa::kAvx2
                                                                   : SimdIsa::kSse2;
  return best;
}

/// kAuto resolved to best_simd_isa(); an unsupported request falls back to the best supported one
/// (callers that must not fall back test simd_isa_supported first).
inline SimdIsa resolve_simd_isa(SimdIsa isa) {
  return isa == SimdIsa::kAuto || !simd_isa_supported(isa) ? best_simd_isa() : isa;
}

}  // namespace shoal::kernels
