#ifndef SHOAL_KERNELS_SOFT_FP64_HPP
#define SHOAL_KERNELS_SOFT_FP64_HPP
// Correctly rounded double division and square root built from multiplication and addition
// alone, for a GPU whose own fp64 division or sqrt is not (GLSL asks them for "at least single
// precision"; gpu/fp64_probe.hpp checks the device, and a backend switches to these where it
// fails). One source for C++ (tests, benchmarks) and GLSL, in the common subset of
// kernels/agent_math.hpp: SHOAL_FN, SHOAL_D, SHOAL_OUT, every double local SHOAL_PRECISE, no
// std:: calls in the bodies. The bits of a double are read and written through the per-language
// macros below (GLSL's unpackDouble2x32 / packDouble2x32, C++'s std::bit_cast): that is exact on
// any device, unlike the arithmetic it replaces.
//
// Method (both functions, every input):
//  1. specials (NaN, infinities, zeros, negative sqrt) by their bits, with x86's NaN rules: an
//     input NaN comes back quieted (the first operand's when both are NaN), an invalid operation
//     gives the default NaN 0xfff8000000000000, so the C++ test can compare every bit;
//  2. the operands scaled to a mantissa m in [1, 2) (sqrt: [1, 4)) and an exponent, from their
//     bits (a subnormal operand first multiplied by 2^54, exactly);
//  3. a reciprocal (or reciprocal square root) by Newton's iteration from a linear seed, the
//     quotient q = ma * y (root s = m * y) and one correction by the remainder: then q is within
//     half an ulp plus a hair of the true value;
//  4. the remainder of the candidate computed exactly (Dekker's two-product, no fma, and
//     Sterbenz's lemma for the subtraction: the remainder of a candidate within an ulp fits in 53
//     bits) and compared with half an ulp: one step up or down, ties to even;
//  5. the result scaled back by two exact multiplications by powers of two. A quotient in the
//     subnormal range is rounded to its multiple of 2^-1074 in step 4 directly (the candidate is
//     rounded to that grid first and compared with the grid's midpoints), so there is no double
//     rounding; overflow gives infinity and a quotient below half of 2^-1074 gives zero.
// Valid range: every double (no input is outside it, so there is nothing to flag). Rounding: to
// nearest, ties to even, IEEE 754's default. tests/test_kernels_soft_fp64.cpp compares both with
// the hardware's / and std::sqrt bit for bit on millions of cases. Requires the device's fp64
// multiplication and addition to be correctly rounded with no contraction (SHOAL_PRECISE), which
// gpu/fp64_probe.hpp checks too.

