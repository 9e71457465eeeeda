// The base surface over a cell, in the bounding domains, computed only as far
// as the bounding tape reads it and, where the shape allows, in its exact
// form. A bilinear patch is exactly A + B e_u + C e_v + D e_u e_v over a cell
// (e_u, e_v in [-1, 1]): in reduced affine arithmetic that is one form per
// axis with |D| as its error, instead of the generic evaluation's 42 products
// of forms. A flat parallelogram's normal is the same on every cell and is
// bounded once. Everything else goes through geo::evaluate.
#pragma once

#include <array>
#include <optional>

#include "worker/shape.h"

namespace relief::geo {

/// What a tape reads of the base surface (bind_globals binds Ng from N).
SurfaceNeeds needs_of(const GlobalInputs& in);

class CellSurface {
 public:
  CellSurface(const ShapeParams& shape, const GlobalInputs& in);

  /// The surface over the cell u x v (the parameters as parameter<T>()
  /// builds them), what the tape does not read left zero.
  template <class T>
  SurfacePoint<T> at(const T& u, const T& v) const {
    if constexpr (std::is_same_v<T, ReducedAffine>) {
      if (patch_) {
        SurfacePoint<T> sp;
        if (patch_reduced_affine(u, v, sp)) return triangle_ ? with_triangle(u, v, sp) : sp;
      }
    } else if constexpr (std::is_same_v<T, Dual>) {
      if (patch_) return triangle_ ? with_triangle(u, v, patch_dual(u, v)) : patch_dual(u, v);
    }
    return evaluate(shape_, u, v, needs_);
  }

  const SurfaceNeeds& needs() const { return needs_; }

 private:
  /// A patch's bilinear coefficients, per axis: P = p00 + b u + c v + d u v.
  struct Bilinear {
    Vec3<double> p00, b, c, d;
    double magnitude = 0.0;  ///< the largest corner coordinate, in magnitude
    bool flat = false;       ///< d == 0: a parallelogram
    /// The normal of a flat patch, bounded once for every cell...
    std::optional<Vec3<ReducedAffine>> normal;
    /// ...and as a point.
    Vec3<double> flat_normal;
  };
  /// The exact reduced-affine form of a patch over the cell; false when u or
  /// v is not a plain parameter of a cell inside [0, 1] (the generic path
  /// then takes it).
  bool patch_reduced_affine(const ReducedAffine& u, const ReducedAffine& v,
                            SurfacePoint<ReducedAffine>& sp) const;

  /// A patch in Dual numbers from its bilinear coefficients (Newton's
  /// points): P = p00 + b u + c v + d u v and its derivatives by the chain
  /// rule, a flat patch's normal a constant.
  SurfacePoint<Dual> patch_dual(const Dual& u, const Dual& v) const;

  /// A mesh triangle: P from the patch paths (its fold is the bilinear
  /// patch A, B, A, C), the rest (interpolated normal, s, t, barycentric u
  /// and v) from geo::evaluate.
  template <class T>
  SurfacePoint<T> with_triangle(const T& u, const T& v, const SurfacePoint<T>& patch) const {
    SurfacePoint<T> sp =
        evaluate(shape_, u, v, SurfaceNeeds{false, needs_.N, needs_.dPdu, needs_.dPdv});
    sp.P = patch.P;
    return sp;
  }

  ShapeParams shape_;
  SurfaceNeeds needs_;
  /// What the patch paths compute: needs_, or P alone for a triangle.
  SurfaceNeeds patch_needs_;
  bool triangle_ = false;
  std::optional<Bilinear> patch_;
};

}  // namespace relief::geo
