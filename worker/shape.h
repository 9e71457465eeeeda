// Base surfaces with RenderMan parameterization, generic over the value type
// (float, Dual and the range domains): P(u,v), the geometric normal N and
// the tangents dPdu, dPdv over (u,v) in [0,1]^2. The intersector and the
// `relief shader eval|bounds` tools evaluate shapes through these.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "shaders/range/range.h"
#include "shaders/tape/eval.h"

namespace relief::geo {

struct ShapeParams {
  enum class Type { kPatch, kSphere, kDisk, kCylinder, kTriangle };
  Type type = Type::kPatch;
  /// patch corners in the order (0,0) (1,0) (0,1) (1,1). A triangle A B C
  /// (one of a mesh's, worker/mesh.h) keeps A, B, A, C here: the unit square
  /// folded onto it, P(u, v) = (1 - u) A + u (1 - v) B + u v C, the edge
  /// u = 0 collapsed to A. Its barycentric coordinates (of B and C) are
  /// u (1 - v) and u v.
  std::array<Vec3<double>, 4> corners{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}};
  /// triangle: the corners' unit shading normals (A, B, C), their texture
  /// coordinates (s, t) and the unit face normal (Ng; zero for a triangle
  /// of zero area).
  std::array<Vec3<double>, 3> normals{};
  std::array<std::array<double, 2>, 3> st{};
  Vec3<double> face_normal{};
  double radius = 1.0;
  double zmin = -1.0, zmax = 1.0;  ///< sphere and cylinder
  double height = 0.0;             ///< disk
  double thetamax = 360.0;         ///< degrees
};

template <class T>
struct SurfacePoint {
  Vec3<T> P, N, dPdu, dPdv;
  /// A mesh triangle's own globals (mesh = true): the shader's u and v are
  /// its barycentric coordinates bu, bv (of B and C), s and t interpolated
  /// from the corners, Ng the face normal. Other shapes bind u, v, s = u,
  /// t = v and Ng = N.
  bool mesh = false;
  T bu, bv, s, t;
  Vec3<T> Ng;
  /// ds/du, ds/dv, dt/du, dt/dv along the shader's u and v (the lowering's
  /// derivatives of s and t read them): constant on every shape, the
  /// identity where s = u and t = v, a triangle's texture-coordinate
  /// differences on a mesh.
  std::array<double, 4> st_derivatives{1.0, 0.0, 0.0, 1.0};
};

template <class T>
Vec3<T> vconst(const Vec3<double>& a) {
  return Vec3<T>(T(a.x), T(a.y), T(a.z));
}

/// Which parts of the base surface a caller reads: the others are not
/// computed (a range evaluation of dPdu and dPdv costs as much as P's).
struct SurfaceNeeds {
  bool P = true, N = true, dPdu = true, dPdv = true;
};

/// On a triangle's folded square dP/dv is u (C - B): zero on the edge u = 0,
/// which is the corner A. A normal from the parameter derivatives (a
/// shader's calculatenormal) is taken at u >= this instead.
inline constexpr double kFoldCornerU = 1e-7;

/// A mesh triangle (ShapeParams::Type::kTriangle) at (u, v) of its folded
/// square: P = A + (B - A) u + (C - B) u v; N the corners' normals
/// interpolated the same way, normalized (the direction a shader displaces
/// along: on an edge it depends on the edge's two corners alone, so the two
/// triangles that share the edge displace it alike); dPdu = B - A and dPdv =
/// C - A, the derivatives along the barycentric coordinates, as for
/// RenderMan's polygons; s, t interpolated; Ng the face normal.
template <class T>
void evaluate_triangle(const ShapeParams& s, const T& u, const T& v, const SurfaceNeeds& needs,
                       SurfacePoint<T>& sp) {
  const Vec3<double>& a = s.corners[0];
  const Vec3<double>& b = s.corners[1];
  const Vec3<double>& c = s.corners[3];
  T uv = u * v;
  if (needs.P) sp.P = vconst<T>(a) + vconst<T>(b - a) * u + vconst<T>(c - b) * uv;
  if (needs.N) {
    const auto& n = s.normals;
    sp.N = normalize(vconst<T>(n[0]) + vconst<T>(n[1] - n[0]) * u + vconst<T>(n[2] - n[1]) * uv);
  }
  if (needs.dPdu) sp.dPdu = vconst<T>(b - a);
  if (needs.dPdv) sp.dPdv = vconst<T>(c - a);
  sp.mesh = true;
  sp.bu = u - uv;
  sp.bv = uv;
  const auto& st = s.st;
  sp.s = u * (st[1][0] - st[0][0]) + uv * (st[2][0] - st[1][0]) + st[0][0];
  sp.t = u * (st[1][1] - st[0][1]) + uv * (st[2][1] - st[1][1]) + st[0][1];
  sp.Ng = vconst<T>(s.face_normal);
  // s = st0 + (st1 - st0) bu + (st2 - st0) bv.
  sp.st_derivatives = {st[1][0] - st[0][0], st[2][0] - st[0][0], st[1][1] - st[0][1],
                       st[2][1] - st[0][1]};
}

