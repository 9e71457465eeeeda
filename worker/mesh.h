// Triangle meshes as base surfaces (docs/render.md, "Meshes"): OBJ and PLY
// files (ASCII or binary) read with Assimp, polygons triangulated, checked
// and completed (area-weighted normals with a crease angle where the file
// has none), and each triangle's base surface as a geo::ShapeParams.
//
// Assimp runs in a child process (fork) with a memory and CPU limit: a model
// that makes an importer crash, allocate without end or loop fails to load
// with a clear error, and the worker that asked lives on. Everything the
// child returns is checked again here.
#pragma once

#include <array>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "worker/shape.h"

namespace relief::render {

struct MeshLimits {
  std::uint64_t max_file_bytes = std::uint64_t{256} << 20;
  std::uint64_t max_triangles = std::uint64_t{1} << 24;
  std::uint64_t max_vertices = std::uint64_t{1} << 24;
  /// The importer's address-space and CPU-time limits (its child process).
  std::uint64_t importer_memory_bytes = std::uint64_t{4} << 30;
  int importer_cpu_seconds = 120;
};

struct MeshOptions {
  /// Normals the file lacks are computed: at each corner, the area-weighted
  /// mean of the faces around the vertex within this angle of the corner's
  /// face. 180: smooth everywhere (shared normals: a displaced mesh is
  /// crack-free), smaller values keep creases (which crack under
  /// displacement, as in every renderer that displaces along normals).
  double crease_angle_deg = 180.0;
  MeshLimits limits;
};

/// A mesh ready to intersect: positions by vertex, and per triangle corner
/// (3 t + k) the shading normal and the texture coordinates.
struct TriangleMesh {
  std::vector<Vec3<double>> P;
  std::vector<std::array<std::uint32_t, 3>> tris;
  std::vector<Vec3<double>> corner_N;            ///< unit, 3 per triangle
  std::vector<std::array<double, 2>> corner_st;  ///< 3 per triangle; empty without UVs
  std::vector<Vec3<double>> face_N;              ///< unit geometric normal (0 if zero area)
  bool file_normals = false;                     ///< the normals came from the file
  bool has_st = false;
  /// What the loader noticed (dropped faces, zero-area ones, non-manifold
  /// edges, computed normals): for the render's warnings.
  std::vector<std::string> notes;
  std::uint64_t bytes() const;
  std::size_t triangles() const { return tris.size(); }
};

/// Reads a model from its bytes; `name` (the scene's file name, whose
/// extension .obj or .ply picks the reader) is what errors name. Throws
/// std::runtime_error ("models/rock.obj: ...") when the file is empty, too
/// large, of another format, malformed, declares more elements than it can
/// hold, has a vertex that is not finite, no triangle, or makes the
/// importer fail or crash.
std::shared_ptr<const TriangleMesh> load_mesh(const std::string& bytes, const std::string& name,
                                              const MeshOptions& opt = {});
/// The same from a file.
std::shared_ptr<const TriangleMesh> load_mesh_file(const std::string& path, const std::string& name,
                                                   const MeshOptions& opt = {});

/// Loaded models by file (path, size, modification time, crease angle and
/// name), least recently used first out past a byte budget: a worker reads
/// a model once for all the jobs and frames that name it. Thread safe.
class MeshCache {
 public:
  explicit MeshCache(std::uint64_t budget_bytes = std::uint64_t{2} << 30) : budget_(budget_bytes) {}
  std::shared_ptr<const TriangleMesh> get(const std::string& path, const std::string& name,
                                          const MeshOptions& opt = {});
  /// The worker's and the CLI's cache.
  static MeshCache& process();
  std::uint64_t loads() const;

 private:
  struct Entry {
    std::string key;
    std::shared_ptr<const TriangleMesh> mesh;
  };
  mutable std::mutex mu_;
  std::list<Entry> lru_;  ///< most recent first
  std::unordered_map<std::string, std::list<Entry>::iterator> by_key_;
  std::uint64_t budget_, bytes_ = 0, loads_ = 0;
};

/// Triangle t's base surface: a geo::ShapeParams of type kTriangle (the
/// square (u, v) folded onto the triangle, docs/render.md).
geo::ShapeParams triangle_shape(const TriangleMesh& m, std::size_t t);

}  // namespace relief::render
