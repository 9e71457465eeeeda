// Exact ray intersection of the undisplaced shapes (analytic.h): one closed
// form per shape, in object space, sharing the hit's (u, v) clamping and its
// error bound.
#include "worker/analytic.h"

#include <algorithm>
#include <cmath>

namespace relief::render {
namespace {

/// Bounds on (u, v) of a patch hit: a root this far outside [0, 1] is the
/// rounding of a hit on the patch's edge.
constexpr double kPatchEdgeSlack = 1e-12;
/// A closed form's error: a few roundings of quantities of the size of the
/// ray, relative to that size.
constexpr double kClosedFormRounding = 1e-12;
/// A ray direction within this of the x axis takes y as its helper axis.
constexpr double kHelperAxisLimit = 0.9;

/// Roots of a t^2 + b t + c = 0, stable form; returns how many (0..2), sorted.
int quadratic(double a, double b, double c, double& t0, double& t1) {
  if (a == 0.0) {
    if (b == 0.0) return 0;
    t0 = t1 = -c / b;
    return 1;
  }
  double disc = b * b - 4 * a * c;
  if (disc < 0.0) return 0;
  double s = std::sqrt(disc);
  double q = b < 0 ? -0.5 * (b - s) : -0.5 * (b + s);
  t0 = q / a;
  t1 = q != 0.0 ? c / q : t0;
  if (t0 > t1) std::swap(t0, t1);
  return 2;
}

/// theta of (x, y) in [0, 2 pi), and whether it lies in the sweep.
bool sweep(double x, double y, double thetamax_rad, double& u) {
  double theta = std::atan2(y, x);
  if (theta < 0) theta += 2 * M_PI;
  if (theta > thetamax_rad) return false;
  u = thetamax_rad > 0 ? theta / thetamax_rad : 0;
  return true;
}

double thetamax_rad(const geo::ShapeParams& s) { return s.thetamax * M_PI / 180.0; }

/// The hit at t with parameters (u, v) clamped to [0, 1], if t lies in the
/// ray's (tmin, tmax).
std::optional<Hit> hit_at(const Ray& r, double t, double u, double v) {
  if (!(t > r.tmin && t < r.tmax)) return std::nullopt;
  Hit h;
  h.t = t;
  h.u = std::clamp(u, 0.0, 1.0);
  h.v = std::clamp(v, 0.0, 1.0);
  h.refined = true;
  const Vec3<double>& o = r.o;
  const Vec3<double>& d = r.d;
  double size = std::fabs(o.x) + std::fabs(o.y) + std::fabs(o.z) +
                t * (std::fabs(d.x) + std::fabs(d.y) + std::fabs(d.z));
  h.error = kClosedFormRounding * (1.0 + size);
  h.first_error = h.error;
  return h;
}

std::optional<Hit> intersect_sphere(const geo::ShapeParams& s, const Ray& r) {
  const Vec3<double>& o = r.o;
  const Vec3<double>& d = r.d;
  double rad = s.radius;
  double t[2];
  int n = quadratic(dot(d, d), 2 * dot(o, d), dot(o, o) - rad * rad, t[0], t[1]);
  double pmin = s.zmin > -rad ? std::asin(std::clamp(s.zmin / rad, -1.0, 1.0)) : -M_PI / 2;
  double pmax = s.zmax < rad ? std::asin(std::clamp(s.zmax / rad, -1.0, 1.0)) : M_PI / 2;
  for (int i = 0; i < n; ++i) {
    Vec3<double> p = o + t[i] * d;
    if (p.z < s.zmin || p.z > s.zmax) continue;
    double u;
    if (!sweep(p.x, p.y, thetamax_rad(s), u)) continue;
    double phi = std::asin(std::clamp(p.z / rad, -1.0, 1.0));
    if (auto h = hit_at(r, t[i], u, (phi - pmin) / (pmax - pmin))) return h;
  }
  return std::nullopt;
}

std::optional<Hit> intersect_disk(const geo::ShapeParams& s, const Ray& r) {
  const Vec3<double>& o = r.o;
  const Vec3<double>& d = r.d;
  if (d.z == 0.0) return std::nullopt;
  double t = (s.height - o.z) / d.z;
  double x = o.x + t * d.x, y = o.y + t * d.y;
  double rr = std::sqrt(x * x + y * y);
  if (rr > s.radius) return std::nullopt;
  double u;
  if (!sweep(x, y, thetamax_rad(s), u)) return std::nullopt;
  return hit_at(r, t, u, 1.0 - rr / s.radius);
}

std::optional<Hit> intersect_cylinder(const geo::ShapeParams& s, const Ray& r) {
  const Vec3<double>& o = r.o;
  const Vec3<double>& d = r.d;
  double a = d.x * d.x + d.y * d.y;
  double b = 2 * (o.x * d.x + o.y * d.y);
  double c = o.x * o.x + o.y * o.y - s.radius * s.radius;
  double t[2];
  int n = quadratic(a, b, c, t[0], t[1]);
  for (int i = 0; i < n; ++i) {
    Vec3<double> p = o + t[i] * d;
    if (p.z < s.zmin || p.z > s.zmax) continue;
    double u;
    if (!sweep(p.x, p.y, thetamax_rad(s), u)) continue;
    if (auto h = hit_at(r, t[i], u, (p.z - s.zmin) / (s.zmax - s.zmin))) return h;
  }
  return std::nullopt;
}

/// A plane through the ray's origin, of normal n, meets the bilinear patch
/// where A uv + B u + C v + D = 0.
struct Bilinear {
  double A, B, C, D;
};

Bilinear plane_equation(const geo::ShapeParams& s, const Vec3<double>& n, const Vec3<double>& o) {
  double a00 = dot(n, s.corners[0] - o), a10 = dot(n, s.corners[1] - o),
         a01 = dot(n, s.corners[2] - o), a11 = dot(n, s.corners[3] - o);
  return {a00 - a10 - a01 + a11, a10 - a00, a01 - a00, a00};
}

/// The patch's point at (u, v).
Vec3<double> patch_point(const geo::ShapeParams& s, double u, double v) {
  return (1 - u) * (1 - v) * s.corners[0] + u * (1 - v) * s.corners[1] +
         (1 - u) * v * s.corners[2] + u * v * s.corners[3];
}

std::optional<Hit> intersect_patch(const geo::ShapeParams& s, const Ray& r) {
  // Two planes through the ray, normals n1, n2 perpendicular to d: the
  // patch point must lie on both. Each gives a bilinear equation
  // A uv + B u + C v + D = 0; eliminating u leaves a quadratic in v.
  const Vec3<double>& o = r.o;
  const Vec3<double>& d = r.d;
  double dl = length(d);
  Vec3<double> dn = d / dl;
  Vec3<double> helper{1, 0, 0};
  if (std::fabs(dn.x) > kHelperAxisLimit) helper = {0, 1, 0};
  Vec3<double> n1 = cross(dn, helper);
  Vec3<double> n2 = cross(dn, n1);
  Bilinear e1 = plane_equation(s, n1, o), e2 = plane_equation(s, n2, o);
  // u = -(C1 v + D1) / (A1 v + B1) into eq 2:
  // (A2 v + B2)(-(C1 v + D1)) + (C2 v + D2)(A1 v + B1) = 0
  double qa = -e2.A * e1.C + e2.C * e1.A;
  double qb = -e2.A * e1.D - e2.B * e1.C + e2.C * e1.B + e2.D * e1.A;
  double qc = -e2.B * e1.D + e2.D * e1.B;
  double v[2];
  int n = quadratic(qa, qb, qc, v[0], v[1]);
  std::optional<Hit> best;
  for (int i = 0; i < n; ++i) {
    double vv = v[i];
    if (vv < -kPatchEdgeSlack || vv > 1 + kPatchEdgeSlack) continue;
    double den1 = e1.A * vv + e1.B, den2 = e2.A * vv + e2.B;
    double uu =
        std::fabs(den1) > std::fabs(den2) ? -(e1.C * vv + e1.D) / den1 : -(e2.C * vv + e2.D) / den2;
    if (!(uu >= -kPatchEdgeSlack && uu <= 1 + kPatchEdgeSlack)) continue;
    double t = dot(patch_point(s, uu, vv) - o, d) / (dl * dl);
    auto h = hit_at(r, t, uu, vv);
    if (h && (!best || h->t < best->t)) best = h;
  }
  return best;
}

/// A mesh triangle, in double (Moller and Trumbore); (u, v) on its folded
/// square from the barycentric coordinates: u = b1 + b2, v = b2 / u.
std::optional<Hit> intersect_triangle(const geo::ShapeParams& s, const Ray& r) {
  const Vec3<double>&a = s.corners[0], &b = s.corners[1], &c = s.corners[3];
  const Vec3<double> e1 = b - a, e2 = c - a, pv = cross(r.d, e2);
  const double det = dot(e1, pv);
  if (!(det != 0.0) || !std::isfinite(det)) return std::nullopt;
  const Vec3<double> tv = r.o - a;
  const double b1 = dot(tv, pv) / det;
  const Vec3<double> qv = cross(tv, e1);
  const double b2 = dot(r.d, qv) / det, t = dot(e2, qv) / det;
  if (!(b1 >= 0 && b2 >= 0 && b1 + b2 <= 1) || !(t > r.tmin && t < r.tmax)) return std::nullopt;
  Hit h;
  h.t = t;
  h.u = b1 + b2;
  h.v = h.u > 0 ? b2 / h.u : 0.5;
  h.refined = true;
  return h;
}

}  // namespace

std::optional<Hit> intersect_analytic(const geo::ShapeParams& s, const Ray& r) {
  switch (s.type) {
    case geo::ShapeParams::Type::kSphere:
      return intersect_sphere(s, r);
    case geo::ShapeParams::Type::kDisk:
      return intersect_disk(s, r);
    case geo::ShapeParams::Type::kCylinder:
      return intersect_cylinder(s, r);
    case geo::ShapeParams::Type::kPatch:
      return intersect_patch(s, r);
    case geo::ShapeParams::Type::kTriangle:
      return intersect_triangle(s, r);
  }
  return std::nullopt;
}

}  // namespace relief::render