/// The base surface at (u, v); N is normalize(dPdu x dPdv), except on the
/// quadrics where RenderMan's outward normal is taken from the geometry.
/// What `needs` leaves out stays zero.
template <class T>
SurfacePoint<T> evaluate(const ShapeParams& s, const T& u, const T& v, SurfaceNeeds needs = {}) {
  SurfacePoint<T> sp;
  const double tmax = s.thetamax * M_PI / 180.0;
  switch (s.type) {
    case ShapeParams::Type::kPatch: {
      Vec3<T> p00 = vconst<T>(s.corners[0]), p10 = vconst<T>(s.corners[1]),
              p01 = vconst<T>(s.corners[2]), p11 = vconst<T>(s.corners[3]);
      T one_u = T(1.0) - u, one_v = T(1.0) - v;
      if (needs.P) sp.P = (p00 * one_u + p10 * u) * one_v + (p01 * one_u + p11 * u) * v;
      if (needs.dPdu || needs.N) sp.dPdu = (p10 - p00) * one_v + (p11 - p01) * v;
      if (needs.dPdv || needs.N) sp.dPdv = (p01 - p00) * one_u + (p11 - p10) * u;
      if (needs.N) sp.N = normalize(cross(sp.dPdu, sp.dPdv));
      break;
    }
    case ShapeParams::Type::kSphere: {
      double r = s.radius;
      double pmin = s.zmin > -r ? std::asin(std::clamp(s.zmin / r, -1.0, 1.0)) : -M_PI / 2;
      double pmax = s.zmax < r ? std::asin(std::clamp(s.zmax / r, -1.0, 1.0)) : M_PI / 2;
      T theta = u * tmax;
      T phi = T(pmin) + v * (pmax - pmin);
      T ct = cos(theta), st = sin(theta), cp = cos(phi), sphi = sin(phi);
      // P = r N: the products cos * cos are shared (P.x was (ct * cp) * r).
      T ctcp = ct * cp, stcp = st * cp;
      if (needs.P) sp.P = Vec3<T>(ctcp * r, stcp * r, sphi * r);
      if (needs.N) sp.N = Vec3<T>(ctcp, stcp, sphi);
      if (needs.dPdu) sp.dPdu = Vec3<T>(-stcp * (r * tmax), ctcp * (r * tmax), T(0.0));
      if (needs.dPdv)
        sp.dPdv = Vec3<T>(-(ct * sphi) * (r * (pmax - pmin)), -(st * sphi) * (r * (pmax - pmin)),
                          cp * (r * (pmax - pmin)));
      break;
    }
    case ShapeParams::Type::kDisk: {
      double r = s.radius;
      T theta = u * tmax;
      T ct = cos(theta), st = sin(theta);
      T rr = (T(1.0) - v) * r;
      if (needs.P) sp.P = Vec3<T>(ct * rr, st * rr, T(s.height));
      if (needs.N) sp.N = Vec3<T>(T(0.0), T(0.0), T(1.0));
      if (needs.dPdu) sp.dPdu = Vec3<T>(-(st * rr) * tmax, ct * rr * tmax, T(0.0));
      if (needs.dPdv) sp.dPdv = Vec3<T>(ct * -r, st * -r, T(0.0));
      break;
    }
    case ShapeParams::Type::kCylinder: {
      double r = s.radius;
      T theta = u * tmax;
      T ct = cos(theta), st = sin(theta);
      if (needs.P) sp.P = Vec3<T>(ct * r, st * r, T(s.zmin) + v * (s.zmax - s.zmin));
      if (needs.N) sp.N = Vec3<T>(ct, st, T(0.0));
      if (needs.dPdu) sp.dPdu = Vec3<T>(-(st * r) * tmax, ct * r * tmax, T(0.0));
      if (needs.dPdv) sp.dPdv = Vec3<T>(T(0.0), T(0.0), T(s.zmax - s.zmin));
      break;
    }
    case ShapeParams::Type::kTriangle:
      evaluate_triangle(s, u, v, needs, sp);
      break;
  }
  return sp;
}

