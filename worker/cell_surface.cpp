// The base surface over a cell (cell_surface.h): the exact reduced-affine
// form of a bilinear patch, and what the tape reads.
#include "worker/cell_surface.h"

#include <algorithm>
#include <cmath>

namespace relief::geo {

namespace {
/// Rounding of the patch's forms, in units of kStep times the largest corner
/// coordinate per unit of the term's size (1, hu, hv, hu hv): each form is
/// at most a dozen operations on values below 9 times that coordinate, so
/// its error is below 12 x 9 / 2 of these units; 128 leaves room to spare.
constexpr double kPatchRounding = 128.0;
/// The absolute slack of the operations that may underflow (a few per form).
constexpr double kPatchUnderflow = 32.0;
}  // namespace

SurfaceNeeds needs_of(const GlobalInputs& in) {
  auto reads = [&](GlobalInputs::Triple t) {
    for (tape::Reg r : in.triple[t])
      if (r != tape::kNoReg) return true;
    return false;
  };
  SurfaceNeeds n;
  n.P = reads(GlobalInputs::kP) || reads(GlobalInputs::kI);
  n.N = reads(GlobalInputs::kN) || reads(GlobalInputs::kNg);
  n.dPdu = reads(GlobalInputs::kDPdu);
  n.dPdv = reads(GlobalInputs::kDPdv);
  return n;
}

CellSurface::CellSurface(const ShapeParams& shape, const GlobalInputs& in)
    : shape_(shape), needs_(needs_of(in)), patch_needs_(needs_) {
  triangle_ = shape.type == ShapeParams::Type::kTriangle;
  if (triangle_) patch_needs_ = SurfaceNeeds{needs_.P, false, false, false};
  if (shape.type != ShapeParams::Type::kPatch && !triangle_) return;
  const auto& p = shape.corners;  // (0,0) (1,0) (0,1) (1,1)
  Bilinear b;
  b.p00 = p[0];
  b.b = p[1] - p[0];
  b.c = p[2] - p[0];
  b.d = (p[3] - p[1]) - (p[2] - p[0]);
  for (const auto& q : p)
    for (int k = 0; k < 3; ++k) b.magnitude = std::max(b.magnitude, std::fabs(q[k]));
  if (!std::isfinite(b.magnitude)) return;  // the generic path handles it
  b.flat = b.d.x == 0.0 && b.d.y == 0.0 && b.d.z == 0.0;
  patch_ = b;
  if (b.flat && !triangle_) {
    // The tangents of a parallelogram are constants, up to rounding; bounded
    // with the rounding of the widest cell (hu = hv = 1), the normal holds
    // every cell's, and is computed once.
    double rnd =
        fp::sum_up(kPatchRounding * fp::kStep * b.magnitude * 2.0 + kPatchUnderflow * fp::kTiny);
    Vec3<ReducedAffine> dpdu, dpdv;
    for (int k = 0; k < 3; ++k) {
      dpdu[k] = ReducedAffine(b.b[k], 0.0, 0.0, rnd);
      dpdv[k] = ReducedAffine(b.c[k], 0.0, 0.0, rnd);
    }
    patch_->normal = normalize(cross(dpdu, dpdv));
    patch_->flat_normal = normalize(cross(b.b, b.c));
  }
}

SurfacePoint<Dual> CellSurface::patch_dual(const Dual& u, const Dual& v) const {
  const Bilinear& b = *patch_;
  SurfacePoint<Dual> sp;
  // dP/du and dP/dv as functions of (u, v), then through u(.) and v(.).
  Vec3<double> pu = b.b + b.d * v.v, pv = b.c + b.d * u.v;
  auto chain = [&](const Vec3<double>& value, const Vec3<double>& by_u, const Vec3<double>& by_v) {
    Vec3<Dual> out;
    for (int k = 0; k < 3; ++k)
      out[k] = Dual(value[k], by_u[k] * u.du + by_v[k] * v.du, by_u[k] * u.dv + by_v[k] * v.dv);
    return out;
  };
  if (patch_needs_.P) sp.P = chain(b.p00 + b.b * u.v + b.c * v.v + b.d * (u.v * v.v), pu, pv);
  const Vec3<double> zero;
  bool tangents = patch_needs_.dPdu || patch_needs_.dPdv || (patch_needs_.N && !b.flat);
  if (tangents) {
    sp.dPdu = chain(pu, zero, b.d);  // d/du (b + d v) = 0, d/dv = d
    sp.dPdv = chain(pv, b.d, zero);
  }
  if (patch_needs_.N) {
    if (b.flat) {
      for (int k = 0; k < 3; ++k) sp.N[k] = Dual(b.flat_normal[k], 0.0, 0.0);
    } else {
      sp.N = normalize(cross(sp.dPdu, sp.dPdv));
    }
  }
  if (!patch_needs_.dPdu) sp.dPdu = {};
  if (!patch_needs_.dPdv) sp.dPdv = {};
  return sp;
}

bool CellSurface::patch_reduced_affine(const ReducedAffine& u, const ReducedAffine& v,
                                       SurfacePoint<ReducedAffine>& sp) const {
  // u = uc + hu e_u and v = vc + hv e_v exactly, as parameter<>() makes them.
  if (u.xv != 0.0 || u.err != 0.0 || v.xu != 0.0 || v.err != 0.0) return false;
  const double uc = u.x0, hu = u.xu, vc = v.x0, hv = v.xv;
  if (!(uc >= 0.0 && uc <= 1.0 && vc >= 0.0 && vc <= 1.0 && hu >= 0.0 && hu <= 1.0 && hv >= 0.0 &&
        hv <= 1.0))
    return false;
  const Bilinear& b = *patch_;
  const double m = b.magnitude * fp::kStep * kPatchRounding;
  const double tiny = kPatchUnderflow * fp::kTiny;
  RangeFlags f = u.flags | v.flags;
  if (patch_needs_.P) {
    // P(e_u, e_v) = A + B e_u + C e_v + D e_u e_v with e_u e_v in [-1, 1].
    double rnd = m * (1.0 + hu + hv + hu * hv) + tiny;
    for (int k = 0; k < 3; ++k) {
      double a = b.p00[k] + b.b[k] * uc + b.c[k] * vc + b.d[k] * (uc * vc);
      double cu = hu * (b.b[k] + b.d[k] * vc);
      double cv = hv * (b.c[k] + b.d[k] * uc);
      double dd = std::fabs((hu * hv) * b.d[k]);
      sp.P[k] = ReducedAffine(a, cu, cv, fp::sum_up(dd + rnd), f);
      sp.P[k].normalize();
    }
  }
  // dPdu = b + d v and dPdv = c + d u: affine in the other parameter.
  bool tangents = patch_needs_.dPdu || patch_needs_.dPdv || (patch_needs_.N && !b.normal);
  if (tangents) {
    double rnd_u = fp::sum_up(m * (1.0 + hv) + tiny), rnd_v = fp::sum_up(m * (1.0 + hu) + tiny);
    for (int k = 0; k < 3; ++k) {
      sp.dPdu[k] = ReducedAffine(b.b[k] + b.d[k] * vc, 0.0, b.d[k] * hv, rnd_u, f);
      sp.dPdv[k] = ReducedAffine(b.c[k] + b.d[k] * uc, b.d[k] * hu, 0.0, rnd_v, f);
      sp.dPdu[k].normalize();
      sp.dPdv[k].normalize();
    }
  }
  if (patch_needs_.N) {
    if (b.normal) {
      sp.N = *b.normal;
      for (int k = 0; k < 3; ++k) sp.N[k].flags |= f;
    } else {
      sp.N = normalize(cross(sp.dPdu, sp.dPdv));
    }
  }
  if (!patch_needs_.dPdu) sp.dPdu = {};
  if (!patch_needs_.dPdv) sp.dPdv = {};
  return true;
}

}  // namespace relief::geo
