// Chebyshev and Taylor linear approximations (docs/range-arithmetic.md).
//
// Chebyshev, for f convex on [a,b] (concave f is handled as -(-f)):
//   alpha = (f(b) - f(a)) / (b - a), computed in plain double: any alpha is
//   sound, because the error g(x) = f(x) - alpha*x is bounded rigorously below.
//   g is convex, so max g = max(g(a), g(b)), each bounded above in interval
//   arithmetic. At the tangent point u (f'(u) ~ alpha), for every x in [a,b]
//   g(x) >= g(u) + g'(u)(x - u) >= g(u) - |f'(u) - alpha| * max(u - a, b - u),
//   again in interval arithmetic, which bounds min g below even though u is
//   only approximately the minimiser.
// Taylor, for any C2 f: with c the centre and r the radius,
//   f(x) = f(c) + f'(c)(x - c) + f''(xi)/2 (x - c)^2, so
//   f(x) in alpha*x + [f(c) - alpha*c] + (f'(c) - alpha)[-r, r] + f''(X)/2 [0, r^2].
#include "shaders/range/linear_approx.h"

#include <cmath>

namespace relief {

namespace {

using fp::kInf;

Interval point(double v) { return Interval(fp::libm_down(v), fp::libm_up(v)); }

/// Builds (alpha, zeta, delta) from a rigorous enclosure [glo, ghi] of
/// f(x) - alpha*x over X.
[[gnu::always_inline]] inline LinearApprox from_error_band(double alpha, double glo, double ghi,
                                                           const Interval& range) {
  LinearApprox la;
  la.range = range;
  if (!std::isfinite(alpha) || !std::isfinite(glo) || !std::isfinite(ghi)) return la;
  la.alpha = alpha;
  la.zeta = 0.5 * glo + 0.5 * ghi;
  la.delta = std::max(fp::add_up(ghi - la.zeta), fp::add_up(la.zeta - glo));
  la.use_line = std::isfinite(la.delta);
  return la;
}

/// A function, its derivative (rigorous point intervals) and an approximate
/// inverse of its derivative; p is a parameter (the exponent of pow).
struct ConvexFn {
  Interval (*f)(double x, double p);
  Interval (*df)(double x, double p);
  double (*tangent)(double alpha, double p);  ///< u with f'(u) ~ alpha
};

/// Chebyshev line for f, where s*f (s = +-1) is convex on [a, b].
LinearApprox chebyshev(const ConvexFn& fn, double p, double s, const Interval& x,
                       const Interval& range) {
  double a = x.lo, b = x.hi;
  if (!(a < b) || !std::isfinite(a) || !std::isfinite(b)) {
    // A point (or unbounded) input: a flat line through the interval.
    LinearApprox la;
    la.range = range;
    double c, r;
    if (center_radius(range, c, r)) {
      la.zeta = c;
      la.delta = r;
      la.use_line = true;
    }
    return la;
  }
  // Work with h = s*f, convex.
  Interval fa = fn.f(a, p) * s, fb = fn.f(b, p) * s;
  double alpha = (fb.mid() - fa.mid()) / (b - a);
  if (!std::isfinite(alpha)) return from_error_band(alpha, 0, 0, range);
  Interval ga = fa - Interval(alpha) * a;
  Interval gb = fb - Interval(alpha) * b;
  double ghi = std::max(ga.hi, gb.hi);
  double u = fn.tangent(s * alpha, p);
  if (!(u >= a)) u = a;  // also catches NaN
  if (!(u <= b)) u = b;
  Interval gu = fn.f(u, p) * s - Interval(alpha) * u;
  Interval slope = fn.df(u, p) * s - Interval(alpha);
  double reach = std::max(fp::add_up(u - a), fp::add_up(b - u));
  double glo = (gu - abs(slope) * Interval(0.0, reach)).lo;
  LinearApprox la = from_error_band(alpha, glo, ghi, range);
  // Back from h to f = s*h.
  la.alpha *= s;
  la.zeta *= s;
  return la;
}

/// Taylor line with a rigorous second-order remainder.
LinearApprox taylor(Interval fc, Interval dfc, Interval d2f, double c, double r,
                    const Interval& range) {
  double alpha = dfc.mid();
  Interval k = fc - Interval(alpha) * c + (dfc - Interval(alpha)) * Interval(-r, r) +
               0.5 * d2f * Interval(0.0, fp::up(r * r));
  LinearApprox la;
  la.range = range;
  if (!k.bounded() || !std::isfinite(alpha)) return la;
  la.alpha = alpha;
  double kc, kr;
  if (!center_radius(k, kc, kr)) return la;
  la.zeta = kc;
  la.delta = kr;
  // The line's own range has width ~ 2(|alpha| r + delta); beyond 1.25x the
  // interval's width, correlation is not worth the extra width.
  double w_line = 2.0 * (std::fabs(alpha) * r + kr);
  la.use_line = std::isfinite(w_line) && w_line <= 1.25 * range.width();
  return la;
}

// ---- the convex and concave pieces: f, f', and u with f'(u) = alpha ----
Interval f_exp(double x, double) { return point(std::exp(x)); }
double t_exp(double alpha, double) { return std::log(alpha); }
Interval f_log(double x, double) { return point(std::log(x)); }
Interval df_log(double x, double) { return Interval(1.0) / Interval(x); }
double t_log(double alpha, double) { return 1.0 / alpha; }
Interval f_sqrt(double x, double) { return sqrt(Interval(x)); }
Interval df_sqrt(double x, double) { return 0.5 * inversesqrt(Interval(x)); }
double t_sqrt(double alpha, double) { return 0.25 / (alpha * alpha); }
Interval f_isqrt(double x, double) { return inversesqrt(Interval(x)); }
Interval df_isqrt(double x, double) {
  Interval ix = inversesqrt(Interval(x));
  return -0.5 * ix * ix * ix;
}
double t_isqrt(double alpha, double) { return std::pow(-2.0 * alpha, -2.0 / 3.0); }
Interval f_recip(double x, double) { return Interval(1.0) / Interval(x); }
Interval df_recip(double x, double) { return -(Interval(1.0) / sqr(Interval(x))); }
double t_recip(double alpha, double) { return std::sqrt(-1.0 / alpha); }
Interval f_pow(double x, double y) { return pow(Interval(x), y); }
Interval df_pow(double x, double y) { return y * pow(Interval(x), y - 1.0); }
double t_pow(double alpha, double y) { return std::pow(alpha / y, 1.0 / (y - 1.0)); }

constexpr ConvexFn kExpFn{f_exp, f_exp, t_exp};
constexpr ConvexFn kLogFn{f_log, df_log, t_log};
constexpr ConvexFn kSqrtFn{f_sqrt, df_sqrt, t_sqrt};
constexpr ConvexFn kIsqrtFn{f_isqrt, df_isqrt, t_isqrt};
constexpr ConvexFn kRecipFn{f_recip, df_recip, t_recip};
constexpr ConvexFn kPowFn{f_pow, df_pow, t_pow};

}  // namespace

Interval apply_interval(UnaryFn fn, const Interval& x) {
  switch (fn) {
    case UnaryFn::kSqrt:
      return sqrt(x);
    case UnaryFn::kInverseSqrt:
      return inversesqrt(x);
    case UnaryFn::kExp:
      return exp(x);
    case UnaryFn::kLog:
      return log(x);
    case UnaryFn::kRecip:
      return Interval(1.0) / x;
    case UnaryFn::kSin:
      return sin(x);
    case UnaryFn::kCos:
      return cos(x);
    case UnaryFn::kTan:
      return tan(x);
    case UnaryFn::kAsin:
      return asin(x);
    case UnaryFn::kAcos:
      return acos(x);
    case UnaryFn::kAtan:
      return atan(x);
    case UnaryFn::kAbs:
      return abs(x);
    case UnaryFn::kRelu:
      return max(x, Interval(0.0));
  }
  return Interval::entire(kMaybeNaN);
}

LinearApprox approximate_general(UnaryFn fn, const Interval& xin) {
  // `range` carries only the flags f itself adds; the input's travel with x.
  Interval x = xin;
  x.flags = kNoFlags;
  Interval range = apply_interval(fn, x);
  LinearApprox none;
  none.range = range;
  if (!x.bounded() || !range.bounded()) return none;

  switch (fn) {
    case UnaryFn::kExp:
      return chebyshev(kExpFn, 0.0, 1.0, x, range);
    case UnaryFn::kLog: {
      if (!(x.lo > 0.0)) return none;
      return chebyshev(kLogFn, 0.0, -1.0, x, range);  // log is concave
    }
    case UnaryFn::kSqrt: {
      Interval xc(std::max(x.lo, 0.0), std::max(x.hi, 0.0));
      return chebyshev(kSqrtFn, 0.0, -1.0, xc, range);  // sqrt is concave
    }
    case UnaryFn::kInverseSqrt: {
      if (!(x.lo > 0.0)) return none;
      return chebyshev(kIsqrtFn, 0.0, 1.0, x, range);
    }
    case UnaryFn::kRecip: {
      // 1/x is convex for x > 0, and 1/x = -(1/(-x)) for x < 0.
      if (x.lo > 0.0) return chebyshev(kRecipFn, 0.0, 1.0, x, range);
      if (x.hi < 0.0) {
        LinearApprox la = chebyshev(kRecipFn, 0.0, 1.0, -x, range);
        // f(x) = -g(-x) with g(y) in alpha*y + zeta +- delta.
        la.zeta = -la.zeta;
        return la;
      }
      return none;
    }
    case UnaryFn::kAbs:
    case UnaryFn::kRelu: {
      double a = x.lo, b = x.hi;
      if (a >= 0.0) return from_error_band(1.0, 0.0, 0.0, range);
      if (b <= 0.0) {
        return fn == UnaryFn::kAbs ? from_error_band(-1.0, 0.0, 0.0, range)
                                   : from_error_band(0.0, 0.0, 0.0, range);
      }
      // Convex with a kink at 0, where g = f - alpha*x is 0 and minimal.
      double fa = fn == UnaryFn::kAbs ? -a : 0.0;
      double alpha = (b - fa) / (b - a);
      Interval ga = Interval(fa) - Interval(alpha) * a;
      Interval gb = Interval(b) - Interval(alpha) * b;
      return from_error_band(alpha, 0.0, std::max(ga.hi, gb.hi), range);
    }
    default:
      break;
  }

  // Taylor forms.
  double c, r;
  if (!center_radius(x, c, r)) return none;
  Interval xc(c);
  switch (fn) {
    case UnaryFn::kSin:
      return taylor(sin(xc), cos(xc), -sin(x), c, r, range);
    case UnaryFn::kCos:
      return taylor(cos(xc), -sin(xc), -cos(x), c, r, range);
    case UnaryFn::kTan: {
      Interval tc = tan(xc), tx = tan(x);
      return taylor(tc, 1.0 + sqr(tc), 2.0 * tx * (1.0 + sqr(tx)), c, r, range);
    }
    case UnaryFn::kAsin:
    case UnaryFn::kAcos: {
      if (!(x.lo > -1.0 && x.hi < 1.0)) return none;
      double s = fn == UnaryFn::kAsin ? 1.0 : -1.0;
      Interval fc = fn == UnaryFn::kAsin ? asin(xc) : acos(xc);
      Interval dfc = s * inversesqrt(1.0 - sqr(xc));
      Interval q = inversesqrt(1.0 - sqr(x));
      return taylor(fc, dfc, s * x * q * q * q, c, r, range);
    }
    case UnaryFn::kAtan: {
      Interval d = Interval(1.0) / (1.0 + sqr(xc));
      Interval den = 1.0 + sqr(x);
      return taylor(atan(xc), d, -2.0 * x / sqr(den), c, r, range);
    }
    default:
      break;
  }
  return none;
}

LinearApprox approximate_pow(const Interval& xin, double y) {
  Interval range = pow(xin, y);
  Interval x = xin;
  x.flags = kNoFlags;
  LinearApprox none;
  none.range = range;
  if (!x.bounded() || !range.bounded() || !std::isfinite(y)) return none;
  if (y == 0.0) return from_error_band(0.0, 1.0, 1.0, range);
  if (y == 1.0) return from_error_band(1.0, 0.0, 0.0, range);
  bool integer = std::floor(y) == y && std::fabs(y) < 0x1p53;
  // On x > 0, x^y is convex for y >= 1 or y <= 0 and concave for 0 < y < 1.
  auto positive = [&](const Interval& xp) {
    double s = (y >= 1.0 || y <= 0.0) ? 1.0 : -1.0;
    return chebyshev(kPowFn, y, s, xp, range);
  };
  if (x.lo >= 0.0) {
    if (y < 0.0 && !(x.lo > 0.0)) return none;
    return positive(x);
  }
  if (x.hi <= 0.0 && integer) {
    // x^n = (-1)^n (-x)^n: a line for (-x)^n mapped back.
    LinearApprox la = positive(-x);
    if (!la.use_line) return none;
    bool odd = std::fmod(y, 2.0) != 0.0;
    // (-x)^n in alpha*(-x) + zeta +- delta  =>  x^n in (-+)(alpha*(-x) + zeta).
    if (odd) {
      la.zeta = -la.zeta;
    } else {
      la.alpha = -la.alpha;
    }
    la.range = range;
    return la;
  }
  if (integer && x.lo < 0.0 && x.hi > 0.0) {
    // A range across 0: Taylor form with the second derivative over X.
    double c, r;
    if (!center_radius(x, c, r)) return none;
    Interval xc(c);
    Interval fc = pow(xc, y), dfc = y * pow(xc, y - 1.0);
    Interval d2 = y * (y - 1.0) * pow(x, y - 2.0);
    return taylor(fc, dfc, d2, c, r, range);
  }
  return none;
}

}  // namespace relief
