// ReducedAffine: x0 + xu*e_u + xv*e_v + err*[-1,1] (Messine's AF1), the default
// domain for bounding. e_u and e_v are the cell's parameters, u = uc + hu*e_u
// and v = vc + hv*e_v; every approximation and rounding error goes into err,
// which is never negative. Fixed size (4 doubles), no allocation.
#pragma once

#include <cmath>

#include "shaders/range/interval.h"
#include "shaders/range/linear_approx.h"

namespace relief {

class ReducedAffine {
 public:
  double x0 = 0.0;   ///< centre
  double xu = 0.0;   ///< coefficient of e_u
  double xv = 0.0;   ///< coefficient of e_v
  double err = 0.0;  ///< >= 0; +inf means unbounded
  RangeFlags flags = kNoFlags;

  constexpr ReducedAffine() = default;
  constexpr explicit ReducedAffine(double c) : x0(c) {
    if (c != c) *this = unbounded(kMaybeNaN);
  }
  constexpr ReducedAffine(double c, double cu, double cv, double e, RangeFlags f = kNoFlags)
      : x0(c), xu(cu), xv(cv), err(e), flags(f) {}

  static constexpr ReducedAffine unbounded(RangeFlags f = kNoFlags) {
    return ReducedAffine(0.0, 0.0, 0.0, fp::kInf, f);
  }
  /// The parameter range [lo, hi] as centre + radius * e_axis (axis 0 = u,
  /// 1 = v). The centre and radius are chosen so the form holds [lo, hi].
  static ReducedAffine variable(double lo, double hi, int axis) {
    double c = 0.5 * lo + 0.5 * hi;
    double r = std::max(fp::add_up(hi - c), fp::add_up(c - lo));
    ReducedAffine a(c);
    (axis == 0 ? a.xu : a.xv) = r;
    return a;
  }
  /// An interval as centre + error: no correlation with anything.
  static ReducedAffine from_interval(const Interval& x) {
    double c, r;
    if (!center_radius(x, c, r)) return unbounded(x.flags);
    return ReducedAffine(c, 0.0, 0.0, r, x.flags);
  }

  bool bounded() const { return err != fp::kInf; }
  /// Sum of the absolute coefficients and the error, rounded up.
  double radius() const { return fp::sum_up(std::fabs(xu) + std::fabs(xv) + err); }
  Interval range() const {
    double r = radius();
    if (!(r <= fp::kMaxFinite) || !std::isfinite(x0)) return Interval::entire(flags);
    return Interval(fp::add_down(x0 - r), fp::add_up(x0 + r), flags);
  }
  bool discontinuous() const { return flags & kDiscontinuous; }
  bool maybe_nan() const { return flags & kMaybeNaN; }

