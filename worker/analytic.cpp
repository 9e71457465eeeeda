#include "worker/analytic.h"

#include <algorithm>
#include <cmath>

namespace relief::render {
namespace {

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

}  // namespace

std::optional<Hit> intersect_analytic(const geo::ShapeParams& s, const Ray& r) {
  const double tmax_rad = s.thetamax * M_PI / 180.0;
  const auto& o = r.o;
  const auto& d = r.d;
  auto accept = [&](double t, double u, double v) -> std::optional<Hit> {
    if (!(t > r.tmin && t < r.tmax)) return std::nullopt;
    Hit h;
    h.t = t;
    h.u = std::clamp(u, 0.0, 1.0);
    h.v = std::clamp(v, 0.0, 1.0);
    h.refined = true;
    // Closed forms: a few roundings of quantities of the size of the ray.
    double size = std::fabs(o[0]) + std::fabs(o[1]) + std::fabs(o[2]) +
                  t * (std::fabs(d[0]) + std::fabs(d[1]) + std::fabs(d[2]));
    h.error = 1e-12 * (1.0 + size);
    return h;
  };
  switch (s.type) {
    case geo::ShapeParams::Type::kSphere: {
      double rad = s.radius;
      double a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      double b = 2 * (o[0] * d[0] + o[1] * d[1] + o[2] * d[2]);
      double c = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - rad * rad;
      double t[2];
      int n = quadratic(a, b, c, t[0], t[1]);
      double pmin = s.zmin > -rad ? std::asin(std::clamp(s.zmin / rad, -1.0, 1.0)) : -M_PI / 2;
      double pmax = s.zmax < rad ? std::asin(std::clamp(s.zmax / rad, -1.0, 1.0)) : M_PI / 2;
      for (int i = 0; i < n; ++i) {
        double x = o[0] + t[i] * d[0], y = o[1] + t[i] * d[1], z = o[2] + t[i] * d[2];
        if (z < s.zmin || z > s.zmax) continue;
        double u;
        if (!sweep(x, y, tmax_rad, u)) continue;
        double phi = std::asin(std::clamp(z / rad, -1.0, 1.0));
        if (auto h = accept(t[i], u, (phi - pmin) / (pmax - pmin))) return h;
      }
      return std::nullopt;
    }
    case geo::ShapeParams::Type::kDisk: {
      if (d[2] == 0.0) return std::nullopt;
      double t = (s.height - o[2]) / d[2];
      double x = o[0] + t * d[0], y = o[1] + t * d[1];
      double rr = std::sqrt(x * x + y * y);
      if (rr > s.radius) return std::nullopt;
      double u;
      if (!sweep(x, y, tmax_rad, u)) return std::nullopt;
      return accept(t, u, 1.0 - rr / s.radius);
    }
    case geo::ShapeParams::Type::kCylinder: {
      double a = d[0] * d[0] + d[1] * d[1];
      double b = 2 * (o[0] * d[0] + o[1] * d[1]);
      double c = o[0] * o[0] + o[1] * o[1] - s.radius * s.radius;
      double t[2];
      int n = quadratic(a, b, c, t[0], t[1]);
      for (int i = 0; i < n; ++i) {
        double x = o[0] + t[i] * d[0], y = o[1] + t[i] * d[1], z = o[2] + t[i] * d[2];
        if (z < s.zmin || z > s.zmax) continue;
        double u;
        if (!sweep(x, y, tmax_rad, u)) continue;
        if (auto h = accept(t[i], u, (z - s.zmin) / (s.zmax - s.zmin))) return h;
      }
      return std::nullopt;
    }
    case geo::ShapeParams::Type::kPatch: {
      // Two planes through the ray, normals n1, n2 perpendicular to d: the
      // patch point must lie on both. Each gives a bilinear equation
      // A uv + B u + C v + D = 0; eliminating u leaves a quadratic in v.
      double dl = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      double dn[3] = {d[0] / dl, d[1] / dl, d[2] / dl};
      double helper[3] = {1, 0, 0};
      if (std::fabs(dn[0]) > 0.9) helper[0] = 0, helper[1] = 1;
      auto crossp = [](const double* x, const double* y, double* z) {
        z[0] = x[1] * y[2] - x[2] * y[1];
        z[1] = x[2] * y[0] - x[0] * y[2];
        z[2] = x[0] * y[1] - x[1] * y[0];
      };
      double n1[3], n2[3];
      crossp(dn, helper, n1);
      crossp(dn, n1, n2);
      const auto& p00 = s.corners[0];
      const auto& p10 = s.corners[1];
      const auto& p01 = s.corners[2];
      const auto& p11 = s.corners[3];
      auto coeffs = [&](const double* n, double& A, double& B, double& C, double& D) {
        auto dp = [&](const std::array<double, 3>& p) {
          return n[0] * (p[0] - o[0]) + n[1] * (p[1] - o[1]) + n[2] * (p[2] - o[2]);
        };
        double a00 = dp(p00), a10 = dp(p10), a01 = dp(p01), a11 = dp(p11);
        A = a00 - a10 - a01 + a11;
        B = a10 - a00;
        C = a01 - a00;
        D = a00;
      };
      double A1, B1, C1, D1, A2, B2, C2, D2;
      coeffs(n1, A1, B1, C1, D1);
      coeffs(n2, A2, B2, C2, D2);
      // u = -(C1 v + D1) / (A1 v + B1) into eq 2:
      // (A2 v + B2)(-(C1 v + D1)) + (C2 v + D2)(A1 v + B1) = 0
      double qa = -A2 * C1 + C2 * A1;
      double qb = -A2 * D1 - B2 * C1 + C2 * B1 + D2 * A1;
      double qc = -B2 * D1 + D2 * B1;
      double v[2];
      int n = quadratic(qa, qb, qc, v[0], v[1]);
      std::optional<Hit> best;
      for (int i = 0; i < n; ++i) {
        double vv = v[i];
        if (vv < -1e-12 || vv > 1 + 1e-12) continue;
        double den1 = A1 * vv + B1, den2 = A2 * vv + B2;
        double uu =
            std::fabs(den1) > std::fabs(den2) ? -(C1 * vv + D1) / den1 : -(C2 * vv + D2) / den2;
        if (!(uu >= -1e-12 && uu <= 1 + 1e-12)) continue;
        double p[3];
        for (int k = 0; k < 3; ++k) {
          p[k] = (1 - uu) * (1 - vv) * p00[k] + uu * (1 - vv) * p10[k] + (1 - uu) * vv * p01[k] +
                 uu * vv * p11[k];
        }
        double t = ((p[0] - o[0]) * d[0] + (p[1] - o[1]) * d[1] + (p[2] - o[2]) * d[2]) / (dl * dl);
        auto h = accept(t, uu, vv);
        if (h && (!best || h->t < best->t)) best = h;
      }
      return best;
    }
  }
  return std::nullopt;
}

}  // namespace relief::render
