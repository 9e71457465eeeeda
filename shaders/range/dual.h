// Dual numbers: a value and its exact partial derivatives d/du and d/dv, for
// Du, Dv, calculatenormal and the Newton refinement of hits. Not a range
// type: it evaluates at one point, forward-mode.
#pragma once

#include <cmath>

#include "shaders/range/flags.h"

namespace relief {

template <class T>
struct DualT {
  T v = 0;   ///< value
  T du = 0;  ///< d/du
  T dv = 0;  ///< d/dv

  constexpr DualT() = default;
  constexpr explicit DualT(T x) : v(x) {}
  constexpr DualT(T x, T dx_du, T dx_dv) : v(x), du(dx_du), dv(dx_dv) {}
  /// The parameter u (axis 0) or v (axis 1) at value x.
  static constexpr DualT variable(T x, int axis) {
    return axis == 0 ? DualT(x, 1, 0) : DualT(x, 0, 1);
  }
};

using Dual = DualT<double>;

/// The chain rule: f(x) with f'(x) = d.
template <class T>
constexpr DualT<T> chain(const DualT<T>& x, T f, T d) {
  return DualT<T>(f, d * x.du, d * x.dv);
}

template <class T>
constexpr DualT<T> operator-(const DualT<T>& a) {
  return {-a.v, -a.du, -a.dv};
}
template <class T>
constexpr DualT<T> operator+(const DualT<T>& a, const DualT<T>& b) {
  return {a.v + b.v, a.du + b.du, a.dv + b.dv};
}
template <class T>
constexpr DualT<T> operator-(const DualT<T>& a, const DualT<T>& b) {
  return {a.v - b.v, a.du - b.du, a.dv - b.dv};
}
template <class T>
constexpr DualT<T> operator*(const DualT<T>& a, const DualT<T>& b) {
  return {a.v * b.v, a.du * b.v + a.v * b.du, a.dv * b.v + a.v * b.dv};
}
template <class T>
constexpr DualT<T> operator/(const DualT<T>& a, const DualT<T>& b) {
  T inv = T(1) / b.v;
  T q = a.v * inv;
  return {q, (a.du - q * b.du) * inv, (a.dv - q * b.dv) * inv};
}
template <class T>
constexpr DualT<T> operator+(const DualT<T>& a, T s) {
  return {a.v + s, a.du, a.dv};
}
template <class T>
constexpr DualT<T> operator+(T s, const DualT<T>& a) {
  return a + s;
}
template <class T>
constexpr DualT<T> operator-(const DualT<T>& a, T s) {
  return {a.v - s, a.du, a.dv};
}
template <class T>
constexpr DualT<T> operator-(T s, const DualT<T>& a) {
  return {s - a.v, -a.du, -a.dv};
}
template <class T>
constexpr DualT<T> operator*(const DualT<T>& a, T s) {
  return {a.v * s, a.du * s, a.dv * s};
}
template <class T>
constexpr DualT<T> operator*(T s, const DualT<T>& a) {
  return a * s;
}
template <class T>
constexpr DualT<T> operator/(const DualT<T>& a, T s) {
  return {a.v / s, a.du / s, a.dv / s};
}
template <class T>
constexpr DualT<T> operator/(T s, const DualT<T>& a) {
  return DualT<T>(s) / a;
}
template <class T>
DualT<T>& operator+=(DualT<T>& a, const DualT<T>& b) {
  return a = a + b;
}
template <class T>
DualT<T>& operator-=(DualT<T>& a, const DualT<T>& b) {
  return a = a - b;
}
template <class T>
DualT<T>& operator*=(DualT<T>& a, const DualT<T>& b) {
  return a = a * b;
}
template <class T>
DualT<T>& operator/=(DualT<T>& a, const DualT<T>& b) {
  return a = a / b;
}

template <class T>
DualT<T> sqr(const DualT<T>& x) {
  return x * x;
}
template <class T>
DualT<T> sqrt(const DualT<T>& x) {
  T s = std::sqrt(x.v);
  return chain(x, s, T(0.5) / s);
}
template <class T>
DualT<T> inversesqrt(const DualT<T>& x) {
  T s = T(1) / std::sqrt(x.v);
  return chain(x, s, T(-0.5) * s / x.v);
}
template <class T>
DualT<T> exp(const DualT<T>& x) {
  T e = std::exp(x.v);
  return chain(x, e, e);
}
template <class T>
DualT<T> log(const DualT<T>& x) {
  return chain(x, std::log(x.v), T(1) / x.v);
}
template <class T>
DualT<T> sin(const DualT<T>& x) {
  return chain(x, std::sin(x.v), std::cos(x.v));
}
template <class T>
DualT<T> cos(const DualT<T>& x) {
  return chain(x, std::cos(x.v), -std::sin(x.v));
}
template <class T>
DualT<T> tan(const DualT<T>& x) {
  T t = std::tan(x.v);
  return chain(x, t, T(1) + t * t);
}
template <class T>
DualT<T> asin(const DualT<T>& x) {
  return chain(x, std::asin(x.v), T(1) / std::sqrt(T(1) - x.v * x.v));
}
template <class T>
DualT<T> acos(const DualT<T>& x) {
  return chain(x, std::acos(x.v), T(-1) / std::sqrt(T(1) - x.v * x.v));
}
template <class T>
DualT<T> atan(const DualT<T>& x) {
  return chain(x, std::atan(x.v), T(1) / (T(1) + x.v * x.v));
}
template <class T>
DualT<T> atan2(const DualT<T>& y, const DualT<T>& x) {
  T r2 = x.v * x.v + y.v * y.v;
  T a = std::atan2(y.v, x.v);
  if (r2 == T(0)) return DualT<T>(a);
  return {a, (x.v * y.du - y.v * x.du) / r2, (x.v * y.dv - y.v * x.dv) / r2};
}
template <class T>
DualT<T> pow(const DualT<T>& x, T y) {
  T p = std::pow(x.v, y);
  T d = y == T(0) ? T(0) : y * std::pow(x.v, y - T(1));
  return chain(x, p, d);
}
template <class T>
DualT<T> pow(const DualT<T>& x, const DualT<T>& y) {
  if (y.du == T(0) && y.dv == T(0)) return pow(x, y.v);
  T p = std::pow(x.v, y.v);
  // d(x^y) = y x^(y-1) dx + x^y log(x) dy
  T dx = y.v == T(0) ? T(0) : y.v * std::pow(x.v, y.v - T(1));
  T dy = x.v > T(0) ? p * std::log(x.v) : T(0);
  return {p, dx * x.du + dy * y.du, dx * x.dv + dy * y.dv};
}
template <class T>
DualT<T> abs(const DualT<T>& x) {
  return x.v < T(0) ? -x : x;
}
template <class T>
DualT<T> sign(const DualT<T>& x) {
  return DualT<T>(x.v > T(0) ? T(1) : (x.v < T(0) ? T(-1) : T(0)));
}
template <class T>
DualT<T> floor(const DualT<T>& x) {
  return DualT<T>(std::floor(x.v));
}
template <class T>
DualT<T> ceil(const DualT<T>& x) {
  return DualT<T>(std::ceil(x.v));
}
template <class T>
DualT<T> round(const DualT<T>& x) {
  return DualT<T>(std::round(x.v));
}
template <class T>
DualT<T> min(const DualT<T>& a, const DualT<T>& b) {
  return b.v < a.v ? b : a;
}
template <class T>
DualT<T> max(const DualT<T>& a, const DualT<T>& b) {
  return b.v > a.v ? b : a;
}
/// RenderMan mod: a - b*k with k = floor(a/b); the value from the exact fmod
/// (see scalar.h), the derivatives from a - b*k.
template <class T>
DualT<T> mod(const DualT<T>& a, const DualT<T>& b) {
  T r = std::fmod(a.v, b.v);
  if (r != T(0) && ((r < T(0)) != (b.v < T(0)))) r += b.v;
  T k = std::floor(a.v / b.v);
  return DualT<T>(r, a.du - b.du * k, a.dv - b.dv * k);
}
template <class T>
DualT<T> step(const DualT<T>& edge, const DualT<T>& x) {
  return DualT<T>(x.v < edge.v ? T(0) : T(1));
}
template <class T>
DualT<T> smoothstep(const DualT<T>& e0, const DualT<T>& e1, const DualT<T>& x) {
  if (x.v < e0.v) return DualT<T>(0);
  if (x.v >= e1.v) return DualT<T>(1);
  DualT<T> t = (x - e0) / (e1 - e0);
  return t * t * (T(3) - T(2) * t);
}
template <class T>
DualT<T> clamp(const DualT<T>& x, const DualT<T>& lo, const DualT<T>& hi) {
  return min(max(x, lo), hi);
}
template <class T>
DualT<T> mix(const DualT<T>& a, const DualT<T>& b, const DualT<T>& t) {
  return a * (T(1) - t) + b * t;
}
template <class T>
DualT<T> radians(const DualT<T>& x) {
  return x * T(M_PI / 180.0);
}
template <class T>
DualT<T> degrees(const DualT<T>& x) {
  return x * T(180.0 / M_PI);
}

template <class T>
constexpr RangeFlags flags_of(const DualT<T>& x) {
  return x.v != x.v ? kMaybeNaN : kNoFlags;
}

}  // namespace relief