  /// Keeps the unbounded state canonical (a NaN or inf anywhere -> unbounded).
  ReducedAffine& normalize() {
    if (!(std::isfinite(x0) && std::isfinite(xu) && std::isfinite(xv) && err <= fp::kMaxFinite)) {
      *this = unbounded(flags);
    }
    return *this;
  }
};

inline Interval range(const ReducedAffine& x) { return x.range(); }
inline RangeFlags flags_of(const ReducedAffine& x) { return x.flags; }

// ---- affine operations: exact up to rounding ----
inline ReducedAffine operator-(const ReducedAffine& a) {
  return ReducedAffine(-a.x0, -a.xu, -a.xv, a.err, a.flags);
}
/// The centre's rounding error is taken exactly (TwoSum), so sums of exact
/// constants stay exact (loop counters decide their conditions).
inline ReducedAffine operator+(const ReducedAffine& a, const ReducedAffine& b) {
  double c, e;
  fp::two_sum(a.x0, b.x0, c, e);
  ReducedAffine z(c, a.xu + b.xu, a.xv + b.xv, 0.0, a.flags | b.flags);
  double rnd = std::fabs(e) + (std::fabs(z.xu) + std::fabs(z.xv)) * fp::kStep;
  z.err = fp::sum_up(a.err + b.err + rnd);
  return z.normalize();
}
inline ReducedAffine operator-(const ReducedAffine& a, const ReducedAffine& b) {
  double c, e;
  fp::two_sum(a.x0, -b.x0, c, e);
  ReducedAffine z(c, a.xu - b.xu, a.xv - b.xv, 0.0, a.flags | b.flags);
  double rnd = std::fabs(e) + (std::fabs(z.xu) + std::fabs(z.xv)) * fp::kStep;
  z.err = fp::sum_up(a.err + b.err + rnd);
  return z.normalize();
}
inline ReducedAffine operator+(const ReducedAffine& a, double s) {
  ReducedAffine z = a;
  double e;
  fp::two_sum(a.x0, s, z.x0, e);
  z.err = fp::sum_up(a.err + std::fabs(e));
  return z.normalize();
}
inline ReducedAffine operator+(double s, const ReducedAffine& a) { return a + s; }
inline ReducedAffine operator-(const ReducedAffine& a, double s) { return a + (-s); }
inline ReducedAffine operator-(double s, const ReducedAffine& a) { return (-a) + s; }
inline ReducedAffine operator*(const ReducedAffine& a, double s) {
  if (a.xu == 0.0 && a.xv == 0.0 && a.err == 0.0) {
    double p, e;
    fp::two_prod(a.x0, s, p, e);
    if (fp::two_prod_ok(a.x0, s, p)) return ReducedAffine(p, 0.0, 0.0, std::fabs(e), a.flags);
  }
  ReducedAffine z(a.x0 * s, a.xu * s, a.xv * s, 0.0, a.flags);
  double rnd = (std::fabs(z.x0) + std::fabs(z.xu) + std::fabs(z.xv)) * fp::kStep + 3 * fp::kTiny;
  z.err = fp::sum_up(a.err * std::fabs(s) * (1.0 + fp::kStep) + rnd);
  if (s == 0.0 && a.bounded()) z.err = 0.0;
  return z.normalize();
}
inline ReducedAffine operator*(double s, const ReducedAffine& a) { return a * s; }

/// The product. The quadratic part is split into its squares, which are
/// nonnegative (e^2 in [0,1] gives a centre shift and half the width), and
/// its cross terms; so x*x of an input is exact: e_u^2 in [0, 1].
inline ReducedAffine operator*(const ReducedAffine& a, const ReducedAffine& b) {
  RangeFlags f = a.flags | b.flags;
  if (!a.bounded() || !b.bounded()) return ReducedAffine::unbounded(f);
  if (b.xu == 0.0 && b.xv == 0.0 && b.err == 0.0) {
    ReducedAffine z = a * b.x0;
    z.flags = f;
    return z;
  }
  double p0 = a.x0 * b.x0;
  double pu1 = a.x0 * b.xu, pu2 = b.x0 * a.xu;
  double pv1 = a.x0 * b.xv, pv2 = b.x0 * a.xv;
  double duu = a.xu * b.xu, dvv = a.xv * b.xv;
  double c1 = a.xu * b.xv, c2 = a.xv * b.xu;
  double cross = std::fabs(c1 + c2);
  double shift = 0.5 * (duu + dvv);
  ReducedAffine z(p0 + shift, pu1 + pu2, pv1 + pv2, 0.0, f);
  double ra = std::fabs(a.xu) + std::fabs(a.xv), rb = std::fabs(b.xu) + std::fabs(b.xv);
  double nonlin = 0.5 * (std::fabs(duu) + std::fabs(dvv)) + cross + ra * b.err + a.err * rb +
                  a.err * b.err + std::fabs(a.x0) * b.err + std::fabs(b.x0) * a.err;
  // Rounding: each product and sum above errs by at most 2^-52 of its size.
  double rnd = (std::fabs(p0) + std::fabs(shift) + std::fabs(z.x0) + std::fabs(pu1) +
                std::fabs(pu2) + std::fabs(z.xu) + std::fabs(pv1) + std::fabs(pv2) +
                std::fabs(z.xv) + std::fabs(duu) + std::fabs(dvv) + std::fabs(c1) + std::fabs(c2)) *
                   fp::kStep +
               16 * fp::kTiny;
  z.err = fp::sum_up(nonlin * (1.0 + 4 * fp::kStep) + rnd);
  return z.normalize();
}

/// x^2. Unlike a product of two values, both factors share the error term
/// too: x = L + d with L = x0 + xu e_u + xv e_v and |d| <= err the same at
/// every point, so x^2 = L^2 + 2 L d + d^2 with d^2 in [0, err^2], where a
/// product of independent errors gives [-err^2, err^2]. The square of a value
/// that is all error (mod over a jump, a clamp's interval) thus keeps its
/// lower bound 0 instead of -err^2.
inline ReducedAffine sqr(const ReducedAffine& a) {
  if (!a.bounded()) return ReducedAffine::unbounded(a.flags);
  if (a.xu == 0.0 && a.xv == 0.0 && a.err == 0.0) return a * a.x0;
  double p0 = a.x0 * a.x0;
  double pu = 2.0 * (a.x0 * a.xu), pv = 2.0 * (a.x0 * a.xv);  // times 2 is exact
  double duu = a.xu * a.xu, dvv = a.xv * a.xv, dee = a.err * a.err;
  double c = 2.0 * std::fabs(a.xu * a.xv);
  double shift = 0.5 * (duu + dvv + dee);
  ReducedAffine z(p0 + shift, pu, pv, 0.0, a.flags);
  // Squares: e^2 in [0, 1] is shift +- shift; cross terms +- c; 2 L d.
  double nonlin = shift + c + 2.0 * (std::fabs(a.x0) + std::fabs(a.xu) + std::fabs(a.xv)) * a.err;
  // Rounding: each product and sum above errs by at most 2^-52 of its size.
  double rnd = (std::fabs(p0) + std::fabs(shift) + std::fabs(z.x0) + std::fabs(pu) + std::fabs(pv) +
                duu + dvv + dee + c) *
                   fp::kStep +
               16 * fp::kTiny;
  z.err = fp::sum_up(nonlin * (1.0 + 4 * fp::kStep) + rnd);
  return z.normalize();
}

/// alpha*x + zeta +- delta, or the interval when the line is not worth it.
inline ReducedAffine apply(const ReducedAffine& x, const LinearApprox& la) {
  RangeFlags f = x.flags | la.range.flags;
  if (!la.use_line || !x.bounded()) {
    ReducedAffine r = ReducedAffine::from_interval(la.range);
    r.flags |= f;
    return r;
  }
  double p0 = x.x0 * la.alpha;
  ReducedAffine z(p0 + la.zeta, x.xu * la.alpha, x.xv * la.alpha, 0.0, f);
  double rnd = (std::fabs(p0) + std::fabs(z.x0) + std::fabs(z.xu) + std::fabs(z.xv)) * fp::kStep +
               3 * fp::kTiny;
  z.err = fp::sum_up(x.err * std::fabs(la.alpha) * (1.0 + fp::kStep) + la.delta + rnd);
  return z.normalize();
}

inline ReducedAffine operator/(const ReducedAffine& a, const ReducedAffine& b) {
  Interval rb = b.range();
  if (rb.contains(0.0)) {  // unbounded; the interval quotient knows whether 0/0 can occur
    ReducedAffine z = ReducedAffine::from_interval(a.range() / rb);
    z.flags |= a.flags | b.flags;
    return z;
  }
  return a * apply(b, approximate(UnaryFn::kRecip, rb));
}
inline ReducedAffine operator/(const ReducedAffine& a, double s) {
  if (s == 0.0) return ReducedAffine::unbounded(a.flags | kMaybeNaN);
  return a * apply(ReducedAffine(s), approximate(UnaryFn::kRecip, Interval(s)));
}
inline ReducedAffine operator/(double s, const ReducedAffine& a) {
  return apply(a, approximate(UnaryFn::kRecip, a.range())) * s;
}
inline ReducedAffine& operator+=(ReducedAffine& a, const ReducedAffine& b) { return a = a + b; }
inline ReducedAffine& operator-=(ReducedAffine& a, const ReducedAffine& b) { return a = a - b; }
inline ReducedAffine& operator*=(ReducedAffine& a, const ReducedAffine& b) { return a = a * b; }
inline ReducedAffine& operator/=(ReducedAffine& a, const ReducedAffine& b) { return a = a / b; }

/// The hull of two forms, keeping what they share: (a+b)/2 +- |a-b|/2.
inline ReducedAffine hull(const ReducedAffine& a, const ReducedAffine& b) {
  ReducedAffine m = (a + b) * 0.5;
  Interval d = ((a - b) * 0.5).range();
  m.err = fp::sum_up(m.err + std::max(std::fabs(d.lo), std::fabs(d.hi)));
  m.flags |= a.flags | b.flags;
  return m.normalize();
}

}  // namespace relief
