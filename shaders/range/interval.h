// Interval: [lo, hi] rounded outward, with the range flags. The reference
// domain: every other range type converts to it to report its bounds, and the
// affine types use it to pick their linear approximations.
#pragma once

#include <algorithm>
#include <cmath>

#include "shaders/range/flags.h"
#include "shaders/range/fp.h"

namespace relief {

class Interval {
 public:
  double lo = 0.0;
  double hi = 0.0;
  RangeFlags flags = kNoFlags;

  constexpr Interval() = default;
  /// The point v; NaN gives the whole line with kMaybeNaN.
  constexpr explicit Interval(double v) : lo(v), hi(v) {
    if (v != v) {
      lo = -fp::kInf;
      hi = fp::kInf;
      flags = kMaybeNaN;
    }
  }
  /// [lo, hi] as given (lo <= hi expected); a NaN end makes it the whole line.
  Interval(double l, double h, RangeFlags f = kNoFlags) : lo(l), hi(h), flags(f) {
    if (std::isnan(l) || std::isnan(h)) *this = entire(f | kMaybeNaN);
  }
  static Interval entire(RangeFlags f = kNoFlags) {
    Interval r;
    r.lo = -fp::kInf;
    r.hi = fp::kInf;
    r.flags = f;
    return r;
  }
  /// For generic code: the affine domains build a form from an interval.
  static Interval from_interval(const Interval& x) { return x; }
  /// The hull of two intervals.
  static Interval hull(const Interval& a, const Interval& b) {
    Interval r;
    r.lo = std::min(a.lo, b.lo);
    r.hi = std::max(a.hi, b.hi);
    r.flags = a.flags | b.flags;
    return r;
  }

