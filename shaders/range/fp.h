// Directed rounding in one place. Every range type in relief computes in double
// with the processor's default round-to-nearest mode and then widens results
// by a bound on the rounding error; nothing here changes the FPU rounding mode.
//
// Assumptions (docs/range-arithmetic.md, "Rounding"):
//  - IEEE-754 binary64, round-to-nearest-even, no FMA contraction
//    (-ffp-contract=off is set project-wide).
//  - Gradual underflow: flush-to-zero and denormals-are-zero are OFF while a
//    range is evaluated. RangeEvalScope below enforces that for a scope.
//  - libm (glibc 2.36) transcendental functions are within kLibmUlps ulps.
#pragma once

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <limits>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#endif

namespace relief::fp {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kMaxFinite = DBL_MAX;
/// 2^-52: |x| * kStep >= one ulp of x for every normal x.
inline constexpr double kStep = 0x1p-52;
/// The absolute slack of one rounded multiplication, division or square
/// root: above the error of any result that underflows (which is below the
/// smallest subnormal, 2^-1074). It is 2^-960 rather than 2^-1074 on
/// purpose: slack of subnormal size made the error terms of values near zero
/// subnormal, and every later operation on them took the processor's slow
/// path (the wave's box evaluation ran 6x slower). Widening by 2^-960
/// (1e-289) is sound and far below any scene's scale.
inline constexpr double kTiny = 0x1p-960;
/// Documented maximum error of the glibc functions relief calls (exp, log, sin,
/// cos, tan, asin, acos, atan, atan2, pow) on x86-64 is 1-2 ulps; we pad by 4.
inline constexpr double kLibmUlps = 4.0;

/// A lower bound of the exact result of one correctly rounded +,- whose
/// computed value is x. Sums that underflow are exact, so no absolute term.
inline double add_down(double x) {
  double r = x - std::fabs(x) * kStep;
  return x == kInf ? kMaxFinite : r;
}
inline double add_up(double x) {
  double r = x + std::fabs(x) * kStep;
  return x == -kInf ? -kMaxFinite : r;
}
/// A lower bound of the exact result of one correctly rounded *,/,sqrt whose
/// computed value is x (covers underflow).
inline double down(double x) {
  double r = x - (std::fabs(x) * kStep + kTiny);
  return x == kInf ? kMaxFinite : r;
}
inline double up(double x) {
  double r = x + (std::fabs(x) * kStep + kTiny);
  return x == -kInf ? -kMaxFinite : r;
}
/// Bounds for a libm result within kLibmUlps ulps (one extra ulp for the
/// difference between the ulp of the computed and of the exact value).
inline double libm_down(double x) {
  double r = x - (std::fabs(x) * ((kLibmUlps + 1) * kStep) + kTiny);
  return x == kInf ? kMaxFinite : r;
}
inline double libm_up(double x) {
  double r = x + (std::fabs(x) * ((kLibmUlps + 1) * kStep) + kTiny);
  return x == -kInf ? -kMaxFinite : r;
}

/// Rounds up a sum of n <= 64 nonnegative terms that was accumulated in
/// round-to-nearest: the computed sum is at least (1 - 2^-53)^n of the exact
/// one, and RN(s * (1 + 2^-45)) >= s * (1 + 2^-46) covers that factor.
/// A subnormal sum of subnormal terms is exact.
inline double sum_up(double s) { return s * (1.0 + 0x1p-45); }

/// A bound on the rounding error of a coefficient computed as one rounded
/// operation of exact inputs: |exact - computed| <= |computed| * 2^-52.
inline double round_err(double computed) { return std::fabs(computed) * kStep; }

/// Upper bound of |a| + |b| computed in double.
inline double abs_sum_up(double a, double b) { return sum_up(std::fabs(a) + std::fabs(b)); }

/// Knuth's TwoSum: s + e == a + b exactly (for finite a, b, s).
inline void two_sum(double a, double b, double& s, double& e) {
  s = a + b;
  double bb = s - a;
  e = (a - (s - bb)) + (b - bb);
}
/// Dekker's TwoProduct: p + e == a * b exactly, for |a|, |b| < 2^995 and a
/// product that neither overflows nor underflows (callers check).
inline void two_prod(double a, double b, double& p, double& e) {
  constexpr double kSplit = 134217729.0;  // 2^27 + 1
  p = a * b;
  double ca = kSplit * a, cb = kSplit * b;
  double ah = ca - (ca - a), al = a - ah;
  double bh = cb - (cb - b), bl = b - bh;
  e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
}
/// True when two_prod is exact for these operands.
inline bool two_prod_ok(double a, double b, double p) {
  double m = std::fabs(p);
  return std::fabs(a) < 0x1p995 && std::fabs(b) < 0x1p995 &&
         (m == 0.0 || (m > 0x1p-960 && m < 0x1p1000));
}
/// Sum lower/upper bounds with the exact rounding error: no widening when
/// the sum is exact (so 1 + 2 is exactly 3, and loop counters stay points).
inline double sum_down(double a, double b) {
  double s, e;
  two_sum(a, b, s, e);
  if (!(std::fabs(s) <= kMaxFinite)) return add_down(s);
  return e >= 0.0 ? s : add_down(s);
}
inline double sum_hi(double a, double b) {
  double s, e;
  two_sum(a, b, s, e);
  if (!(std::fabs(s) <= kMaxFinite)) return add_up(s);
  return e <= 0.0 ? s : add_up(s);
}

/// The largest float <= x and the smallest float >= x: a double bound
/// rounded outward to float (the box cache's nodes, Embree's boxes and ray
/// ranges). A NaN widens to the whole line: -inf below, +inf above.
inline float to_float_down(double x) {
  constexpr float kFloatInf = std::numeric_limits<float>::infinity();
  if (std::isnan(x)) return -kFloatInf;
  float f = static_cast<float>(x);
  return static_cast<double>(f) > x ? std::nextafter(f, -kFloatInf) : f;
}
inline float to_float_up(double x) {
  constexpr float kFloatInf = std::numeric_limits<float>::infinity();
  if (std::isnan(x)) return kFloatInf;
  float f = static_cast<float>(x);
  return static_cast<double>(f) < x ? std::nextafter(f, kFloatInf) : f;
}

/// Guard for a scope of range evaluation: turns flush-to-zero and
/// denormals-are-zero off, and restores the caller's mode on exit. Render
/// threads run with FTZ/DAZ on (Embree asks for it); bounds need gradual
/// underflow.
class RangeEvalScope {
 public:
  RangeEvalScope() {
#if defined(__SSE__) || defined(__x86_64__)
    saved_ = _mm_getcsr();
    unsigned int want = saved_ & ~(0x8040u);  // FTZ (bit 15) and DAZ (bit 6)
    if (want != saved_) _mm_setcsr(want);
#endif
  }
  ~RangeEvalScope() {
#if defined(__SSE__) || defined(__x86_64__)
    if (_mm_getcsr() != saved_) _mm_setcsr(saved_);
#endif
  }
  RangeEvalScope(const RangeEvalScope&) = delete;
  RangeEvalScope& operator=(const RangeEvalScope&) = delete;

 private:
  unsigned int saved_ = 0;
};

}  // namespace relief::fp
