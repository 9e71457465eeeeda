// The one file that speaks Embree (3): the scene-level BVH over the objects'
// world-space boxes, as user geometries whose intersect and occluded
// callbacks call back into relief. Nothing else includes Embree headers.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "shaders/range/vec3.h"

namespace relief::render {

/// A candidate's hit: t along the ray, and whether it is a point of the
/// surface (refined) or a box the ray enters, whose surface may first be met
/// as far as `limit` (the box's exit along the ray). A refined hit of
/// another candidate before that limit wins over an unrefined one, as within
/// one surface (docs/render.md, "Traversal").
struct CandidateHit {
  double t = 0;
  double limit = 0;
  bool refined = true;
};

/// What the BVH asks for each candidate object; implemented per thread by
/// the renderer, which knows the current double-precision ray.
class SceneQuery {
 public:
  virtual ~SceneQuery() = default;
  /// The object's closest hit before tmax, or nullopt; `prim` is the
  /// primitive (a displaced mesh's triangle; 0 for other objects).
  virtual std::optional<CandidateHit> intersect(unsigned object, unsigned prim, double tmax) = 0;
  /// The hit the last intersect() call returned is the best so far.
  virtual void accept() = 0;
  virtual bool occluded(unsigned object, unsigned prim, double tmax) = 0;
};

/// A world-space triangle mesh (the tessellation baseline).
struct Mesh {
  std::vector<float> xyz;         ///< 3 floats a vertex
  std::vector<unsigned> indices;  ///< 3 a triangle
};

/// What the BVH found: the object, t, and for a mesh the triangle and its
/// barycentric coordinates (b1, b2 of vertices 1 and 2); for a user
/// geometry with primitives, the primitive.
struct BvhHit {
  unsigned object = 0;
  double t = 0;
  bool mesh = false;
  unsigned prim = 0;
  float b1 = 0, b2 = 0;
};

class EmbreeScene {
 public:
  /// One world-space box {lo x, lo y, lo z, hi x, hi y, hi z} per object; an
  /// object with a mesh (meshes[i] != nullptr) is that mesh instead, and one
  /// with primitive boxes (prims[i] != nullptr: a displaced mesh's
  /// triangles) is one user primitive per box.
  EmbreeScene(const std::vector<std::array<double, 6>>& boxes,
              const std::vector<const Mesh*>& meshes = {},
              const std::vector<const std::vector<std::array<double, 6>>*>& prims = {});
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  /// Closest hit along o + t d for t in (tmin, tmax).
  std::optional<BvhHit> intersect(const Vec3<double>& o, const Vec3<double>& d, double tmin,
                                  double tmax, SceneQuery& q);
  bool occluded(const Vec3<double>& o, const Vec3<double>& d, double tmin, double tmax,
                SceneQuery& q);
  /// Bytes of BVH and mesh memory, from Embree's memory monitor.
  std::size_t bvh_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relief::render
