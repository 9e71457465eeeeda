// The built-in surface for plain float and double, with RenderMan semantics
// (mod in [0, b), step, smoothstep, ...), so that generic code can call the
// same names in every domain.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>

#include "shaders/range/flags.h"

namespace relief {

template <std::floating_point T>
T sqr(T x) {
  return x * x;
}
template <std::floating_point T>
T sqrt(T x) {
  return std::sqrt(x);
}
template <std::floating_point T>
T inversesqrt(T x) {
  return T(1) / std::sqrt(x);
}
template <std::floating_point T>
T exp(T x) {
  return std::exp(x);
}
template <std::floating_point T>
T log(T x) {
  return std::log(x);
}
template <std::floating_point T>
T pow(T x, T y) {
  return std::pow(x, y);
}
template <std::floating_point T>
T sin(T x) {
  return std::sin(x);
}
template <std::floating_point T>
T cos(T x) {
  return std::cos(x);
}
template <std::floating_point T>
T tan(T x) {
  return std::tan(x);
}
template <std::floating_point T>
T asin(T x) {
  return std::asin(x);
}
template <std::floating_point T>
T acos(T x) {
  return std::acos(x);
}
template <std::floating_point T>
T atan(T x) {
  return std::atan(x);
}
template <std::floating_point T>
T atan2(T y, T x) {
  return std::atan2(y, x);
}
template <std::floating_point T>
T abs(T x) {
  return std::fabs(x);
}
template <std::floating_point T>
T sign(T x) {
  return x > T(0) ? T(1) : (x < T(0) ? T(-1) : T(0));
}
template <std::floating_point T>
T floor(T x) {
  return std::floor(x);
}
template <std::floating_point T>
T ceil(T x) {
  return std::ceil(x);
}
template <std::floating_point T>
T round(T x) {
  return std::round(x);
}
template <std::floating_point T>
T min(T a, T b) {
  return b < a ? b : a;
}
template <std::floating_point T>
T max(T a, T b) {
  return b > a ? b : a;
}
/// RenderMan mod: a - b*floor(a/b), with the sign of b (NaN for b = 0).
/// Computed from the exact fmod, so it stays in [0, b] for any a (the
/// textbook formula returns garbage once a/b passes 2^53).
template <std::floating_point T>
T mod(T a, T b) {
  T r = std::fmod(a, b);
  if (r != T(0) && ((r < T(0)) != (b < T(0)))) r += b;
  return r;
}
template <std::floating_point T>
T step(T edge, T x) {
  return x < edge ? T(0) : T(1);
}
template <std::floating_point T>
T smoothstep(T e0, T e1, T x) {
  if (x < e0) return T(0);
  if (x >= e1) return T(1);
  T t = (x - e0) / (e1 - e0);
  return t * t * (T(3) - T(2) * t);
}
template <std::floating_point T>
T clamp(T x, T lo, T hi) {
  return min(max(x, lo), hi);
}
template <std::floating_point T>
T mix(T a, T b, T t) {
  return a * (T(1) - t) + b * t;
}
template <std::floating_point T>
T radians(T x) {
  return x * T(M_PI / 180.0);
}
template <std::floating_point T>
T degrees(T x) {
  return x * T(180.0 / M_PI);
}
template <std::floating_point T>
constexpr RangeFlags flags_of(T x) {
  return x != x ? kMaybeNaN : kNoFlags;
}

}  // namespace relief
