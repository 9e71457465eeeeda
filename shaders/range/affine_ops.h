// The built-ins of the two affine domains (ReducedAffine and Affine), written
// once. Non-affine functions go through approximate() (Chebyshev or Taylor
// lines, linear_approx.h); piecewise-constant ones become constants when the
// range does not cross a jump, and an interval with kDiscontinuous when it
// does.
#pragma once

#include <type_traits>

#include "shaders/range/affine.h"
#include "shaders/range/interval.h"
#include "shaders/range/linear_approx.h"
#include "shaders/range/reduced_affine.h"

namespace relief {

template <class T>
struct is_affine_form : std::false_type {};
template <>
struct is_affine_form<ReducedAffine> : std::true_type {};
template <int K>
struct is_affine_form<AffineK<K>> : std::true_type {};
template <class T>
concept AffineForm = is_affine_form<T>::value;
/// Whether T names its rounding errors by fresh symbols (AffineSymbols).
template <class T>
inline constexpr bool takes_fresh_symbols_v =
    is_affine_form<T>::value && !std::is_same_v<T, ReducedAffine>;
/// One evaluation's symbol scope: AffineSymbols::Evaluation for the domains
/// that take fresh symbols, nothing for the others.
struct NoSymbolScope {
  void inputs_ready() const {}
};
template <class T>
using SymbolScope =
    std::conditional_t<takes_fresh_symbols_v<T>, AffineSymbols::Evaluation, NoSymbolScope>;

namespace affine_detail {
template <AffineForm A>
A unary(const A& x, UnaryFn fn) {
  return apply(x, approximate(fn, x.range()));
}
/// An interval result (e.g. of a piecewise-constant function) as a form: a
/// constant when it is a point.
template <AffineForm A>
A from_result(const Interval& r, RangeFlags input_flags) {
  A z = r.is_point() ? A(r.lo) : A::from_interval(r);
  z.flags |= r.flags | input_flags;
  return z;
}
/// The narrower of an affine result and the interval of the same function;
/// the affine one is kept unless it is more than 1.25x wider, for its
/// correlations.
template <AffineForm A>
A narrower(const A& a, const Interval& iv) {
  Interval ra = a.range();
  if (ra.bounded() && ra.width() <= 1.25 * iv.width()) return a;
  A z = A::from_interval(iv);
  z.flags |= a.flags | iv.flags;
  return z;
}
template <AffineForm A>
A constant_interval(double lo, double hi) {
  return A::from_interval(Interval(lo, hi));
}
}  // namespace affine_detail

template <AffineForm A>
A sqrt(const A& x) {
  return affine_detail::unary(x, UnaryFn::kSqrt);
}
template <AffineForm A>
A inversesqrt(const A& x) {
  return affine_detail::unary(x, UnaryFn::kInverseSqrt);
}
template <AffineForm A>
A exp(const A& x) {
  return affine_detail::unary(x, UnaryFn::kExp);
}
template <AffineForm A>
A log(const A& x) {
  return affine_detail::unary(x, UnaryFn::kLog);
}
template <AffineForm A>
A sin(const A& x) {
  return affine_detail::unary(x, UnaryFn::kSin);
}
template <AffineForm A>
A cos(const A& x) {
  return affine_detail::unary(x, UnaryFn::kCos);
}
template <AffineForm A>
A tan(const A& x) {
  return affine_detail::unary(x, UnaryFn::kTan);
}
template <AffineForm A>
A asin(const A& x) {
  return affine_detail::unary(x, UnaryFn::kAsin);
}
template <AffineForm A>
A acos(const A& x) {
  return affine_detail::unary(x, UnaryFn::kAcos);
}
template <AffineForm A>
A atan(const A& x) {
  return affine_detail::unary(x, UnaryFn::kAtan);
}
template <AffineForm A>
A abs(const A& x) {
  return affine_detail::unary(x, UnaryFn::kAbs);
}
template <AffineForm A>
A pow(const A& x, double y) {
  return apply(x, approximate_pow(x.range(), y));
}
template <AffineForm A>
A pow(const A& x, const A& y) {
  Interval ry = y.range();
  if (ry.is_point() && ry.bounded()) {
    A z = pow(x, ry.lo);
    z.flags |= y.flags;
    return z;
  }
  Interval rx = x.range();
  Interval iv = pow(rx, ry);
  if (rx.lo > 0.0) {
    A z = exp(y * log(x));
    return affine_detail::narrower(z, iv);
  }
  A z = A::from_interval(iv);
  z.flags |= x.flags | y.flags;
  return z;
}
template <AffineForm A>
A atan2(const A& y, const A& x) {
  Interval rx = x.range(), ry = y.range();
  using interval_constants::kPiHi;
  using interval_constants::kPiLo;
  if (rx.lo > 0.0) return atan(y / x);
  if (ry.lo > 0.0)
    return affine_detail::constant_interval<A>(0.5 * kPiLo, 0.5 * kPiHi) - atan(x / y);
  if (ry.hi < 0.0)
    return -affine_detail::constant_interval<A>(0.5 * kPiLo, 0.5 * kPiHi) - atan(x / y);
  return affine_detail::from_result<A>(atan2(ry, rx), x.flags | y.flags);
}

/// max(a, b) = b + relu(a - b) and min(a, b) = a - relu(a - b), unless the
/// ranges already decide.
template <AffineForm A>
A max(const A& a, const A& b) {
  Interval ra = a.range(), rb = b.range();
  RangeFlags f = a.flags | b.flags;
  A z = ra.lo >= rb.hi ? a : (rb.lo >= ra.hi ? b : b + affine_detail::unary(a - b, UnaryFn::kRelu));
  z.flags |= f;
  return z;
}
template <AffineForm A>
A min(const A& a, const A& b) {
  Interval ra = a.range(), rb = b.range();
  RangeFlags f = a.flags | b.flags;
  A z = ra.hi <= rb.lo ? a : (rb.hi <= ra.lo ? b : a - affine_detail::unary(a - b, UnaryFn::kRelu));
  z.flags |= f;
  return z;
}
template <AffineForm A>
A clamp(const A& x, const A& lo, const A& hi) {
  return min(max(x, lo), hi);
}
template <AffineForm A>
A mix(const A& a, const A& b, const A& t) {
  return a * (1.0 - t) + b * t;
}

template <AffineForm A>
A floor(const A& x) {
  return affine_detail::from_result<A>(floor(x.range()), x.flags);
}
template <AffineForm A>
A ceil(const A& x) {
  return affine_detail::from_result<A>(ceil(x.range()), x.flags);
}
template <AffineForm A>
A round(const A& x) {
  return affine_detail::from_result<A>(round(x.range()), x.flags);
}
template <AffineForm A>
A sign(const A& x) {
  return affine_detail::from_result<A>(sign(x.range()), x.flags);
}
template <AffineForm A>
A step(const A& edge, const A& x) {
  // Decided on the difference, which keeps the correlation of edge and x.
  Interval d = (x - edge).range();
  RangeFlags f = edge.flags | x.flags;
  if (d.lo >= 0.0) return affine_detail::from_result<A>(Interval(1.0), f);
  if (d.hi < 0.0) return affine_detail::from_result<A>(Interval(0.0), f);
  return affine_detail::from_result<A>(Interval(0.0, 1.0, kDiscontinuous), f);
}
/// RenderMan mod: on one branch of the sawtooth (floor(a/b) constant over the
/// range) it is the affine a - b*k, which keeps correlations.
template <AffineForm A>
A mod(const A& a, const A& b) {
  Interval ra = a.range(), rb = b.range();
  RangeFlags f = a.flags | b.flags;
  if (rb.lo > 0.0 || rb.hi < 0.0) {
    Interval q = ra / rb;
    double kl = std::floor(q.lo), kh = std::floor(q.hi);
    if (kl == kh && std::isfinite(kl)) {
      A z = a - b * kl;
      z.flags |= f;
      return affine_detail::narrower(z, mod(ra, rb));
    }
  }
  return affine_detail::from_result<A>(mod(ra, rb), f);
}
template <AffineForm A>
A smoothstep(const A& e0, const A& e1, const A& x) {
  Interval r0 = e0.range(), r1 = e1.range(), rx = x.range();
  Interval iv = smoothstep(r0, r1, rx);
  RangeFlags f = e0.flags | e1.flags | x.flags;
  if (iv.is_point() || !(r0.hi < r1.lo)) return affine_detail::from_result<A>(iv, f);
  // t = clamp((x - e0) / (e1 - e0), 0, 1); t^2 (3 - 2t)
  A t = clamp((x - e0) / (e1 - e0), A(0.0), A(1.0));
  A z = sqr(t) * (3.0 - 2.0 * t);
  z.flags |= f;
  return affine_detail::narrower(z, iv);
}
template <AffineForm A>
A radians(const A& x) {
  return x * A::from_interval(Interval(fp::down(interval_constants::kPiLo / 180.0),
                                       fp::up(interval_constants::kPiHi / 180.0)));
}
template <AffineForm A>
A degrees(const A& x) {
  return x * A::from_interval(Interval(fp::down(180.0 / interval_constants::kPiHi),
                                       fp::up(180.0 / interval_constants::kPiLo)));
}

}  // namespace relief
