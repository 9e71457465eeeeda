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
LinearApprox from_error_band(double alpha, double glo, double ghi, const Interval& range) {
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
inline Ball exact(double v) { return {v, 0.0}; }
/// A libm result: within kLibmUlps ulps of the exact value.
inline Ball libm(double v) { return {v, std::fabs(v) * kLibmRel + fp::kTiny}; }
/// A correctly rounded result (sqrt, or one division of exact operands).
inline Ball rounded(double v) { return {v, std::fabs(v) * fp::kStep + fp::kTiny}; }
inline Ball operator+(Ball a, Ball b) {
  double m = a.m + b.m;
  return {m, ((a.r + b.r) + std::fabs(m) * fp::kStep) * kGrow};
}
inline Ball operator-(Ball a, Ball b) {
  double m = a.m - b.m;
  return {m, ((a.r + b.r) + std::fabs(m) * fp::kStep) * kGrow};
}
inline Ball operator-(Ball a) { return {-a.m, a.r}; }
inline Ball operator*(Ball a, Ball b) {
  double m = a.m * b.m;
  return {m, (std::fabs(a.m) * b.r + std::fabs(b.m) * a.r + a.r * b.r + std::fabs(m) * fp::kStep +
              fp::kTiny) *
                 kGrow};
}
/// 1/d for a ball that does not hold 0.
inline Ball recip(Ball d) {
  double m = 1.0 / d.m;
  double ad = std::fabs(d.m);
  return {m, (d.r / (ad * (ad - d.r) * (1.0 - 0x1p-50)) + std::fabs(m) * fp::kStep + fp::kTiny) *
                 kGrow};
}
inline double lower(Ball b) { return fp::add_down(b.m - b.r); }
inline double upper(Ball b) { return fp::add_up(b.m + b.r); }

/// The Chebyshev line from the error g = f - alpha*x at the ends and at a
/// point u inside: for convex f, max g is at an end and, with `slope` the
/// error's derivative at u, min g >= g(u) - |slope| * reach; for concave f
/// the other way round.
LinearApprox chebyshev_line(bool convex, double alpha, Ball ga, Ball gb, Ball gu, Ball slope,
                            double reach) {
  Ball tilt{0.0, (std::fabs(slope.m) + slope.r) * reach * kGrow};
  double glo, ghi;
  if (convex) {
    ghi = std::max(upper(ga), upper(gb));
    glo = lower(gu - tilt);
  } else {
    glo = std::min(lower(ga), lower(gb));
    ghi = upper(gu + tilt);
  }
  return from_error_band(alpha, glo, ghi, Interval());
}

inline double clamp_in(double u, double a, double b) {
  if (!(u >= a)) return a;  // NaN too
  return u <= b ? u : b;
}
inline double reach_of(double u, double a, double b) {
  return std::max(fp::add_up(u - a), fp::add_up(b - u));
}

/// Fast lines; `ok` false means "use the general path".
LinearApprox fast_line(UnaryFn fn, double a, double b, bool& ok) {
  ok = true;
  switch (fn) {
    case UnaryFn::kExp: {
      Ball ea = libm(std::exp(a)), eb = libm(std::exp(b));
      double alpha = (eb.m - ea.m) / (b - a);
      if (!(std::isfinite(alpha) && alpha > 0.0) || eb.m > 1e300) break;
      double u = clamp_in(std::log(alpha), a, b);
      Ball eu = libm(std::exp(u));
      Ball al = exact(alpha);
      return chebyshev_line(true, alpha, ea - al * exact(a), eb - al * exact(b),
                            eu - al * exact(u), eu - al, reach_of(u, a, b));
    }
    case UnaryFn::kLog: {
      if (!(a > 0.0)) break;
      Ball la = libm(std::log(a)), lb = libm(std::log(b));
      double alpha = (lb.m - la.m) / (b - a);
      if (!(std::isfinite(alpha) && alpha > 0.0)) break;
      double u = clamp_in(1.0 / alpha, a, b);
      Ball al = exact(alpha);
      return chebyshev_line(false, alpha, la - al * exact(a), lb - al * exact(b),
                            libm(std::log(u)) - al * exact(u), rounded(1.0 / u) - al,
                            reach_of(u, a, b));
    }
    case UnaryFn::kSqrt: {
      if (!(a >= 0.0)) break;
      Ball sa = rounded(std::sqrt(a)), sb = rounded(std::sqrt(b));
      double sum = sa.m + sb.m;
      if (!(sum > 0.0)) break;
      double alpha = 1.0 / sum;  // (sqrt b - sqrt a) / (b - a)
      double h = 0.5 * sum;
      double u = clamp_in(h * h, a, b);
      Ball su = rounded(std::sqrt(u));
      Ball al = exact(alpha);
      return chebyshev_line(false, alpha, sa - al * exact(a), sb - al * exact(b),
                            su - al * exact(u), exact(0.5) * recip(su) - al, reach_of(u, a, b));
    }
    case UnaryFn::kInverseSqrt: {
      if (!(a > 0.0)) break;
      Ball fa = recip(rounded(std::sqrt(a))), fb = recip(rounded(std::sqrt(b)));
      double alpha = (fb.m - fa.m) / (b - a);
      if (!std::isfinite(alpha)) break;
      double u = clamp_in(0.5 * a + 0.5 * b, a, b);
      Ball fu = recip(rounded(std::sqrt(u)));
      Ball al = exact(alpha);
      return chebyshev_line(true, alpha, fa - al * exact(a), fb - al * exact(b),
                            fu - al * exact(u), exact(-0.5) * fu * fu * fu - al,
                            reach_of(u, a, b));
    }
    case UnaryFn::kRecip: {
      bool neg = b < 0.0;
      if (!(a > 0.0) && !neg) break;
      // 1/x for x < 0 is -(1/(-x)): the same line mirrored.
      double pa = neg ? -b : a, pb = neg ? -a : b;
      Ball fa = rounded(1.0 / pa), fb = rounded(1.0 / pb);
      double alpha = -(fa.m * fb.m);  // (1/b - 1/a) / (b - a)
      double u = clamp_in(std::sqrt(pa) * std::sqrt(pb), pa, pb);
      Ball fu = rounded(1.0 / u);
      Ball al = exact(alpha);
      LinearApprox la = chebyshev_line(true, alpha, fa - al * exact(pa), fb - al * exact(pb),
                                       fu - al * exact(u), -(fu * fu) - al, reach_of(u, pa, pb));
      if (neg) la.zeta = -la.zeta;
      return la;
    }
    case UnaryFn::kSin:
    case UnaryFn::kCos: {
      double c = 0.5 * a + 0.5 * b;
      double r = reach_of(c, a, b);
      double sc, cc;
      sincos(c, &sc, &cc);
      Ball f = libm(fn == UnaryFn::kSin ? sc : cc);
      Ball df = libm(fn == UnaryFn::kSin ? cc : -sc);
      // |f''| = |f| <= |f(c)| + |x - c| on the box, and <= 1.
      double m2 = std::min(1.0, std::fabs(f.m) + f.r + r);
      double alpha = df.m;
      Ball k = f - exact(alpha) * exact(c);
      double delta0 = (df.r * r + 0.5 * m2 * r * r) * kGrow;
      LinearApprox la = from_error_band(alpha, lower(k - Ball{0.0, delta0}),
                                        upper(k + Ball{0.0, delta0}), Interval());
      // Worth it when the remainder is small against the slope's share; near
      // an extremum (alpha ~ 0) the general path compares with the interval.
      if (la.use_line && la.delta <= 0.5 * std::fabs(alpha) * r) return la;
      break;
    }
    default: break;
  }
  ok = false;
  return LinearApprox();
}

}  // namespace

