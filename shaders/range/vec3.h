// Generic 3-vectors over any domain: point, vector, normal and color values of
// the shading language, and the geometric built-ins.
#pragma once

#include "shaders/range/domain.h"

namespace relief {

template <class T>
struct Vec3 {
  T x{}, y{}, z{};

  constexpr Vec3() = default;
  constexpr Vec3(T a, T b, T c) : x(a), y(b), z(c) {}
  constexpr explicit Vec3(T s) : x(s), y(s), z(s) {}
  T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  const T& operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  /// Exact component-wise equality (point domains: constants, tests).
  bool operator==(const Vec3&) const = default;
};

template <class T>
Vec3<T> operator-(const Vec3<T>& a) {
  return {-a.x, -a.y, -a.z};
}
template <class T>
Vec3<T> operator+(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T>
Vec3<T> operator-(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
/// Component-wise product (colors; RSL point*point).
template <class T>
Vec3<T> operator*(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.x * b.x, a.y * b.y, a.z * b.z};
}
template <class T>
Vec3<T> operator/(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.x / b.x, a.y / b.y, a.z / b.z};
}
template <class T>
Vec3<T> operator*(const Vec3<T>& a, const T& s) {
  return {a.x * s, a.y * s, a.z * s};
}
template <class T>
Vec3<T> operator*(const T& s, const Vec3<T>& a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class T>
Vec3<T> operator/(const Vec3<T>& a, const T& s) {
  return {a.x / s, a.y / s, a.z / s};
}
template <class T>
Vec3<T> operator*(const Vec3<T>& a, double s) requires(!std::is_same_v<T, double>) {
  return {T(a.x * s), T(a.y * s), T(a.z * s)};
}
template <class T>
Vec3<T> operator*(double s, const Vec3<T>& a) requires(!std::is_same_v<T, double>) {
  return {T(a.x * s), T(a.y * s), T(a.z * s)};
}

template <class T>
T dot(const Vec3<T>& a, const Vec3<T>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
/// |a|^2 with squares, which the affine domains bound tighter than products.
template <class T>
T length_squared(const Vec3<T>& a) {
  return sqr(a.x) + sqr(a.y) + sqr(a.z);
}
template <class T>
T length(const Vec3<T>& a) {
  return sqrt(length_squared(a));
}
/// a / |a|. A range holding the zero vector gives an unbounded result with
/// kMaybeNaN (0/0 in float).
template <class T>
Vec3<T> normalize(const Vec3<T>& a) {
  T s = inversesqrt(length_squared(a));
  return {a.x * s, a.y * s, a.z * s};
}
template <class T>
T distance(const Vec3<T>& a, const Vec3<T>& b) {
  return length(a - b);
}
/// RenderMan faceforward: N flipped, if need be, to point against I (as seen
/// through Nref). Under ranges an undecided sign merges N and -N and sets
/// kDiscontinuous.
template <class T>
Vec3<T> faceforward(const Vec3<T>& n, const Vec3<T>& i, const Vec3<T>& nref) {
  Interval d = range_of(dot(i, nref));
  if (d.hi < 0.0) return n;
  if (d.lo >= 0.0) return -n;
  Vec3<T> r{hull(n.x, -n.x), hull(n.y, -n.y), hull(n.z, -n.z)};
  RangeFlags f = kDiscontinuous | (d.flags & kMaybeNaN);
  add_flags(r.x, f);
  add_flags(r.y, f);
  add_flags(r.z, f);
  return r;
}
template <class T>
Vec3<T> faceforward(const Vec3<T>& n, const Vec3<T>& i) {
  return faceforward(n, i, n);
}
/// I reflected about N (N of unit length).
template <class T>
Vec3<T> reflect(const Vec3<T>& i, const Vec3<T>& n) {
  T d = dot(i, n);
  return i - n * (d + d);
}

}  // namespace relief
