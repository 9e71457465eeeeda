// Linear approximations of the non-affine built-ins, shared by Affine and
// ReducedAffine. For an input whose range is X, approximate() returns
// (alpha, zeta, delta) such that for every x in X
//     f(x) in alpha*x + zeta + [-delta, delta],
// rigorously, floating-point rounding included. Convex and concave pieces use
// the Chebyshev (min-max) line; the rest use a first-order Taylor form with a
// rigorous second-order remainder. When the line is not worth it (unbounded,
// or much wider than the plain interval), `use_line` is false and the caller
// takes `range`, the interval enclosure of f over X, instead.
#pragma once

#include <cmath>

#include "shaders/range/interval.h"

namespace relief {

enum class UnaryFn : unsigned char {
  kSqrt,
  kInverseSqrt,
  kExp,
  kLog,
  kRecip,
  kSin,
  kCos,
  kTan,
  kAsin,
  kAcos,
  kAtan,
  kAbs,
  kRelu,  ///< max(x, 0), the building block of min and max
};

struct LinearApprox {
  double alpha = 0.0;
  double zeta = 0.0;
  double delta = 0.0;          ///< >= 0
  std::uint64_t use_line = 0;  ///< 0 or 1; 64-bit for the same reason as RangeFlags
  Interval range;              ///< enclosure of f over X, with the flags f adds
};

/// The general path: every function, with `range` always filled in.
LinearApprox approximate_general(UnaryFn fn, const Interval& x);
/// x^y for a constant exponent y.
LinearApprox approximate_pow(const Interval& x, double y);

namespace approx_detail {
/// (alpha, zeta, delta) from a rigorous enclosure [glo, ghi] of f(x) - alpha*x.
[[gnu::always_inline]] inline LinearApprox line_from_band(double alpha, double glo, double ghi) {
  LinearApprox la;
  if (!std::isfinite(alpha) || !std::isfinite(glo) || !std::isfinite(ghi)) return la;
  la.alpha = alpha;
  la.zeta = 0.5 * glo + 0.5 * ghi;
  la.delta = std::max(fp::add_up(ghi - la.zeta), fp::add_up(la.zeta - glo));
  la.use_line = std::isfinite(la.delta);
  return la;
}

// ---- fast paths ----
// The same lines as above for the functions a bounding evaluation meets most,
// computed in midpoint-radius "balls" of doubles instead of intervals: each
// Ball {m, r} holds the exact value of the quantity it stands for within r.
// Every operation adds its own rounding (|m| * 2^-52 >= one rounding of m)
// and scales the sum of radii by kGrow >= 1/(1-2^-53)^30, which covers the
// rounding of the radius computation itself.
struct Ball {
  double m, r;
};
constexpr double kGrow = 1.0 + 0x1p-48;
constexpr double kLibmRel = (fp::kLibmUlps + 1.0) * fp::kStep;
[[gnu::always_inline]] inline Ball exact(double v) { return {v, 0.0}; }
/// A libm result: within kLibmUlps ulps of the exact value.
[[gnu::always_inline]] inline Ball libm(double v) {
  return {v, std::fabs(v) * kLibmRel + fp::kTiny};
}
/// A correctly rounded result (sqrt, or one division of exact operands).
[[gnu::always_inline]] inline Ball rounded(double v) {
  return {v, std::fabs(v) * fp::kStep + fp::kTiny};
}
[[gnu::always_inline]] inline Ball operator+(Ball a, Ball b) {
  double m = a.m + b.m;
  return {m, ((a.r + b.r) + std::fabs(m) * fp::kStep) * kGrow};
}
[[gnu::always_inline]] inline Ball operator-(Ball a, Ball b) {
  double m = a.m - b.m;
  return {m, ((a.r + b.r) + std::fabs(m) * fp::kStep) * kGrow};
}
[[gnu::always_inline]] inline Ball operator-(Ball a) { return {-a.m, a.r}; }
[[gnu::always_inline]] inline Ball operator*(Ball a, Ball b) {
  double m = a.m * b.m;
  return {m, (std::fabs(a.m) * b.r + std::fabs(b.m) * a.r + a.r * b.r + std::fabs(m) * fp::kStep +
              fp::kTiny) *
                 kGrow};
}
/// 1/d for a ball that does not hold 0.
[[gnu::always_inline]] inline Ball recip(Ball d) {
  double m = 1.0 / d.m;
  double ad = std::fabs(d.m);
  return {m, (d.r / (ad * (ad - d.r) * (1.0 - 0x1p-50)) + std::fabs(m) * fp::kStep + fp::kTiny) *
                 kGrow};
}
[[gnu::always_inline]] inline double lower(Ball b) { return fp::add_down(b.m - b.r); }
[[gnu::always_inline]] inline double upper(Ball b) { return fp::add_up(b.m + b.r); }

/// g = f - alpha*x for a value f known within ef: the ball of g, with the
/// rounding of the product and of the difference.
[[gnu::always_inline]] inline Ball gerr(double f, double ef, double alpha, double x) {
  double p = alpha * x;
  double g = f - p;
  return {g, (ef + (std::fabs(p) + std::fabs(g)) * fp::kStep + fp::kTiny) * kGrow};
}

/// The Chebyshev line from the error g = f - alpha*x at the ends and at a
/// point u inside: for convex f, max g is at an end and, with |slope| the
/// error's derivative at u bounded above, min g >= g(u) - |slope| * reach;
/// for concave f the other way round.
[[gnu::always_inline]] inline LinearApprox chebyshev_line(bool convex, double alpha, Ball ga,
                                                          Ball gb, Ball gu, double slope_bound,
                                                          double reach) {
  double tilt = slope_bound * reach * kGrow;
  double glo, ghi;
  if (convex) {
    ghi = std::max(upper(ga), upper(gb));
    glo = fp::add_down(gu.m - (gu.r + tilt) * kGrow);
  } else {
    glo = std::min(lower(ga), lower(gb));
    ghi = fp::add_up(gu.m + (gu.r + tilt) * kGrow);
  }
  return line_from_band(alpha, glo, ghi);
}

[[gnu::always_inline]] inline double clamp_in(double u, double a, double b) {
  if (!(u >= a)) return a;  // NaN too
  return u <= b ? u : b;
}
[[gnu::always_inline]] inline double reach_of(double u, double a, double b) {
  return std::max(fp::add_up(u - a), fp::add_up(b - u));
}
/// |d - alpha| for a value d known within ed, rounded up.
[[gnu::always_inline]] inline double slope_up(double d, double ed, double alpha) {
  return (std::fabs(d - alpha) * (1.0 + fp::kStep) + ed + fp::kTiny) * kGrow;
}

/// Fast lines; `ok` false means "use the general path".
[[gnu::always_inline]] inline LinearApprox fast_line(UnaryFn fn, double a, double b, bool& ok) {
  ok = true;
  constexpr double kRel = kLibmRel;
  switch (fn) {
    case UnaryFn::kExp: {
      double ea = std::exp(a), eb = std::exp(b);
      double alpha = (eb - ea) / (b - a);
      if (!(std::isfinite(alpha) && alpha > 0.0) || eb > 1e300) break;
      // The tangent point is log(alpha); on a narrow range the midpoint is as
      // good (the tilt term is O(w^3)) and saves a libm call.
      double u = clamp_in((b - a) < 0.1 ? 0.5 * a + 0.5 * b : std::log(alpha), a, b);
      double eu = std::exp(u);
      return chebyshev_line(true, alpha, gerr(ea, ea * kRel + fp::kTiny, alpha, a),
                            gerr(eb, eb * kRel + fp::kTiny, alpha, b),
                            gerr(eu, eu * kRel + fp::kTiny, alpha, u),
                            slope_up(eu, eu * kRel + fp::kTiny, alpha), reach_of(u, a, b));
    }
    case UnaryFn::kLog: {
      if (!(a > 0.0)) break;
      double la = std::log(a), lb = std::log(b);
      double alpha = (lb - la) / (b - a);
      if (!(std::isfinite(alpha) && alpha > 0.0)) break;
      double u = clamp_in(1.0 / alpha, a, b);
      double lu = std::log(u), du = 1.0 / u;
      return chebyshev_line(false, alpha, gerr(la, std::fabs(la) * kRel + fp::kTiny, alpha, a),
                            gerr(lb, std::fabs(lb) * kRel + fp::kTiny, alpha, b),
                            gerr(lu, std::fabs(lu) * kRel + fp::kTiny, alpha, u),
                            slope_up(du, du * fp::kStep + fp::kTiny, alpha), reach_of(u, a, b));
    }
    case UnaryFn::kSqrt: {
      if (!(a >= 0.0)) break;
      double sa = std::sqrt(a), sb = std::sqrt(b);
      double sum = sa + sb;
      if (!(sum > 0.0)) break;
      double alpha = 1.0 / sum;  // (sqrt b - sqrt a) / (b - a)
      // Tangent point u = h^2 with h = (sqrt a + sqrt b)/2: sqrt(u) is h up to
      // one rounding of u, and the slope there, 1/(2h), is alpha up to two.
      double h = 0.5 * sum;
      double u = h * h;
      if (!(u >= a && u <= b)) break;
      return chebyshev_line(false, alpha, gerr(sa, sa * fp::kStep + fp::kTiny, alpha, a),
                            gerr(sb, sb * fp::kStep + fp::kTiny, alpha, b),
                            gerr(h, h * fp::kStep + fp::kTiny, alpha, u), alpha * (4 * fp::kStep),
                            reach_of(u, a, b));
    }
    case UnaryFn::kInverseSqrt: {
      if (!(a > 0.0)) break;
      // 1/sqrt: two correctly rounded operations, so within 2^-51 relative.
      double fa = 1.0 / std::sqrt(a), fb = 1.0 / std::sqrt(b);
      double alpha = (fb - fa) / (b - a);
      if (!std::isfinite(alpha)) break;
      double u = clamp_in(0.5 * a + 0.5 * b, a, b);
      double fu = 1.0 / std::sqrt(u);
      double d = -0.5 * fu * fu * fu;  // four more roundings: 2^-49 relative
      return chebyshev_line(true, alpha, gerr(fa, fa * 2 * fp::kStep + fp::kTiny, alpha, a),
                            gerr(fb, fb * 2 * fp::kStep + fp::kTiny, alpha, b),
                            gerr(fu, fu * 2 * fp::kStep + fp::kTiny, alpha, u),
                            slope_up(d, std::fabs(d) * 8 * fp::kStep + fp::kTiny, alpha),
                            reach_of(u, a, b));
    }
    case UnaryFn::kRecip: {
      bool neg = b < 0.0;
      if (!(a > 0.0) && !neg) break;
      // 1/x for x < 0 is -(1/(-x)): the same line mirrored.
      double pa = neg ? -b : a, pb = neg ? -a : b;
      double fa = 1.0 / pa, fb = 1.0 / pb;
      double alpha = -(fa * fb);  // (1/b - 1/a) / (b - a)
      // Tangent point sqrt(pa pb); the midpoint on narrow ranges (O(w^3) tilt).
      double u = clamp_in((pb - pa) < 0.1 * pa ? 0.5 * pa + 0.5 * pb : std::sqrt(pa * pb), pa, pb);
      double fu = 1.0 / u;
      double d = -(fu * fu);  // three roundings
      LinearApprox la = chebyshev_line(true, alpha, gerr(fa, fa * fp::kStep + fp::kTiny, alpha, pa),
                                       gerr(fb, fb * fp::kStep + fp::kTiny, alpha, pb),
                                       gerr(fu, fu * fp::kStep + fp::kTiny, alpha, u),
                                       slope_up(d, std::fabs(d) * 4 * fp::kStep + fp::kTiny, alpha),
                                       reach_of(u, pa, pb));
      if (neg) la.zeta = -la.zeta;
      return la;
    }
    case UnaryFn::kSin:
    case UnaryFn::kCos: {
      double c = 0.5 * a + 0.5 * b;
      double r = reach_of(c, a, b);
      double sc, cc;
      sincos(c, &sc, &cc);
      double f = fn == UnaryFn::kSin ? sc : cc;
      double df = fn == UnaryFn::kSin ? cc : -sc;
      double ef = std::fabs(f) * kRel + fp::kTiny, edf = std::fabs(df) * kRel + fp::kTiny;
      // |f''| = |f| <= |f(c)| + |x - c| on the box, and <= 1.
      double m2 = std::min(1.0, std::fabs(f) + ef + r);
      double alpha = df;
      Ball k = gerr(f, ef, alpha, c);
      double delta0 = (edf * r + 0.5 * m2 * r * r) * kGrow;
      LinearApprox la = line_from_band(alpha, fp::add_down(k.m - (k.r + delta0) * kGrow),
                                       fp::add_up(k.m + (k.r + delta0) * kGrow));
      // Worth it when the remainder is small against the slope's share; near
      // an extremum (alpha ~ 0) the general path compares with the interval.
      if (la.use_line && la.delta <= 0.5 * std::fabs(alpha) * r) return la;
      break;
    }
    default:
      break;
  }
  ok = false;
  return LinearApprox();
}
}  // namespace approx_detail

/// The line for f over X. The functions a bounding evaluation meets most
/// (exp, log, sqrt, inversesqrt, 1/x, sin, cos) take an inline fast path in
/// doubles with explicit error bounds; `range` is then left unbounded (it is
/// only read when use_line is 0) and no flags are added (the fast domains are
/// those where f is defined). Everything else, and every case the fast path
/// declines, goes to approximate_general.
inline LinearApprox approximate(UnaryFn fn, const Interval& x) {
  if (x.lo < x.hi && x.bounded()) {
    bool ok;
    LinearApprox la = approx_detail::fast_line(fn, x.lo, x.hi, ok);
    if (ok && la.use_line) {
      la.range = Interval(-fp::kInf, fp::kInf);
      return la;
    }
  }
  return approximate_general(fn, x);
}

/// The interval of f over X (what approximate() puts in `range`).
Interval apply_interval(UnaryFn fn, const Interval& x);

/// Splits an interval into a centre and a radius with [c - r, c + r] holding
/// it; false when it is unbounded.
inline bool center_radius(const Interval& x, double& c, double& r) {
  if (!x.bounded()) return false;
  c = x.mid();
  r = std::max(fp::add_up(x.hi - c), fp::add_up(c - x.lo));
  return std::isfinite(r);
}

}  // namespace relief
