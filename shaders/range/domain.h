// The five number domains behind one surface, and the few traits generic code
// needs to treat them alike: the range of a value, the hull of two values,
// and flags.
//   double / float   plain evaluation (shading)
//   Dual             value and d/du, d/dv (derivatives, Newton refinement)
//   Interval         [lo, hi]
//   Affine           sparse affine forms, K = 16 symbols
//   ReducedAffine    x0 + xu e_u + xv e_v + err (the default for bounding)
#pragma once

#include <concepts>
#include <type_traits>

#include "shaders/range/affine.h"
#include "shaders/range/affine_ops.h"
#include "shaders/range/dual.h"
#include "shaders/range/interval.h"
#include "shaders/range/reduced_affine.h"
#include "shaders/range/scalar.h"

namespace relief {

/// True for the domains whose values stand for a set of reals.
template <class T>
inline constexpr bool is_range_domain_v = std::is_same_v<T, Interval> || is_affine_form<T>::value;

/// The range of a value as an Interval (a point for float and Dual).
template <std::floating_point T>
Interval range_of(T x) {
  return Interval(static_cast<double>(x));
}
template <class T>
Interval range_of(const DualT<T>& x) {
  return Interval(static_cast<double>(x.v));
}
inline Interval range_of(const Interval& x) { return x; }
inline Interval range_of(const ReducedAffine& x) { return x.range(); }
template <int K>
Interval range_of(const AffineK<K>& x) {
  return x.range();
}

/// The surface parameter `axis` (0 = u, 1 = v) over [lo, hi] in domain T: an
/// interval, an affine input symbol, a Dual variable at lo, or the point lo.
template <class T>
T parameter(double lo, double hi, int axis) {
  if constexpr (std::is_same_v<T, Interval>) {
    return Interval(lo, hi);
  } else if constexpr (std::is_same_v<T, ReducedAffine>) {
    return ReducedAffine::variable(lo, hi, axis);
  } else if constexpr (is_affine_form<T>::value) {
    return T::variable(lo, hi, axis == 0 ? kSymbolU : kSymbolV);
  } else if constexpr (std::is_floating_point_v<T>) {
    return T(lo);
  } else {
    return T::variable(lo, axis);
  }
}

/// Hull of two values, for merging the two sides of an undecided condition.
/// Point domains never merge: they decide every condition.
inline Interval hull(const Interval& a, const Interval& b) { return Interval::hull(a, b); }
template <std::floating_point T>
T hull(T a, T) {
  return a;
}
template <class T>
DualT<T> hull(const DualT<T>& a, const DualT<T>&) {
  return a;
}

/// Adds flags to a value (no-op for the point domains).
inline void add_flags(Interval& x, RangeFlags f) { x.flags |= f; }
inline void add_flags(ReducedAffine& x, RangeFlags f) { x.flags |= f; }
template <int K>
void add_flags(AffineK<K>& x, RangeFlags f) {
  x.flags |= f;
}
template <std::floating_point T>
void add_flags(T&, RangeFlags) {}
template <class T>
void add_flags(DualT<T>&, RangeFlags) {}

}  // namespace relief
