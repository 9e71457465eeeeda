// Base surfaces with RenderMan parameterization, generic over the value type
// (float, Dual and the range domains): P(u,v), the geometric normal N and
// the tangents dPdu, dPdv over (u,v) in [0,1]^2. The intersector and the
// `relief shader eval|bounds` tools evaluate shapes through these.
#pragma once

#include <array>
#include <cmath>
#include <string>

#include "shaders/range/range.h"

namespace relief::geo {

struct ShapeParams {
  enum class Type { kPatch, kSphere, kDisk, kCylinder };
  Type type = Type::kPatch;
  /// patch corners in the order (0,0) (1,0) (0,1) (1,1)
  std::array<std::array<double, 3>, 4> corners{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}};
  double radius = 1.0;
  double zmin = -1.0, zmax = 1.0;  ///< sphere and cylinder
  double height = 0.0;             ///< disk
  double thetamax = 360.0;         ///< degrees
};

template <class T>
struct SurfacePoint {
  Vec3<T> P, N, dPdu, dPdv;
};

template <class T>
Vec3<T> vconst(const std::array<double, 3>& a) {
  return Vec3<T>(T(a[0]), T(a[1]), T(a[2]));
}

/// The base surface at (u, v); N is normalize(dPdu x dPdv), except on the
/// quadrics where RenderMan's outward normal is taken from the geometry.
template <class T>
SurfacePoint<T> evaluate(const ShapeParams& s, const T& u, const T& v) {
  SurfacePoint<T> sp;
  const double tmax = s.thetamax * M_PI / 180.0;
  switch (s.type) {
    case ShapeParams::Type::kPatch: {
      Vec3<T> p00 = vconst<T>(s.corners[0]), p10 = vconst<T>(s.corners[1]),
              p01 = vconst<T>(s.corners[2]), p11 = vconst<T>(s.corners[3]);
      T one_u = T(1.0) - u, one_v = T(1.0) - v;
      sp.P = (p00 * one_u + p10 * u) * one_v + (p01 * one_u + p11 * u) * v;
      sp.dPdu = (p10 - p00) * one_v + (p11 - p01) * v;
      sp.dPdv = (p01 - p00) * one_u + (p11 - p10) * u;
      sp.N = normalize(cross(sp.dPdu, sp.dPdv));
      break;
    }
    case ShapeParams::Type::kSphere: {
      double r = s.radius;
      double pmin = s.zmin > -r ? std::asin(std::clamp(s.zmin / r, -1.0, 1.0)) : -M_PI / 2;
      double pmax = s.zmax < r ? std::asin(std::clamp(s.zmax / r, -1.0, 1.0)) : M_PI / 2;
      T theta = u * tmax;
      T phi = T(pmin) + v * (pmax - pmin);
      T ct = cos(theta), st = sin(theta), cp = cos(phi), sphi = sin(phi);
      sp.P = Vec3<T>(ct * cp * r, st * cp * r, sphi * r);
      sp.N = Vec3<T>(ct * cp, st * cp, sphi);
      sp.dPdu = Vec3<T>(-(st * cp) * (r * tmax), ct * cp * (r * tmax), T(0.0));
      sp.dPdv = Vec3<T>(-(ct * sphi) * (r * (pmax - pmin)), -(st * sphi) * (r * (pmax - pmin)),
                        cp * (r * (pmax - pmin)));
      break;
    }
    case ShapeParams::Type::kDisk: {
      double r = s.radius;
      T theta = u * tmax;
      T ct = cos(theta), st = sin(theta);
      T rr = (T(1.0) - v) * r;
      sp.P = Vec3<T>(ct * rr, st * rr, T(s.height));
      sp.N = Vec3<T>(T(0.0), T(0.0), T(1.0));
      sp.dPdu = Vec3<T>(-(st * rr) * tmax, ct * rr * tmax, T(0.0));
      sp.dPdv = Vec3<T>(ct * -r, st * -r, T(0.0));
      break;
    }
    case ShapeParams::Type::kCylinder: {
      double r = s.radius;
      T theta = u * tmax;
      T ct = cos(theta), st = sin(theta);
      sp.P = Vec3<T>(ct * r, st * r, T(s.zmin) + v * (s.zmax - s.zmin));
      sp.N = Vec3<T>(ct, st, T(0.0));
      sp.dPdu = Vec3<T>(-(st * r) * tmax, ct * r * tmax, T(0.0));
      sp.dPdv = Vec3<T>(T(0.0), T(0.0), T(s.zmax - s.zmin));
      break;
    }
  }
  return sp;
}

/// "patch", "sphere", "disk" or "cylinder"; false for anything else.
inline bool parse_shape_type(const std::string& name, ShapeParams::Type& t) {
  if (name == "patch")
    t = ShapeParams::Type::kPatch;
  else if (name == "sphere")
    t = ShapeParams::Type::kSphere;
  else if (name == "disk")
    t = ShapeParams::Type::kDisk;
  else if (name == "cylinder")
    t = ShapeParams::Type::kCylinder;
  else
    return false;
  return true;
}

}  // namespace relief::geo

namespace relief::geo {

/// Binds a displacement shader's globals for one surface point (or cell):
/// P, N, Ng, dPdu, dPdv, u, v, s = u, t = v, du, dv, E (the eye) and
/// I = P - E. `set(name, value)` is the evaluator's set_input.
template <class T, class Set>
void bind_globals(Set&& set, const SurfacePoint<T>& sp, const T& u, const T& v, double du,
                  double dv, const std::array<double, 3>& eye) {
  const char* axes[] = {".x", ".y", ".z"};
  for (int c = 0; c < 3; ++c) {
    std::string a = axes[c];
    set("P" + a, sp.P[c]);
    set("N" + a, sp.N[c]);
    set("Ng" + a, sp.N[c]);
    set("dPdu" + a, sp.dPdu[c]);
    set("dPdv" + a, sp.dPdv[c]);
    set("E" + a, T(eye[c]));
    set("I" + a, sp.P[c] - T(eye[c]));
  }
  set("u", u);
  set("v", v);
  set("s", u);
  set("t", v);
  set("du", T(du));
  set("dv", T(dv));
}

}  // namespace relief::geo