#ifdef __cplusplus
#include <bit>
#include <cstdint>
#ifndef SHOAL_FN
#define SHOAL_FN inline
#endif
#ifndef SHOAL_D
#define SHOAL_D(x) x
#endif
#ifndef SHOAL_OUT
#define SHOAL_OUT(T) T&
#endif
#ifndef SHOAL_PRECISE
#define SHOAL_PRECISE
#endif
#define SHOAL_UINT std::uint32_t
#define SHOAL_SOFT_HI(x) soft_hi_word(x)
#define SHOAL_SOFT_LO(x) soft_lo_word(x)
#define SHOAL_SOFT_WORDS(hi, lo) soft_from_words(hi, lo)
namespace shoal::kernels {
/// The high and low 32-bit words of a double, and the double of two words (exact).
inline std::uint32_t soft_hi_word(double x) {
  return static_cast<std::uint32_t>(std::bit_cast<std::uint64_t>(x) >> 32);
}
inline std::uint32_t soft_lo_word(double x) { return static_cast<std::uint32_t>(std::bit_cast<std::uint64_t>(x)); }
inline double soft_from_words(std::uint32_t hi, std::uint32_t lo) {
  return std::bit_cast<double>(static_cast<std::uint64_t>(hi) << 32 | lo);
}
#else
#ifndef SHOAL_FN
#define SHOAL_FN
#endif
#ifndef SHOAL_D
#define SHOAL_D(x) x  // gpu/embed_shaders.cmake has already written x as xLF
#endif
#ifndef SHOAL_OUT
#define SHOAL_OUT(T) out T
#endif
#ifndef SHOAL_PRECISE
#define SHOAL_PRECISE precise
#endif
#define SHOAL_UINT uint
#define SHOAL_SOFT_HI(value) unpackDouble2x32(value).y
#define SHOAL_SOFT_LO(value) unpackDouble2x32(value).x
#define SHOAL_SOFT_WORDS(hi, lo) packDouble2x32(uvec2(lo, hi))
#endif

// The constants of the routines, each named once.
const double kSoftSplitter = SHOAL_D(134217729.0);              // 2^27 + 1: Dekker's split into 26-bit halves
const double kSoftTwo52 = SHOAL_D(4503599627370496.0);          // 2^52: (h + 2^52 u) - 2^52 u rounds h to u
const double kSoftTwo54 = SHOAL_D(18014398509481984.0);         // 2^54: a subnormal times it is normal, exactly
const double kSoftUlpBelow2 = SHOAL_D(2.2204460492503131e-16);  // 2^-52: the ulp in [1, 2)
const double kSoftUlpBelow4 = SHOAL_D(4.4408920985006262e-16);  // 2^-51: the ulp in [2, 4)
const double kSoftUlpBelow1 = SHOAL_D(1.1102230246251565e-16);  // 2^-53: the ulp in [0.5, 1)

/// 2^e for -1022 <= e <= 1023, from its bits (exact).
SHOAL_FN double soft_pow2(int e) {
  const SHOAL_UINT high = SHOAL_UINT(e + 1023) << 20;
  return SHOAL_SOFT_WORDS(high, 0u);
}

/// The biased exponent field of x (0 for zeros and subnormals, 2047 for infinities and NaN).
SHOAL_FN int soft_exponent_field(double x) { return int((SHOAL_SOFT_HI(x) >> 20) & 0x7ffu); }

/// |x| with its exponent field set to 1023: the mantissa in [1, 2) of a normal x (exact).
SHOAL_FN double soft_mantissa(double x) {
  return SHOAL_SOFT_WORDS((SHOAL_SOFT_HI(x) & 0x000fffffu) | 0x3ff00000u, SHOAL_SOFT_LO(x));
}

/// True for a NaN, from the bits.
SHOAL_FN bool soft_is_nan(double x) {
  return soft_exponent_field(x) == 2047 && ((SHOAL_SOFT_HI(x) & 0x000fffffu) | SHOAL_SOFT_LO(x)) != 0u;
}

/// A NaN with its quiet bit set (what x86 returns for an input NaN).
SHOAL_FN double soft_quiet(double x) { return SHOAL_SOFT_WORDS(SHOAL_SOFT_HI(x) | 0x00080000u, SHOAL_SOFT_LO(x)); }

/// The exact product a b = p + e: Dekker's split into 26-bit halves, no fma (exact while |a b|
/// stays below 2^996 and above the subnormal range; here the operands are in [0.25, 4]).
SHOAL_FN void soft_two_prod(double a, double b, SHOAL_OUT(double) p, SHOAL_OUT(double) e) {
  SHOAL_PRECISE double pp = a * b;
  SHOAL_PRECISE double ta = kSoftSplitter * a;
  SHOAL_PRECISE double ah = ta - (ta - a);
  SHOAL_PRECISE double al = a - ah;
  SHOAL_PRECISE double tb = kSoftSplitter * b;
  SHOAL_PRECISE double bh = tb - (tb - b);
  SHOAL_PRECISE double bl = b - bh;
  SHOAL_PRECISE double ee = ((ah * bh - pp) + ah * bl + al * bh) + al * bl;
  p = pp;
  e = ee;
}

/// a - q b, exact when q b is within a factor two of a and the result fits in 53 bits (a
/// candidate within an ulp of a / b, or of sqrt(a) with b = q); otherwise its sign is still right.
SHOAL_FN double soft_remainder(double a, double b, double q) {
  SHOAL_PRECISE double p = SHOAL_D(0.0);
  SHOAL_PRECISE double e = SHOAL_D(0.0);
  soft_two_prod(q, b, p, e);
  SHOAL_PRECISE double r = (a - p) - e;
  return r;
}

/// True when the multiple x of u (0 <= x < 2^53 u, u a power of two) is an even multiple.
SHOAL_FN bool soft_even(double x, double u) {
  SHOAL_PRECISE double halved = SHOAL_D(0.5) * x;
  SHOAL_PRECISE double c = u * kSoftTwo52;  // (h + c) - c rounds h to a multiple of u
  SHOAL_PRECISE double rounded = (halved + c) - c;
  return rounded == halved;
}

/// x * 2^k for -1080 <= k <= 1080, by two exact power-of-two multiplications (the second rounds
/// into the subnormal range or overflows as one IEEE multiplication would).
SHOAL_FN double soft_scale(double x, int k) {
  const int k1 = k >> 1;
  SHOAL_PRECISE double r = (x * soft_pow2(k1)) * soft_pow2(k - k1);
  return r;
}

/// a / b, correctly rounded (IEEE 754 division, round to nearest even), for every a and b.
SHOAL_FN double soft_div(double a, double b) {
  const SHOAL_UINT ha = SHOAL_SOFT_HI(a), hb = SHOAL_SOFT_HI(b);
  const SHOAL_UINT sign_bit = (ha ^ hb) & 0x80000000u;
  const int fa = soft_exponent_field(a), fb = soft_exponent_field(b);
  if (soft_is_nan(a)) return soft_quiet(a);
  if (soft_is_nan(b)) return soft_quiet(b);
  const bool za = ((ha & 0x7fffffffu) | SHOAL_SOFT_LO(a)) == 0u, zb = ((hb & 0x7fffffffu) | SHOAL_SOFT_LO(b)) == 0u;
  if ((fa == 2047 && fb == 2047) || (za && zb)) return SHOAL_SOFT_WORDS(0xfff80000u, 0u);  // the default NaN
  if (fa == 2047 || zb) return SHOAL_SOFT_WORDS(sign_bit | 0x7ff00000u, 0u);               // +-infinity
  if (fb == 2047 || za) return SHOAL_SOFT_WORDS(sign_bit, 0u);                             // +-0
  // Mantissas ma, mb in [1, 2) and exponents: a = ma 2^ea, b = mb 2^eb.
  SHOAL_PRECISE double xa = SHOAL_SOFT_WORDS(ha & 0x7fffffffu, SHOAL_SOFT_LO(a));
  SHOAL_PRECISE double xb = SHOAL_SOFT_WORDS(hb & 0x7fffffffu, SHOAL_SOFT_LO(b));
  int ea = fa - 1023, eb = fb - 1023;
  if (fa == 0) {
    xa = xa * kSoftTwo54;  // a subnormal becomes normal, exactly
    ea = soft_exponent_field(xa) - 1023 - 54;
  }
  if (fb == 0) {
    xb = xb * kSoftTwo54;
    eb = soft_exponent_field(xb) - 1023 - 54;
  }
  SHOAL_PRECISE double ma = soft_mantissa(xa);
  SHOAL_PRECISE double mb = soft_mantissa(xb);
  const int k = ea - eb;
  // 1 / mb: the linear seed 24/17 - 8/17 mb is within 1/17 on [1, 2] (the classic 48/17 - 32/17 d
  // on [1/2, 1], halved); four Newton steps square the error each (1/17 -> 2^-65).
  SHOAL_PRECISE double y = SHOAL_D(1.4117647058823529) - SHOAL_D(0.47058823529411764) * mb;
  for (int i = 0; i < 4; ++i) {
    SHOAL_PRECISE double err = SHOAL_D(1.0) - mb * y;
    y = y + y * err;
  }
  SHOAL_PRECISE double q = ma * y;
  q = q + soft_remainder(ma, mb, q) * y;  // within half an ulp plus a hair of ma / mb, in (1/2, 2]
  const int eq = q >= SHOAL_D(2.0) ? 1 : (q >= SHOAL_D(1.0) ? 0 : -1);
  const int big = k + eq;  // the quotient is in [2^big, 2^(big+1)) up to the rounding
  if (big > 1024) return SHOAL_SOFT_WORDS(sign_bit | 0x7ff00000u, 0u);
  if (big < -1077) return SHOAL_SOFT_WORDS(sign_bit, 0u);  // below half of 2^-1074
  SHOAL_PRECISE double qc = q;
  if (big >= -1022) {
    // A normal quotient: q is the candidate, u its ulp, below a power of two the step is u / 2.
    SHOAL_PRECISE double u = soft_pow2(eq - 52);
    // (At big == -1022 the grid below 2^-1022 is the subnormals', of step u.)
    SHOAL_PRECISE double down = (qc == soft_pow2(eq) && big > -1022) ? SHOAL_D(0.5) * u : u;
    SHOAL_PRECISE double r = soft_remainder(ma, mb, qc);  // exact
    SHOAL_PRECISE double h = (SHOAL_D(0.5) * u) * mb;
    SHOAL_PRECISE double hd = (SHOAL_D(0.5) * down) * mb;
    if (r > h || (r == h && !soft_even(qc, u))) {
      qc = qc + u;
    } else if (r < -hd || (r == -hd && !soft_even(qc, u))) {
      qc = qc - down;
    }
  } else {
    // A subnormal quotient: the grid is u = 2^(-1074 - k) here (at least 2 ulps of q). Round q
    // to it, then compare ma with the grid's midpoints times mb (each midpoint is representable).
    SHOAL_PRECISE double u = soft_pow2(-1074 - k);
    SHOAL_PRECISE double c = u * kSoftTwo52;
    qc = (q + c) - c;
    SHOAL_PRECISE double up = soft_remainder(ma, mb, qc + SHOAL_D(0.5) * u);  // its sign is right
    if (up > SHOAL_D(0.0) || (up == SHOAL_D(0.0) && !soft_even(qc, u))) {
      qc = qc + u;
    } else if (qc > SHOAL_D(0.0)) {
      SHOAL_PRECISE double dn = soft_remainder(ma, mb, qc - SHOAL_D(0.5) * u);
      if (dn < SHOAL_D(0.0) || (dn == SHOAL_D(0.0) && !soft_even(qc, u))) qc = qc - u;
    }
  }
  SHOAL_PRECISE double mag = soft_scale(qc, k);  // exact, or the overflow to infinity
  return SHOAL_SOFT_WORDS(SHOAL_SOFT_HI(mag) | sign_bit, SHOAL_SOFT_LO(mag));
}

/// sqrt(x), correctly rounded (IEEE 754, round to nearest even), for every x.
SHOAL_FN double soft_sqrt(double x) {
  const SHOAL_UINT hx = SHOAL_SOFT_HI(x);
  const int fx = soft_exponent_field(x);
  if (soft_is_nan(x)) return soft_quiet(x);
  if (((hx & 0x7fffffffu) | SHOAL_SOFT_LO(x)) == 0u) return x;  // +-0
  if ((hx & 0x80000000u) != 0u) return SHOAL_SOFT_WORDS(0xfff80000u, 0u);
  if (fx == 2047) return x;  // +infinity
  SHOAL_PRECISE double xx = x;
  int e = fx - 1023;
  if (fx == 0) {
    xx = xx * kSoftTwo54;
    e = soft_exponent_field(xx) - 1023 - 54;
  }
  SHOAL_PRECISE double m = soft_mantissa(xx);
  if ((e & 1) != 0) {  // an even exponent: m in [1, 4)
    m = m * SHOAL_D(2.0);
    e = e - 1;
  }
  // 1 / sqrt(m): the chord 7/6 - m/6 is within 19% on [1, 4]; five Newton steps (error
  // e -> 1.5 e^2) take it below 2^-58.
  SHOAL_PRECISE double y = SHOAL_D(1.1666666666666667) - SHOAL_D(0.16666666666666666) * m;
  SHOAL_PRECISE double hm = SHOAL_D(0.5) * m;
  for (int i = 0; i < 5; ++i) {
    SHOAL_PRECISE double t = SHOAL_D(1.5) - (hm * y) * y;
    y = y * t;
  }
  SHOAL_PRECISE double s = m * y;
  s = s + soft_remainder(m, s, s) * (SHOAL_D(0.5) * y);  // within half an ulp plus a hair, in [1, 2]
  // The candidate's ulp u, the step d below it (u / 2 below a power of two) and the exact
  // remainder r = m - s^2: up when m > (s + u/2)^2, i.e. r > s u; down when m < (s - d/2)^2, i.e.
  // r <= -s d (r and s u are multiples of u^2, so the d^2 / 4 terms cannot tip them; no ties).
  SHOAL_PRECISE double u = s >= SHOAL_D(2.0) ? kSoftUlpBelow4 : (s >= SHOAL_D(1.0) ? kSoftUlpBelow2 : kSoftUlpBelow1);
  SHOAL_PRECISE double d = (s == SHOAL_D(1.0) || s == SHOAL_D(2.0)) ? SHOAL_D(0.5) * u : u;
  SHOAL_PRECISE double r = soft_remainder(m, s, s);
  if (r > s * u) {
    s = s + u;
  } else if (r <= -(s * d)) {
    s = s - d;
  }
  SHOAL_PRECISE double root = s * soft_pow2(e >> 1);  // e / 2 in [-537, 511]: exact
  return root;
}

#ifdef __cplusplus
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_SOFT_FP64_HPP
