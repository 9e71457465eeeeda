// One computing instruction in any domain: the single place that maps
// opcodes to the range-arithmetic built-ins, shared by constant folding and
// by the evaluator.
#pragma once

#include "shaders/range/range.h"
#include "shaders/tape/opcode.h"

namespace relief::tape {

/// Three-valued truth of a condition (nonzero is true).
enum class Truth : std::uint8_t { kFalse, kTrue, kUndecided };

template <class T>
Truth truth(const T& x) {
  if constexpr (std::is_floating_point_v<T>) {
    return x != T(0) ? Truth::kTrue : Truth::kFalse;
  } else if constexpr (is_range_domain_v<T>) {
    Interval r = range_of(x);
    if (r.lo > 0.0 || r.hi < 0.0) return Truth::kTrue;
    if (r.lo == 0.0 && r.hi == 0.0) return Truth::kFalse;
    return Truth::kUndecided;
  } else {
    return x.v != 0 ? Truth::kTrue : Truth::kFalse;
  }
}

/// A boolean of the domain: 0, 1, or (undecided) [0, 1] with kDiscontinuous.
template <class T>
T boolean(Truth t, RangeFlags f) {
  T r;
  if (t == Truth::kUndecided) {
    if constexpr (is_range_domain_v<T>) {
      r = T::from_interval(Interval(0.0, 1.0, kDiscontinuous));
    } else {
      r = T(0.0);
    }
  } else {
    r = T(t == Truth::kTrue ? 1.0 : 0.0);
  }
  add_flags(r, f);
  return r;
}

/// The sign of a - b decided: -1 (a < b), +1 (a > b), 0 (a == b), or 2
/// (undecided). Under the affine domains the difference keeps correlations.
template <class T>
int compare(const T& a, const T& b) {
  if constexpr (std::is_floating_point_v<T>) {
    return a < b ? -1 : (a > b ? 1 : (a == b ? 0 : 2));
  } else if constexpr (is_range_domain_v<T>) {
    Interval d = range_of(a - b);
    if (d.hi < 0.0) return -1;
    if (d.lo > 0.0) return 1;
    if (d.lo == 0.0 && d.hi == 0.0) return 0;
    return 2;
  } else {
    return a.v < b.v ? -1 : (a.v > b.v ? 1 : (a.v == b.v ? 0 : 2));
  }
}

template <class T>
RangeFlags flags2(const T& a, const T& b) {
  return (flags_of(a) | flags_of(b)) & (kDiscontinuous | kMaybeNaN);
}

template <class T>
T merge(const T& a, const T& b) {
  T r = hull(a, b);
  add_flags(r, kDiscontinuous);
  return r;
}

/// Derivatives: exact in Dual, unknown (unbounded) under ranges, 0 in float.
template <class T>
T derivative(const T& x, int axis) {
  if constexpr (std::is_floating_point_v<T>) {
    return T(0);
  } else if constexpr (is_range_domain_v<T>) {
    T r = T::from_interval(Interval::entire());
    add_flags(r, flags_of(x));
    return r;
  } else {
    return T(axis == 0 ? x.du : x.dv);
  }
}

template <class T>
[[gnu::always_inline]] inline T compute(Op op, const T& a, const T& b, const T& c,
                                        const double* periods) {
  switch (op) {
    case Op::kCopy:
      return a;
    case Op::kNeg:
      return -a;
    case Op::kAdd:
      return a + b;
    case Op::kSub:
      return a - b;
    case Op::kMul:
      return a * b;
    case Op::kDiv:
      return a / b;
    case Op::kSqr:
      return sqr(a);
    case Op::kSqrt:
      return sqrt(a);
    case Op::kInverseSqrt:
      return inversesqrt(a);
    case Op::kExp:
      return exp(a);
    case Op::kLog:
      return log(a);
    case Op::kPow:
      return pow(a, b);
    case Op::kSin:
      return sin(a);
    case Op::kCos:
      return cos(a);
    case Op::kTan:
      return tan(a);
    case Op::kAsin:
      return asin(a);
    case Op::kAcos:
      return acos(a);
    case Op::kAtan:
      return atan(a);
    case Op::kAtan2:
      return atan2(a, b);
    case Op::kAbs:
      return abs(a);
    case Op::kSign:
      return sign(a);
    case Op::kFloor:
      return floor(a);
    case Op::kCeil:
      return ceil(a);
    case Op::kRound:
      return round(a);
    case Op::kMod:
      return mod(a, b);
    case Op::kMin:
      return min(a, b);
    case Op::kMax:
      return max(a, b);
    case Op::kStep:
      return step(a, b);
    case Op::kSmoothstep:
      return smoothstep(a, b, c);
    case Op::kClamp:
      return clamp(a, b, c);
    case Op::kMix:
      return mix(a, b, c);
    case Op::kRadians:
      return radians(a);
    case Op::kDegrees:
      return degrees(a);
    case Op::kNoise1:
      return noise(a);
    case Op::kNoise2:
      return noise(a, b);
    case Op::kNoise3:
      return noise(a, b, c);
    case Op::kSnoise1:
      return snoise(a);
    case Op::kSnoise2:
      return snoise(a, b);
    case Op::kSnoise3:
      return snoise(a, b, c);
    case Op::kPnoise1:
      return pnoise(a, periods[0]);
    case Op::kPnoise2:
      return pnoise(a, b, periods[0], periods[1]);
    case Op::kPnoise3:
      return pnoise(a, b, c, periods[0], periods[1], periods[2]);
    case Op::kCellnoise1:
      return cellnoise(a);
    case Op::kCellnoise2:
      return cellnoise(a, b);
    case Op::kCellnoise3:
      return cellnoise(a, b, c);
    case Op::kLt: {
      int s = compare(a, b);
      return boolean<T>(s == 2 ? Truth::kUndecided : (s < 0 ? Truth::kTrue : Truth::kFalse),
                        flags2(a, b));
    }
    case Op::kLe: {
      int s = compare(a, b);
      return boolean<T>(s == 2 ? Truth::kUndecided : (s <= 0 ? Truth::kTrue : Truth::kFalse),
                        flags2(a, b));
    }
    case Op::kEq: {
      int s = compare(a, b);
      return boolean<T>(s == 2 ? Truth::kUndecided : (s == 0 ? Truth::kTrue : Truth::kFalse),
                        flags2(a, b));
    }
    case Op::kNe: {
      int s = compare(a, b);
      return boolean<T>(s == 2 ? Truth::kUndecided : (s != 0 ? Truth::kTrue : Truth::kFalse),
                        flags2(a, b));
    }
    case Op::kAnd: {
      Truth x = truth(a), y = truth(b);
      Truth t = (x == Truth::kFalse || y == Truth::kFalse)
                    ? Truth::kFalse
                    : (x == Truth::kTrue && y == Truth::kTrue ? Truth::kTrue : Truth::kUndecided);
      return boolean<T>(t, flags2(a, b));
    }
    case Op::kOr: {
      Truth x = truth(a), y = truth(b);
      Truth t =
          (x == Truth::kTrue || y == Truth::kTrue)
              ? Truth::kTrue
              : (x == Truth::kFalse && y == Truth::kFalse ? Truth::kFalse : Truth::kUndecided);
      return boolean<T>(t, flags2(a, b));
    }
    case Op::kNot: {
      Truth x = truth(a);
      return boolean<T>(
          x == Truth::kUndecided ? x : (x == Truth::kTrue ? Truth::kFalse : Truth::kTrue),
          flags2(a, a));
    }
    case Op::kSelect: {
      Truth t = truth(a);
      if (t == Truth::kTrue) return b;
      if (t == Truth::kFalse) return c;
      return merge(b, c);
    }
    case Op::kDu:
      return derivative(a, 0);
    case Op::kDv:
      return derivative(a, 1);
    default:
      break;
  }
  return a;
}

}  // namespace relief::tape