Interval apply_interval(UnaryFn fn, const Interval& x) {
  switch (fn) {
    case UnaryFn::kSqrt: return sqrt(x);
    case UnaryFn::kInverseSqrt: return inversesqrt(x);
    case UnaryFn::kExp: return exp(x);
    case UnaryFn::kLog: return log(x);
    case UnaryFn::kRecip: return Interval(1.0) / x;
    case UnaryFn::kSin: return sin(x);
    case UnaryFn::kCos: return cos(x);
    case UnaryFn::kTan: return tan(x);
    case UnaryFn::kAsin: return asin(x);
    case UnaryFn::kAcos: return acos(x);
    case UnaryFn::kAtan: return atan(x);
    case UnaryFn::kAbs: return abs(x);
    case UnaryFn::kRelu: return max(x, Interval(0.0));
  }
  return Interval::entire(kMaybeNaN);
}

LinearApprox approximate(UnaryFn fn, const Interval& xin) {
  // `range` carries only the flags f itself adds; the input's travel with x.
  Interval x = xin;
  x.flags = kNoFlags;
  if (x.lo < x.hi && x.bounded()) {
    bool ok;
    LinearApprox la = fast_line(fn, x.lo, x.hi, ok);
    if (ok && la.use_line) {
      // The fast functions add no flags on their fast domains (x > 0 for
      // log, recip and inversesqrt, x >= 0 for sqrt).
      la.range = Interval(-fp::kInf, fp::kInf);
      return la;
    }
  }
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
    default: break;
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
    default: break;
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
