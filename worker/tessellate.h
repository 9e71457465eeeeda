// The tessellation baseline (`render.geometry = "tessellate"`): a displaced
// surface sampled on an (N+1) x (N+1) grid of (u, v) by the Dual hit tape
// (P and its exact normal), as a world-space triangle mesh for Embree, with
// what shading a triangle hit needs: (u, v) and the shading normal at a
// point of a triangle.
#pragma once

#include <vector>

#include "shaders/compile/compile.h"
#include "shaders/range/transform.h"
#include "shaders/range/vec3.h"
#include "worker/embree_scene.h"
#include "worker/intersect.h"
#include "worker/shape.h"

namespace relief::render {

struct TessellatedSurface {
  Mesh mesh;                   ///< world-space vertices, two triangles a grid cell
  std::vector<float> normals;  ///< per vertex: its exact world normal (unit)
  std::vector<float> uvs;      ///< per vertex: (u, v)

  /// The hit at barycentric (b1, b2) of triangle `prim`, t along the ray:
  /// (u, v) interpolated from the triangle's vertices.
  Hit hit(double t, unsigned prim, float b1, float b2) const;
  /// The world-space shading normal of a triangle hit (not unit): the
  /// vertices' normals interpolated, or the triangle's own normal at a
  /// crease (see tessellate.cpp).
  Vec3<double> shading_normal(const Hit& hit) const;
};

/// Samples the displaced surface of `shape` under `displacement` (its hit
/// tape) on an (n+1) x (n+1) grid, mapped to world by `to_world`, on up to
/// `threads` threads (the render's; the mesh is the same for any count).
TessellatedSurface tessellate(const geo::ShapeParams& shape,
                              const shading::CompiledShader& displacement,
                              const Transform& to_world, int n, int threads = 1);

struct TriangleMesh;

/// The same for a mesh: each triangle cut into n x n triangles (n segments a
/// side, its barycentric lattice), sampled by the hit tape; the vertices'
/// "uvs" are the barycentric coordinates (of B and C) in their mesh
/// triangle, and triangle k of the result lies on mesh triangle k / (n n).
TessellatedSurface tessellate_mesh(const TriangleMesh& mesh,
                                   const shading::CompiledShader& displacement,
                                   const Transform& to_world, int n, int threads = 1);

}  // namespace relief::render