  double mid() const { return 0.5 * lo + 0.5 * hi; }
  double width() const { return hi - lo; }
  bool contains(double x) const { return lo <= x && x <= hi; }
  bool is_point() const { return lo == hi; }
  bool bounded() const { return std::isfinite(lo) && std::isfinite(hi); }
  bool discontinuous() const { return flags & kDiscontinuous; }
  bool maybe_nan() const { return flags & kMaybeNaN; }
};

/// pi and friends as enclosing intervals (the double nearest pi is below pi).
namespace interval_constants {
inline constexpr double kPiLo = 3.141592653589793115997963468544185161590576171875;
inline constexpr double kPiHi = 3.141592653589793560087173318606801331043243408203125;
}  // namespace interval_constants
inline Interval pi_interval() {
  return Interval(interval_constants::kPiLo, interval_constants::kPiHi);
}

// ---- arithmetic (inline: these are the hot path of the Interval domain) ----
inline Interval operator-(const Interval& a) {
  Interval r;
  r.lo = -a.hi;
  r.hi = -a.lo;
  r.flags = a.flags;
  return r;
}
inline Interval operator+(const Interval& a, const Interval& b) {
  return Interval(fp::sum_down(a.lo, b.lo), fp::sum_hi(a.hi, b.hi), a.flags | b.flags);
}
inline Interval operator-(const Interval& a, const Interval& b) {
  return Interval(fp::sum_down(a.lo, -b.hi), fp::sum_hi(a.hi, -b.lo), a.flags | b.flags);
}
inline Interval operator+(const Interval& a, double s) { return a + Interval(s); }
inline Interval operator+(double s, const Interval& a) { return a + Interval(s); }
inline Interval operator-(const Interval& a, double s) { return a - Interval(s); }
inline Interval operator-(double s, const Interval& a) { return Interval(s) - a; }

namespace detail {
/// Product with 0 * inf = 0: ranges are sets of reals, and 0 times any real is 0.
inline double mul0(double a, double b) { return (a == 0.0 || b == 0.0) ? 0.0 : a * b; }
}  // namespace detail

inline Interval operator*(const Interval& a, const Interval& b) {
  if (a.lo == a.hi && b.lo == b.hi) {
    // Points: the exact rounding error decides, so products of small
    // integers stay exact.
    double p, e;
    fp::two_prod(a.lo, b.lo, p, e);
    if (fp::two_prod_ok(a.lo, b.lo, p)) {
      return Interval(e >= 0.0 ? p : fp::down(p), e <= 0.0 ? p : fp::up(p), a.flags | b.flags);
    }
  }
  double p1 = a.lo * b.lo, p2 = a.lo * b.hi, p3 = a.hi * b.lo, p4 = a.hi * b.hi;
  if (std::isnan(p1) || std::isnan(p2) || std::isnan(p3) || std::isnan(p4)) {
    p1 = detail::mul0(a.lo, b.lo);
    p2 = detail::mul0(a.lo, b.hi);
    p3 = detail::mul0(a.hi, b.lo);
    p4 = detail::mul0(a.hi, b.hi);
  }
  return Interval(fp::down(std::min(std::min(p1, p2), std::min(p3, p4))),
                  fp::up(std::max(std::max(p1, p2), std::max(p3, p4))), a.flags | b.flags);
}
inline Interval operator*(const Interval& a, double s) {
  if (a.lo == a.hi) return a * Interval(s);
  double p1 = detail::mul0(a.lo, s), p2 = detail::mul0(a.hi, s);
  return Interval(fp::down(std::min(p1, p2)), fp::up(std::max(p1, p2)), a.flags);
}
inline Interval operator*(double s, const Interval& a) { return a * s; }

Interval operator/(const Interval& a, const Interval& b);
inline Interval operator/(const Interval& a, double s) { return a / Interval(s); }
inline Interval operator/(double s, const Interval& a) { return Interval(s) / a; }

inline Interval& operator+=(Interval& a, const Interval& b) { return a = a + b; }
inline Interval& operator-=(Interval& a, const Interval& b) { return a = a - b; }
inline Interval& operator*=(Interval& a, const Interval& b) { return a = a * b; }
inline Interval& operator/=(Interval& a, const Interval& b) { return a = a / b; }

/// x^2, tighter than x*x when the range holds 0.
inline Interval sqr(const Interval& a) {
  double l = std::fabs(a.lo), h = std::fabs(a.hi);
  double mx = std::max(l, h);
  double mn = (a.lo <= 0.0 && a.hi >= 0.0) ? 0.0 : std::min(l, h);
  return Interval(std::max(0.0, fp::down(mn * mn)), fp::up(mx * mx), a.flags);
}

// ---- built-ins (interval.cpp) ----
Interval sqrt(const Interval& x);
Interval inversesqrt(const Interval& x);
Interval exp(const Interval& x);
Interval log(const Interval& x);
Interval pow(const Interval& x, const Interval& y);
Interval pow(const Interval& x, double y);
Interval sin(const Interval& x);
Interval cos(const Interval& x);
Interval tan(const Interval& x);
Interval asin(const Interval& x);
Interval acos(const Interval& x);
Interval atan(const Interval& x);
Interval atan2(const Interval& y, const Interval& x);
Interval abs(const Interval& x);
Interval sign(const Interval& x);
Interval floor(const Interval& x);
Interval ceil(const Interval& x);
Interval round(const Interval& x);
Interval mod(const Interval& a, const Interval& b);
Interval step(const Interval& edge, const Interval& x);
Interval smoothstep(const Interval& e0, const Interval& e1, const Interval& x);
Interval radians(const Interval& x);
Interval degrees(const Interval& x);
inline Interval min(const Interval& a, const Interval& b) {
  return Interval(std::min(a.lo, b.lo), std::min(a.hi, b.hi), a.flags | b.flags);
}
inline Interval max(const Interval& a, const Interval& b) {
  return Interval(std::max(a.lo, b.lo), std::max(a.hi, b.hi), a.flags | b.flags);
}
inline Interval clamp(const Interval& x, const Interval& lo, const Interval& hi) {
  return min(max(x, lo), hi);
}
inline Interval mix(const Interval& a, const Interval& b, const Interval& t) {
  return a * (1.0 - t) + b * t;
}

/// The range of a value of any domain, as an Interval.
inline const Interval& range(const Interval& x) { return x; }
inline RangeFlags flags_of(const Interval& x) { return x.flags; }

}  // namespace relief
