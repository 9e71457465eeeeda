// Shared by the range tests: the operations under test, applied generically in
// any domain and exactly in long double, with the points where each is
// hardest to bound (extrema, jumps, poles, domain edges).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "shaders/range/range.h"

namespace relief::testing {

using LD = long double;

enum class Op : int {
  // unary
  kNeg,
  kSqr,
  kSqrt,
  kInverseSqrt,
  kExp,
  kLog,
  kSin,
  kCos,
  kTan,
  kAsin,
  kAcos,
  kAtan,
  kAbs,
  kSign,
  kFloor,
  kCeil,
  kRound,
  kRadians,
  kDegrees,
  kRecip,
  kPow2,
  kPow3,
  kPowM1,
  kPowM2,
  kPowHalf,
  kPow17,
  kPowMHalf,
  kStepConst,
  kSmoothConst,
  kAddConst,
  kMulConst,
  kDivConst,
  kNoise1,
  kSnoise1,
  kCellnoise1,
  kLastUnary,
  // binary
  kAdd,
  kSub,
  kMul,
  kDiv,
  kMin,
  kMax,
  kMod,
  kAtan2,
  kPow,
  kStep,
  kMix,
  kClamp,
  kNoise2,
  kSnoise2,
  kPnoise2,
  kCellnoise2,
  kSnoise3,
  kDot,
  kLength,
  kDistance,
  kNormalizeX,
  kCrossZ,
  kReflectX,
  kFaceforwardX,
  kLast
};

inline const char* op_name(Op op) {
  static const char* names[] = {"neg",
                                "sqr",
                                "sqrt",
                                "inversesqrt",
                                "exp",
                                "log",
                                "sin",
                                "cos",
                                "tan",
                                "asin",
                                "acos",
                                "atan",
                                "abs",
                                "sign",
                                "floor",
                                "ceil",
                                "round",
                                "radians",
                                "degrees",
                                "recip",
                                "pow2",
                                "pow3",
                                "pow-1",
                                "pow-2",
                                "pow0.5",
                                "pow1.7",
                                "pow-0.5",
                                "step(0.3,x)",
                                "smoothstep(-0.5,0.7,x)",
                                "x+0.1",
                                "x*-3.7",
                                "x/0.3",
                                "noise1",
                                "snoise1",
                                "cellnoise1",
                                "-",
                                "add",
                                "sub",
                                "mul",
                                "div",
                                "min",
                                "max",
                                "mod",
                                "atan2",
                                "pow",
                                "step",
                                "mix",
                                "clamp",
                                "noise2",
                                "snoise2",
                                "pnoise2",
                                "cellnoise2",
                                "snoise3",
                                "dot",
                                "length",
                                "distance",
                                "normalize.x",
                                "cross.z",
                                "reflect.x",
                                "faceforward.x"};
  return names[static_cast<int>(op)];
}
inline bool is_unary(Op op) { return op < Op::kLastUnary; }

/// The operation in any domain.
template <class T>
T apply_op(Op op, const T& x, const T& y) {
  switch (op) {
    case Op::kNeg:
      return -x;
    case Op::kSqr:
      return sqr(x);
    case Op::kSqrt:
      return sqrt(x);
    case Op::kInverseSqrt:
      return inversesqrt(x);
    case Op::kExp:
      return exp(x);
    case Op::kLog:
      return log(x);
    case Op::kSin:
      return sin(x);
    case Op::kCos:
      return cos(x);
    case Op::kTan:
      return tan(x);
    case Op::kAsin:
      return asin(x);
    case Op::kAcos:
      return acos(x);
    case Op::kAtan:
      return atan(x);
    case Op::kAbs:
      return abs(x);
    case Op::kSign:
      return sign(x);
    case Op::kFloor:
      return floor(x);
    case Op::kCeil:
      return ceil(x);
    case Op::kRound:
      return round(x);
    case Op::kRadians:
      return radians(x);
    case Op::kDegrees:
      return degrees(x);
    case Op::kRecip:
      return 1.0 / x;
    case Op::kPow2:
      return pow(x, T(2.0));
    case Op::kPow3:
      return pow(x, T(3.0));
    case Op::kPowM1:
      return pow(x, T(-1.0));
    case Op::kPowM2:
      return pow(x, T(-2.0));
    case Op::kPowHalf:
      return pow(x, T(0.5));
    case Op::kPow17:
      return pow(x, T(1.7));
    case Op::kPowMHalf:
      return pow(x, T(-0.5));
    case Op::kStepConst:
      return step(T(0.3), x);
    case Op::kSmoothConst:
      return smoothstep(T(-0.5), T(0.7), x);
    case Op::kAddConst:
      return x + 0.1;
    case Op::kMulConst:
      return x * -3.7;
    case Op::kDivConst:
      return x / 0.3;
    case Op::kNoise1:
      return noise(x);
    case Op::kSnoise1:
      return snoise(x);
    case Op::kCellnoise1:
      return cellnoise(x);
    case Op::kAdd:
      return x + y;
    case Op::kSub:
      return x - y;
    case Op::kMul:
      return x * y;
    case Op::kDiv:
      return x / y;
    case Op::kMin:
      return min(x, y);
    case Op::kMax:
      return max(x, y);
    case Op::kMod:
      return mod(x, y);
    case Op::kAtan2:
      return atan2(x, y);
    case Op::kPow:
      return pow(x, y);
    case Op::kStep:
      return step(x, y);
    case Op::kMix:
      return mix(x, y, T(0.3));
    case Op::kClamp:
      return clamp(x, T(-0.5), y);
    case Op::kNoise2:
      return noise(x, y);
    case Op::kSnoise2:
      return snoise(x, y);
    case Op::kPnoise2:
      return pnoise(x, y, 3.0, 2.0);
    case Op::kCellnoise2:
      return cellnoise(x, y);
    case Op::kSnoise3:
      return snoise(x, y, x - y);
    case Op::kDot:
      return dot(Vec3<T>(x, y, T(0.5)), Vec3<T>(y, T(-1.0), x));
    case Op::kLength:
      return length(Vec3<T>(x, y, x * y));
    case Op::kDistance:
      return distance(Vec3<T>(x, y, T(1.0)), Vec3<T>(y, T(0.2), x));
    case Op::kNormalizeX:
      return normalize(Vec3<T>(x, y, T(0.3))).x;
    case Op::kCrossZ:
      return cross(Vec3<T>(x, y, T(1.0)), Vec3<T>(y, T(2.0), x)).z;
    case Op::kReflectX:
      return reflect(Vec3<T>(x, y, T(-1.0)), Vec3<T>(T(0.6), T(0.0), T(0.8))).x;
    case Op::kFaceforwardX:
      return faceforward(Vec3<T>(x, T(1.0), y), Vec3<T>(y, T(-1.0), x)).x;
    default:
      break;
  }
  return x;
}

inline LD ld_sign(LD v) { return v > 0 ? 1 : (v < 0 ? -1 : 0); }
/// RenderMan mod exactly: fmod is exact; a - b*floor(a/b) loses everything
/// once a/b passes 2^64.
inline LD ld_mod(LD a, LD b) {
  LD r = std::fmod(a, b);
  if (r != 0 && ((r < 0) != (b < 0))) r += b;
  return r;
}
inline LD ld_smooth(LD e0, LD e1, LD x) {
  if (x < e0) return 0;
  if (x >= e1) return 1;
  LD t = (x - e0) / (e1 - e0);
  return t * t * (3 - 2 * t);
}
inline LD ld_pow(LD x, LD y) { return std::pow(x, y); }
inline LD ld_len(LD a, LD b, LD c) { return std::sqrt(a * a + b * b + c * c); }

/// The exact result (to long double precision) at one point. Constants are
/// the doubles the domains see (LD(0.1), not 0.1L). Noise is
/// evaluated by the double core (its own error bound is part of the range
/// bound's contract; the noise tests check the core itself).
inline LD exact_op(Op op, LD x, LD y) {
  const LD pi = 3.141592653589793238462643383279502884L;
  switch (op) {
    case Op::kNeg:
      return -x;
    case Op::kSqr:
      return x * x;
    case Op::kSqrt:
      return std::sqrt(x);
    case Op::kInverseSqrt:
      return 1 / std::sqrt(x);
    case Op::kExp:
      return std::exp(x);
    case Op::kLog:
      return std::log(x);
    case Op::kSin:
      return std::sin(x);
    case Op::kCos:
      return std::cos(x);
    case Op::kTan:
      return std::tan(x);
    case Op::kAsin:
      return std::asin(x);
    case Op::kAcos:
      return std::acos(x);
    case Op::kAtan:
      return std::atan(x);
    case Op::kAbs:
      return std::fabs(x);
    case Op::kSign:
      return ld_sign(x);
    case Op::kFloor:
      return std::floor(x);
    case Op::kCeil:
      return std::ceil(x);
    case Op::kRound:
      return std::round(x);
    case Op::kRadians:
      return x * pi / 180;
    case Op::kDegrees:
      return x * 180 / pi;
    case Op::kRecip:
      return 1 / x;
    case Op::kPow2:
      return x * x;
    case Op::kPow3:
      return x * x * x;
    case Op::kPowM1:
      return 1 / x;
    case Op::kPowM2:
      return 1 / (x * x);
    case Op::kPowHalf:
      return std::pow(x, 0.5L);
    case Op::kPow17:
      return std::pow(x, LD(1.7));
    case Op::kPowMHalf:
      return std::pow(x, -0.5L);
    case Op::kStepConst:
      return x < LD(0.3) ? 0 : 1;
    case Op::kSmoothConst:
      return ld_smooth(-0.5L, LD(0.7), x);
    case Op::kAddConst:
      return x + LD(0.1);
    case Op::kMulConst:
      return x * -LD(3.7);
    case Op::kDivConst:
      return x / LD(0.3);
    case Op::kNoise1:
      return 0.5L + 0.5L * perlin::snoise1(double(x), nullptr);
    case Op::kSnoise1:
      return perlin::snoise1(double(x), nullptr);
    case Op::kCellnoise1:
      return perlin::cellnoise1(double(x));
    case Op::kAdd:
      return x + y;
    case Op::kSub:
      return x - y;
    case Op::kMul:
      return x * y;
    case Op::kDiv:
      return x / y;
    case Op::kMin:
      return std::min(x, y);
    case Op::kMax:
      return std::max(x, y);
    case Op::kMod:
      return ld_mod(x, y);
    case Op::kAtan2:
      return std::atan2(x, y);
    case Op::kPow:
      return ld_pow(x, y);
    case Op::kStep:
      return y < x ? 0 : 1;
    case Op::kMix:
      return x * (1 - LD(0.3)) + y * LD(0.3);
    case Op::kClamp:
      return std::min(std::max(x, -0.5L), y);
    case Op::kNoise2:
      return 0.5L + 0.5L * perlin::snoise2(double(x), double(y), nullptr);
    case Op::kSnoise2:
      return perlin::snoise2(double(x), double(y), nullptr);
    case Op::kPnoise2:
      return 0.5L + 0.5L * perlin::psnoise2(double(x), double(y), 3.0, 2.0, nullptr);
    case Op::kCellnoise2:
      return perlin::cellnoise2(double(x), double(y));
    case Op::kSnoise3:
      return perlin::snoise3(double(x), double(y), double(x - y), nullptr);
    case Op::kDot:
      return x * y - y + 0.5L * x;
    case Op::kLength:
      return ld_len(x, y, x * y);
    case Op::kDistance:
      return ld_len(x - y, y - LD(0.2), 1 - x);
    case Op::kNormalizeX:
      return x / ld_len(x, y, LD(0.3));
    case Op::kCrossZ:
      return x * 2 - y * y;
    case Op::kReflectX: {
      LD d = x * LD(0.6) + (-1) * LD(0.8);
      return x - LD(0.6) * 2 * d;
    }
    case Op::kFaceforwardX: {
      LD d = y * x + (-1) * 1 + x * y;  // dot(I, N)
      return d < 0 ? x : -x;
    }
    default:
      break;
  }
  return x;
}

/// Values of the operand x where the operation is hardest to bound.
inline std::vector<LD> critical_points(Op op) {
  const LD pi = 3.141592653589793238462643383279502884L;
  std::vector<LD> c = {0.0L};
  auto add_multiples = [&](LD off, LD per) {
    for (int k = -6; k <= 6; ++k) c.push_back(off + per * k);
  };
  switch (op) {
    case Op::kSin:
      add_multiples(pi / 2, pi);
      break;
    case Op::kCos:
      add_multiples(0, pi);
      break;
    case Op::kTan:
      add_multiples(pi / 2, pi);
      break;
    case Op::kAsin:
    case Op::kAcos:
      c.insert(c.end(), {-1.0L, 1.0L});
      break;
    case Op::kFloor:
    case Op::kCeil:
    case Op::kCellnoise1:
    case Op::kNoise1:
    case Op::kSnoise1:
      add_multiples(0, 1);
      break;
    case Op::kRound:
      add_multiples(0.5L, 1);
      break;
    case Op::kStepConst:
      c.push_back(0.3L);
      break;
    case Op::kSmoothConst:
      c.insert(c.end(), {-0.5L, 0.7L, 0.1L});
      break;
    default:
      c.insert(c.end(), {1.0L, -1.0L});
      break;
  }
  return c;
}

}  // namespace relief::testing
