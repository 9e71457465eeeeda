// Affine transforms of points, vectors and normals in double: the one
// geometry vocabulary of the renderer, the CLI and the shader compiler's named
// spaces, beside Vec3 (vec3.h). A Transform keeps its matrix and its inverse,
// so that normals (which transform by the inverse transpose) and the way back
// cost no inversion per use.
#pragma once

#include <array>

#include "shaders/range/vec3.h"

namespace relief {

/// A 4x4 row-major matrix acting on column vectors (p' = M p).
using Matrix4 = std::array<double, 16>;

Matrix4 identity4();
/// The inverse (Gauss-Jordan with partial pivoting); the identity if singular.
Matrix4 inverse4(const Matrix4& m);

class Transform {
 public:
  Transform() : m_(identity4()), inv_(identity4()) {}
  explicit Transform(const Matrix4& m) : m_(m), inv_(inverse4(m)) {}
  Transform(const Matrix4& m, const Matrix4& inv) : m_(m), inv_(inv) {}

  const Matrix4& matrix() const { return m_; }
  const Matrix4& inverse_matrix() const { return inv_; }
  Transform inverse() const { return Transform(inv_, m_); }

  /// M p, with p = (x, y, z, 1); the projective row is ignored (affine).
  Vec3<double> point(const Vec3<double>& p) const {
    const Matrix4& m = m_;
    return {m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3],
            m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
            m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]};
  }
  /// M v, with v = (x, y, z, 0).
  Vec3<double> vector(const Vec3<double>& v) const {
    const Matrix4& m = m_;
    return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[4] * v.x + m[5] * v.y + m[6] * v.z,
            m[8] * v.x + m[9] * v.y + m[10] * v.z};
  }
  /// (M^-1)^T n: normals stay perpendicular to transformed tangents. Not
  /// normalized.
  Vec3<double> normal(const Vec3<double>& n) const {
    const Matrix4& inv = inv_;
    return {inv[0] * n.x + inv[4] * n.y + inv[8] * n.z, inv[1] * n.x + inv[5] * n.y + inv[9] * n.z,
            inv[2] * n.x + inv[6] * n.y + inv[10] * n.z};
  }

 private:
  Matrix4 m_, inv_;
};

}  // namespace relief
