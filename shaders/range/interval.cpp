// Interval built-ins. Each result encloses the exact real result over the
// whole input range: correctly rounded operations widen by one ulp, libm
// functions by fp::kLibmUlps ulps, and extrema inside the range are found with
// a conservative (interval) test, so that a doubtful case is always included.
#include "shaders/range/interval.h"

#include <cmath>

namespace relief {

using fp::kInf;
using interval_constants::kPiHi;
using interval_constants::kPiLo;

namespace {

/// True when [a,b] may contain a point (o + p*k)*pi for some integer k.
/// Computed with interval arithmetic on pi, so a point within rounding error
/// of an end counts as inside.
bool may_contain_multiple(double a, double b, double o, double p) {
  if (!std::isfinite(a) || !std::isfinite(b)) return true;
  // t = (x - o*pi) / (p*pi) in double: pi carries a relative error below
  // 2^-52 and each of the four operations one rounding, so the computed t is
  // within (|x| + |o|*4) / (p*pi) * 2^-49 + 2^-1000 of the exact one.
  const double inv = 1.0 / (p * kPiLo);
  double ta = (a - o * kPiLo) * inv, tb = (b - o * kPiLo) * inv;
  double ea = (std::fabs(a) + std::fabs(o) * 4.0) * inv * 0x1p-49 + 0x1p-1000;
  double eb = (std::fabs(b) + std::fabs(o) * 4.0) * inv * 0x1p-49 + 0x1p-1000;
  return std::ceil(ta - ea) <= std::floor(tb + eb);
}

/// The part of [lo, hi] where a function defined on x >= 0 is real; flags
/// kMaybeNaN when something was cut off.
void clip_to_nonnegative(double& lo, double& hi, RangeFlags& f) {
  if (lo < 0.0) {
    f |= kMaybeNaN;
    lo = 0.0;
    if (hi < 0.0) hi = 0.0;
  }
}

Interval clamp_to(const Interval& r, double lo, double hi) {
  return Interval(std::max(r.lo, lo), std::min(r.hi, hi), r.flags);
}

}  // namespace

Interval operator/(const Interval& a, const Interval& b) {
  RangeFlags f = a.flags | b.flags;
  if (b.lo > 0.0 || b.hi < 0.0) {
    double q1 = a.lo / b.lo, q2 = a.lo / b.hi, q3 = a.hi / b.lo, q4 = a.hi / b.hi;
    if (std::isnan(q1) || std::isnan(q2) || std::isnan(q3) || std::isnan(q4)) {
      return Interval::entire(f);  // inf/inf: unbounded operands
    }
    return Interval(fp::down(std::min(std::min(q1, q2), std::min(q3, q4))),
                    fp::up(std::max(std::max(q1, q2), std::max(q3, q4))), f);
  }
  // The divisor's range holds 0.
  bool num_has_zero = a.lo <= 0.0 && a.hi >= 0.0;
  if (num_has_zero) f |= kMaybeNaN;  // 0/0
  if (b.lo == 0.0 && b.hi == 0.0) return Interval::entire(f | kMaybeNaN);
  if (b.lo == 0.0) {  // b in [0, h], h > 0
    if (a.lo >= 0.0) return Interval(std::max(0.0, fp::down(a.lo / b.hi)), kInf, f);
    if (a.hi <= 0.0) return Interval(-kInf, std::min(0.0, fp::up(a.hi / b.hi)), f);
    return Interval::entire(f);
  }
  if (b.hi == 0.0) {  // b in [l, 0], l < 0
    if (a.lo >= 0.0) return Interval(-kInf, std::min(0.0, fp::up(a.lo / b.lo)), f);
    if (a.hi <= 0.0) return Interval(std::max(0.0, fp::down(a.hi / b.lo)), kInf, f);
    return Interval::entire(f);
  }
  return Interval::entire(f);
}

Interval sqrt(const Interval& x) {
  RangeFlags f = x.flags;
  double lo = x.lo, hi = x.hi;
  clip_to_nonnegative(lo, hi, f);
  return Interval(std::max(0.0, fp::down(std::sqrt(lo))), fp::up(std::sqrt(hi)), f);
}

Interval inversesqrt(const Interval& x) {
  RangeFlags f = x.flags;
  double lo = x.lo, hi = x.hi;
  clip_to_nonnegative(lo, hi, f);
  double s_hi = fp::up(std::sqrt(hi));                   // >= sqrt(hi)
  double s_lo = std::max(0.0, fp::down(std::sqrt(lo)));  // <= sqrt(lo)
  double r_lo = s_hi == kInf ? 0.0 : std::max(0.0, fp::down(1.0 / s_hi));
  double r_hi = s_lo == 0.0 ? kInf : fp::up(1.0 / s_lo);
  return Interval(r_lo, r_hi, f);
}

Interval exp(const Interval& x) {
  double lo = std::max(0.0, fp::libm_down(std::exp(x.lo)));
  double hi = fp::libm_up(std::exp(x.hi));
  if (hi == 0.0) hi = fp::kTiny;  // exp underflowed: the exact value is positive
  return Interval(lo, hi, x.flags);
}

Interval log(const Interval& x) {
  RangeFlags f = x.flags;
  double lo = x.lo, hi = x.hi;
  clip_to_nonnegative(lo, hi, f);
  return Interval(fp::libm_down(std::log(lo)), fp::libm_up(std::log(hi)), f);
}

Interval pow(const Interval& x, double y) {
  RangeFlags f = x.flags;
  if (std::isnan(y)) return Interval::entire(f | kMaybeNaN);
  if (y == 0.0) return Interval(1.0, 1.0, f);  // pow(x, 0) = 1 for every x, as in C
  bool integer = std::floor(y) == y && std::fabs(y) < 0x1p53;
  if (integer) {
    if (y < 0.0) return Interval(1.0) / pow(x, -y);
    bool even = std::fmod(y, 2.0) == 0.0;
    if (even) {
      double l = std::fabs(x.lo), h = std::fabs(x.hi);
      double mx = std::max(l, h);
      double mn = (x.lo <= 0.0 && x.hi >= 0.0) ? 0.0 : std::min(l, h);
      return Interval(std::max(0.0, fp::libm_down(std::pow(mn, y))), fp::libm_up(std::pow(mx, y)),
                      f);
    }
    return Interval(fp::libm_down(std::pow(x.lo, y)), fp::libm_up(std::pow(x.hi, y)), f);
  }
  double lo = x.lo, hi = x.hi;
  clip_to_nonnegative(lo, hi, f);
  double a = std::pow(lo, y), b = std::pow(hi, y);
  if (y < 0.0) std::swap(a, b);
  return Interval(std::max(0.0, fp::libm_down(a)), fp::libm_up(b), f);
}

Interval pow(const Interval& x, const Interval& y) {
  if (y.is_point()) {
    Interval r = pow(x, y.lo);
    r.flags |= y.flags;
    return r;
  }
  RangeFlags f = x.flags | y.flags;
  // For x >= 0, pow is monotone in each argument separately (the direction in
  // one depends on the other), so the extremes over the box are at corners.
  auto corners = [&](double xl, double xh) {
    double c[4] = {std::pow(xl, y.lo), std::pow(xl, y.hi), std::pow(xh, y.lo), std::pow(xh, y.hi)};
    double mn = kInf, mx = -kInf;
    for (double v : c) {
      if (std::isnan(v)) return Interval::entire(kMaybeNaN);
      mn = std::min(mn, v);
      mx = std::max(mx, v);
    }
    return Interval(std::max(0.0, fp::libm_down(mn)), fp::libm_up(mx));
  };
  if (x.lo >= 0.0) {
    Interval r = corners(x.lo, x.hi);
    r.flags |= f;
    return r;
  }
  // A negative base has real powers at integer exponents only; those are
  // +-|x|^y, bounded in magnitude by the corners of |x| over the y range.
  f |= kMaybeNaN;
  double amx = std::max(std::fabs(x.lo), std::fabs(x.hi));
  double amn = x.hi >= 0.0 ? 0.0 : std::fabs(x.hi);
  Interval mag = corners(amn, amx);
  Interval r(-mag.hi, mag.hi);
  if (x.hi > 0.0) r = Interval::hull(r, corners(0.0, x.hi));
  r.flags |= f | mag.flags;
  return r;
}

Interval sin(const Interval& x) {
  if (!(x.hi - x.lo < 2.0 * kPiLo)) return Interval(-1.0, 1.0, x.flags);
  double sa = std::sin(x.lo), sb = std::sin(x.hi);
  double lo = std::min(fp::libm_down(sa), fp::libm_down(sb));
  double hi = std::max(fp::libm_up(sa), fp::libm_up(sb));
  if (may_contain_multiple(x.lo, x.hi, 0.5, 2.0)) hi = 1.0;
  if (may_contain_multiple(x.lo, x.hi, -0.5, 2.0)) lo = -1.0;
  return Interval(std::max(lo, -1.0), std::min(hi, 1.0), x.flags);
}

Interval cos(const Interval& x) {
  if (!(x.hi - x.lo < 2.0 * kPiLo)) return Interval(-1.0, 1.0, x.flags);
  double ca = std::cos(x.lo), cb = std::cos(x.hi);
  double lo = std::min(fp::libm_down(ca), fp::libm_down(cb));
  double hi = std::max(fp::libm_up(ca), fp::libm_up(cb));
  if (may_contain_multiple(x.lo, x.hi, 0.0, 2.0)) hi = 1.0;
  if (may_contain_multiple(x.lo, x.hi, 1.0, 2.0)) lo = -1.0;
  return Interval(std::max(lo, -1.0), std::min(hi, 1.0), x.flags);
}

Interval tan(const Interval& x) {
  if (!(x.hi - x.lo < kPiLo) || may_contain_multiple(x.lo, x.hi, 0.5, 1.0)) {
    return Interval::entire(x.flags | kDiscontinuous);  // a pole inside
  }
  return Interval(fp::libm_down(std::tan(x.lo)), fp::libm_up(std::tan(x.hi)), x.flags);
}

Interval asin(const Interval& x) {
  RangeFlags f = x.flags;
  double lo = x.lo, hi = x.hi;
  if (lo < -1.0 || hi > 1.0) f |= kMaybeNaN;
  lo = std::clamp(lo, -1.0, 1.0);
  hi = std::clamp(hi, -1.0, 1.0);
  return clamp_to(Interval(fp::libm_down(std::asin(lo)), fp::libm_up(std::asin(hi)), f),
                  -0.5 * kPiHi, 0.5 * kPiHi);
}

Interval acos(const Interval& x) {
  RangeFlags f = x.flags;
  double lo = x.lo, hi = x.hi;
  if (lo < -1.0 || hi > 1.0) f |= kMaybeNaN;
  lo = std::clamp(lo, -1.0, 1.0);
  hi = std::clamp(hi, -1.0, 1.0);
  return clamp_to(Interval(fp::libm_down(std::acos(hi)), fp::libm_up(std::acos(lo)), f), 0.0,
                  kPiHi);
}

Interval atan(const Interval& x) {
  return clamp_to(Interval(fp::libm_down(std::atan(x.lo)), fp::libm_up(std::atan(x.hi)), x.flags),
                  -0.5 * kPiHi, 0.5 * kPiHi);
}

Interval atan2(const Interval& y, const Interval& x) {
  RangeFlags f = x.flags | y.flags;
  // The branch cut is the negative x axis (and the origin): a box that
  // touches it spans [-pi, pi] with a jump.
  if (x.lo <= 0.0 && y.lo <= 0.0 && y.hi >= 0.0) {
    return Interval(-kPiHi, kPiHi, f | kDiscontinuous);
  }
  // Otherwise atan2 is continuous on the box, which does not hold the origin,
  // and the angle range of a convex polygon is spanned by its vertices.
  double c[4] = {std::atan2(y.lo, x.lo), std::atan2(y.lo, x.hi), std::atan2(y.hi, x.lo),
                 std::atan2(y.hi, x.hi)};
  double mn = kInf, mx = -kInf;
  for (double v : c) {
    if (std::isnan(v)) return Interval(-kPiHi, kPiHi, f | kMaybeNaN);
    mn = std::min(mn, v);
    mx = std::max(mx, v);
  }
  return clamp_to(Interval(fp::libm_down(mn), fp::libm_up(mx), f), -kPiHi, kPiHi);
}

Interval abs(const Interval& x) {
  if (x.lo >= 0.0) return x;
  if (x.hi <= 0.0) return -x;
  return Interval(0.0, std::max(-x.lo, x.hi), x.flags);
}

namespace {
double sign_of(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }
template <class F>
Interval piecewise_constant(const Interval& x, F fn) {
  double a = fn(x.lo), b = fn(x.hi);
  RangeFlags f = x.flags;
  if (a != b) f |= kDiscontinuous;
  return Interval(a, b, f);
}
}  // namespace

Interval sign(const Interval& x) { return piecewise_constant(x, sign_of); }
Interval floor(const Interval& x) {
  return piecewise_constant(x, [](double v) { return std::floor(v); });
}
Interval ceil(const Interval& x) {
  return piecewise_constant(x, [](double v) { return std::ceil(v); });
}
Interval round(const Interval& x) {
  return piecewise_constant(x, [](double v) { return std::round(v); });
}

Interval mod(const Interval& a, const Interval& b) {
  RangeFlags f = a.flags | b.flags;
  if (b.lo > 0.0 || b.hi < 0.0) {
    Interval q = a / b;
    double kl = std::floor(q.lo), kh = std::floor(q.hi);
    Interval period = b.lo > 0.0 ? Interval(0.0, b.hi) : Interval(b.lo, 0.0);
    if (kl == kh && std::isfinite(kl)) {
      // One branch of the sawtooth: a - b*k, and mod is always within [0, b].
      Interval r = a - b * kl;
      return Interval(std::max(r.lo, period.lo), std::min(r.hi, period.hi), f);
    }
    return Interval(period.lo, period.hi, f | kDiscontinuous);
  }
  double m = std::max(std::fabs(b.lo), std::fabs(b.hi));
  return Interval(-m, m, f | kDiscontinuous | kMaybeNaN);  // mod(a, 0) is NaN
}

Interval step(const Interval& edge, const Interval& x) {
  RangeFlags f = edge.flags | x.flags;
  if (x.lo >= edge.hi) return Interval(1.0, 1.0, f);
  if (x.hi < edge.lo) return Interval(0.0, 0.0, f);
  return Interval(0.0, 1.0, f | kDiscontinuous);
}

namespace {
/// smoothstep at one point, as a rigorous interval.
Interval smoothstep_point(double e0, double e1, double x) {
  if (x < e0) return Interval(0.0);
  if (x >= e1) return Interval(1.0);
  Interval t = (Interval(x) - Interval(e0)) / (Interval(e1) - Interval(e0));
  t = Interval(std::max(t.lo, 0.0), std::min(t.hi, 1.0));
  return sqr(t) * (3.0 - 2.0 * t);
}
}  // namespace

Interval smoothstep(const Interval& e0, const Interval& e1, const Interval& x) {
  RangeFlags f = e0.flags | e1.flags | x.flags;
  if (!(e0.hi < e1.lo)) return Interval(0.0, 1.0, f | kDiscontinuous);  // edges may meet
  // Increasing in x and decreasing in both edges while e0 < e1.
  Interval a = smoothstep_point(e0.hi, e1.hi, x.lo);
  Interval b = smoothstep_point(e0.lo, e1.lo, x.hi);
  return Interval(std::max(0.0, a.lo), std::min(1.0, b.hi), f);
}

Interval radians(const Interval& x) {
  return x * Interval(fp::down(kPiLo / 180.0), fp::up(kPiHi / 180.0));
}
Interval degrees(const Interval& x) {
  return x * Interval(fp::down(180.0 / kPiHi), fp::up(180.0 / kPiLo));
}

}  // namespace relief
