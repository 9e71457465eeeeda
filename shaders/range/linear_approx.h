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
  double delta = 0.0;  ///< >= 0
  bool use_line = false;
  Interval range;  ///< enclosure of f over X, with the flags f adds
};

LinearApprox approximate(UnaryFn fn, const Interval& x);
/// x^y for a constant exponent y.
LinearApprox approximate_pow(const Interval& x, double y);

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