/// Where p lies over the base surface: (u, v, lambda) with
/// P(u, v) + lambda N(u, v) = p, the foot of p along the base normal (for a
/// surface displaced along N, lambda is the height of p over the base). The
/// quadrics in closed form (u from the angle in [0, 2 pi), outside [0, 1]
/// past thetamax); a patch by Newton from (u, v) = `guess`, with N's own
/// derivatives left out. False where it is not defined (on the axis of a
/// quadric, at a sphere's centre) or Newton does not settle.
inline bool base_foot(const ShapeParams& s, const Vec3<double>& p, std::array<double, 3>& uvl,
                      std::array<double, 2> guess = {0.5, 0.5}) {
  const double tmax = s.thetamax * M_PI / 180.0;
  auto angle_u = [&](double x, double y) {
    double theta = std::atan2(y, x);
    if (theta < 0) theta += 2 * M_PI;
    return theta / tmax;
  };
  switch (s.type) {
    case ShapeParams::Type::kDisk: {
      double rr = std::hypot(p.x, p.y);
      if (!(rr > 0) || !(s.radius > 0)) return false;
      uvl = {angle_u(p.x, p.y), 1.0 - rr / s.radius, p.z - s.height};
      return true;
    }
    case ShapeParams::Type::kCylinder: {
      double rr = std::hypot(p.x, p.y);
      if (!(rr > 0) || !(s.zmax != s.zmin)) return false;
      uvl = {angle_u(p.x, p.y), (p.z - s.zmin) / (s.zmax - s.zmin), rr - s.radius};
      return true;
    }
    case ShapeParams::Type::kSphere: {
      double r = s.radius, len = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
      if (!(len > 0) || !(r > 0)) return false;
      double pmin = s.zmin > -r ? std::asin(std::clamp(s.zmin / r, -1.0, 1.0)) : -M_PI / 2;
      double pmax = s.zmax < r ? std::asin(std::clamp(s.zmax / r, -1.0, 1.0)) : M_PI / 2;
      if (!(pmax > pmin)) return false;
      double phi = std::asin(std::clamp(p.z / len, -1.0, 1.0));
      uvl = {angle_u(p.x, p.y), (phi - pmin) / (pmax - pmin), len - r};
      return true;
    }
    case ShapeParams::Type::kTriangle: {
      // Newton on the barycentric coordinates (b1, b2) of B and C, where the
      // fold's (u, v) degenerates at A: A + b1 (B - A) + b2 (C - A) +
      // lambda N(b) = p, N's own derivatives left out; then u = b1 + b2 and
      // v = b2 / u. The guess is (u, v).
      const Vec3<double>&a = s.corners[0], &b = s.corners[1], &c = s.corners[3];
      const auto& n = s.normals;
      const Vec3<double> e1 = b - a, e2 = c - a;
      double b1 = guess[0] * (1 - guess[1]), b2 = guess[0] * guess[1], lambda = 0.0;
      for (int it = 0; it < 30; ++it) {
        Vec3<double> nn = normalize(n[0] + (n[1] - n[0]) * b1 + (n[2] - n[0]) * b2);
        Vec3<double> f = a + e1 * b1 + e2 * b2 + nn * lambda - p;
        double det = dot(e1, cross(e2, nn));
        if (!std::isfinite(det) || det == 0.0) return false;
        double d1 = dot(f, cross(e2, nn)) / det, d2 = dot(e1, cross(f, nn)) / det,
               dl = dot(e1, cross(e2, f)) / det;
        b1 -= d1;
        b2 -= d2;
        lambda -= dl;
        if (!std::isfinite(b1) || !std::isfinite(b2) || !std::isfinite(lambda)) return false;
        if (std::fabs(d1) + std::fabs(d2) < 1e-13) {
          double u = b1 + b2;
          uvl = {u, u != 0.0 ? b2 / u : 0.5, lambda};
          return true;
        }
      }
      return false;
    }
    case ShapeParams::Type::kPatch: {
      double u = guess[0], v = guess[1], lambda = 0.0;
      for (int it = 0; it < 30; ++it) {
        SurfacePoint<double> sp = evaluate(s, u, v);
        Vec3<double> f = sp.P + sp.N * lambda - p;
        const Vec3<double> c0 = sp.dPdu, c1 = sp.dPdv, c2 = sp.N;
        double det = dot(c0, cross(c1, c2));
        if (!std::isfinite(det) || det == 0.0) return false;
        double du = dot(f, cross(c1, c2)) / det, dv = dot(c0, cross(f, c2)) / det,
               dl = dot(c0, cross(c1, f)) / det;
        u -= du;
        v -= dv;
        lambda -= dl;
        if (!std::isfinite(u) || !std::isfinite(v) || !std::isfinite(lambda)) return false;
        if (std::fabs(du) + std::fabs(dv) < 1e-13) {
          uvl = {u, v, lambda};
          return true;
        }
      }
      return false;
    }
  }
  return false;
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

/// A displacement shader's global inputs, resolved to the tape's registers
/// once (kNoReg where the tape does not read one), so binding a cell or a
/// hit point costs no string work: this sits in the intersector's hot path.
struct GlobalInputs {
  enum Triple { kP, kN, kNg, kDPdu, kDPdv, kE, kI, kTriples };
  enum Scalar { kU, kV, kS, kT, kDsdu, kDsdv, kDtdu, kDtdv, kScalars };
  std::array<std::array<tape::Reg, 3>, kTriples> triple;
  std::array<tape::Reg, kScalars> scalar;

  /// An input the tape declares but never reads (dead code elimination
  /// leaves the declarations) resolves to kNoReg too: nothing binds it.
  explicit GlobalInputs(const tape::Tape& t) {
    static const char* kTripleNames[] = {"P", "N", "Ng", "dPdu", "dPdv", "E", "I"};
    static const char* kScalarNames[] = {"u", "v", "s", "t", "dsdu", "dsdv", "dtdu", "dtdv"};
    static const char* kAxes[] = {".x", ".y", ".z"};
    std::vector<bool> read(t.num_regs, false);
    auto mark = [&](tape::Reg r) {
      if (r != tape::kNoReg && r < read.size()) read[r] = true;
    };
    for (const tape::Instr& i : t.code) {
      mark(i.a);
      mark(i.b);
      mark(i.c);
    }
    for (const auto& out : t.outputs)
      for (tape::Reg r : out.second) mark(r);
    auto find = [&](const std::string& name) {
      tape::Reg r = t.find_input(name);
      return r != tape::kNoReg && r < read.size() && read[r] ? r : tape::kNoReg;
    };
    for (int i = 0; i < kTriples; ++i)
      for (int c = 0; c < 3; ++c) triple[i][c] = find(std::string(kTripleNames[i]) + kAxes[c]);
    for (int i = 0; i < kScalars; ++i) scalar[i] = find(kScalarNames[i]);
  }
};

/// Binds a displacement shader's globals for one surface point (or cell):
/// P, N, Ng = N, dPdu, dPdv, u, v, s = u, t = v, the derivatives of s and t,
/// E (the eye) and I = P - E; a mesh triangle's u, v, s, t and Ng are its own
/// (SurfacePoint). du and dv are constants of the tape (shading::kFilterWidth).
template <class T>
void bind_globals(tape::Evaluator<T>& ev, const GlobalInputs& in, const SurfacePoint<T>& sp,
                  const T& u, const T& v, const Vec3<double>& eye) {
  auto set = [&](tape::Reg r, const T& x) {
    if (r != tape::kNoReg) ev.reg(r) = x;
  };
  for (int c = 0; c < 3; ++c) {
    set(in.triple[GlobalInputs::kP][c], sp.P[c]);
    set(in.triple[GlobalInputs::kN][c], sp.N[c]);
    set(in.triple[GlobalInputs::kNg][c], sp.N[c]);
    set(in.triple[GlobalInputs::kDPdu][c], sp.dPdu[c]);
    set(in.triple[GlobalInputs::kDPdv][c], sp.dPdv[c]);
    if (in.triple[GlobalInputs::kE][c] != tape::kNoReg)
      set(in.triple[GlobalInputs::kE][c], T(eye[c]));
    if (in.triple[GlobalInputs::kI][c] != tape::kNoReg)
      set(in.triple[GlobalInputs::kI][c], sp.P[c] - T(eye[c]));
  }
  if (sp.mesh) {
    for (int c = 0; c < 3; ++c) set(in.triple[GlobalInputs::kNg][c], sp.Ng[c]);
    set(in.scalar[GlobalInputs::kU], sp.bu);
    set(in.scalar[GlobalInputs::kV], sp.bv);
    set(in.scalar[GlobalInputs::kS], sp.s);
    set(in.scalar[GlobalInputs::kT], sp.t);
  } else {
    set(in.scalar[GlobalInputs::kU], u);
    set(in.scalar[GlobalInputs::kV], v);
    set(in.scalar[GlobalInputs::kS], u);
    set(in.scalar[GlobalInputs::kT], v);
  }
  for (int i = 0; i < 4; ++i) set(in.scalar[GlobalInputs::kDsdu + i], T(sp.st_derivatives[i]));
}

/// The same, resolving the registers on the spot (for cold paths).
template <class T>
void bind_globals(tape::Evaluator<T>& ev, const SurfacePoint<T>& sp, const T& u, const T& v,
                  const Vec3<double>& eye) {
  bind_globals(ev, GlobalInputs(ev.tape()), sp, u, v, eye);
}

}  // namespace relief::geo
