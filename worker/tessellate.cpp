// The tessellation baseline (tessellate.h): grid sampling, the triangles,
// and the interpolation of a triangle hit. Its images are compared bit for
// bit, so the float/double mix of the interpolation is deliberate.
#include "worker/tessellate.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "shaders/tape/eval.h"
#include "worker/mesh.h"
#include "worker/vector_math.h"

namespace relief::render {
namespace {

/// A vertex normal further than this from its triangle's normal marks a
/// crease: cos 60 degrees.
constexpr double kCreaseCosine = 0.5;
/// Grid rows per sampling task: enough work to amortize an evaluator's
/// construction, small enough to balance the threads.
constexpr int kRowsPerTask = 8;

/// The hit tape's P and N (object space) at (u, v) of `shape` (du and dv are
/// the tape's constant shading::kFilterWidth, as in the direct render,
/// whatever n).
struct Sample {
  Vec3<double> P, N;
};
Sample sample(tape::Evaluator<Dual>& ev, const geo::GlobalInputs& inputs,
              const geo::ShapeParams& shape, const std::vector<tape::Reg>& P,
              const std::vector<tape::Reg>& N, double u, double v) {
  Dual du = Dual::variable(u, 0), dv = Dual::variable(v, 1);
  auto sp = geo::evaluate(shape, du, dv);
  geo::bind_globals(ev, inputs, sp, du, dv, {0, 0, 0});
  ev.run();
  return {{ev.reg(P[0]).v, ev.reg(P[1]).v, ev.reg(P[2]).v},
          {ev.reg(N[0]).v, ev.reg(N[1]).v, ev.reg(N[2]).v}};
}

/// Vertex i: P and the unit N in world space, (a, b) as its "uvs".
void store_vertex(TessellatedSurface& out, std::size_t i, const Transform& to_world,
                  const Vec3<double>& p_object, const Vec3<double>& n_object, double a, double b) {
  Vec3<double> p = to_world.point(p_object);
  Vec3<double> nn = unit_or_zero(to_world.normal(n_object));
  for (int c = 0; c < 3; ++c) {
    out.mesh.xyz[3 * i + c] = static_cast<float>(p[c]);
    out.normals[3 * i + c] = static_cast<float>(nn[c]);
  }
  out.uvs[2 * i] = static_cast<float>(a);
  out.uvs[2 * i + 1] = static_cast<float>(b);
}

/// Vertices (j, k) of the grid, k fastest: (u, v) = (k / n, j / n). Rows
/// are sampled in parallel on up to `threads` threads, each with its own
/// evaluator; every vertex is computed alone into its own slots, so the
/// mesh is the same for any thread count.
void sample_vertices(const geo::ShapeParams& shape, const shading::CompiledShader& displacement,
                     const Transform& to_world, int n, int threads, TessellatedSurface& out) {
  // Names are resolved once per surface, not per vertex: the name-resolving
  // bind_globals builds a GlobalInputs (some 30 strings) on every call,
  // which was a third of a tessellated render.
  const geo::GlobalInputs inputs(displacement.hit);
  const auto& P = *displacement.hit.find_output("P");
  const auto& N = *displacement.hit.find_output("N");
  const std::size_t vertices = static_cast<std::size_t>(n + 1) * (n + 1);
  out.mesh.xyz.resize(3 * vertices);
  out.normals.resize(3 * vertices);
  out.uvs.resize(2 * vertices);
  auto rows = [&](const tbb::blocked_range<int>& r) {
    tape::Evaluator<Dual> ev(displacement.hit);
    for (int j = r.begin(); j != r.end(); ++j)
      for (int k = 0; k <= n; ++k) {
        const std::size_t i = static_cast<std::size_t>(j) * (n + 1) + k;
        double u = double(k) / n, v = double(j) / n;
        Sample p = sample(ev, inputs, shape, P, N, u, v);
        store_vertex(out, i, to_world, p.P, p.N, u, v);
      }
  };
  tbb::task_arena arena(std::max(1, threads));
  arena.execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, n + 1, kRowsPerTask), rows); });
}

/// Two triangles per grid cell, both counter-clockwise in (u, v).
void grid_triangles(int n, std::vector<unsigned>& indices) {
  indices.reserve(static_cast<std::size_t>(6) * n * n);
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < n; ++k) {
      unsigned a = j * (n + 1) + k, b = a + 1, c = a + (n + 1), e = c + 1;
      indices.insert(indices.end(), {a, b, e, a, e, c});
    }
}

}  // namespace

namespace {
/// The most vertices a mesh's tessellation may have (12 bytes each, and
/// Embree's 32-bit indices).
constexpr double kMaxMeshVertices = double(1u << 30);
/// Mesh triangles per sampling task.
constexpr std::size_t kTrianglesPerTask = 16;
/// The vertex of lattice point (i, j) (i + j <= n) in its triangle's block.
std::size_t lattice_index(int n, int i, int j) {
  return static_cast<std::size_t>(j) * (n + 1) - static_cast<std::size_t>(j) * (j - 1) / 2 + i;
}
}  // namespace

TessellatedSurface tessellate_mesh(const TriangleMesh& mesh,
                                   const shading::CompiledShader& displacement,
                                   const Transform& to_world, int n, int threads) {
  TessellatedSurface out;
  const geo::GlobalInputs inputs(displacement.hit);
  const auto& P = *displacement.hit.find_output("P");
  const auto& N = *displacement.hit.find_output("N");
  const std::size_t per = static_cast<std::size_t>(n + 1) * (n + 2) / 2;
  const std::size_t nt = mesh.triangles();
  if (static_cast<double>(per) * nt > kMaxMeshVertices)
    throw std::runtime_error(
        "tessellation: " + std::to_string(n) + " x " + std::to_string(n) +
        " triangles for each of " + std::to_string(nt) + " mesh triangles is over the limit of " +
        std::to_string(static_cast<std::uint64_t>(kMaxMeshVertices)) + " vertices");
  out.mesh.xyz.resize(3 * per * nt);
  out.normals.resize(3 * per * nt);
  out.uvs.resize(2 * per * nt);
  auto tris = [&](const tbb::blocked_range<std::size_t>& range) {
    tape::Evaluator<Dual> ev(displacement.hit);
    for (std::size_t t = range.begin(); t != range.end(); ++t) {
      const geo::ShapeParams shape = triangle_shape(mesh, t);
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i + j <= n; ++i) {
          const std::size_t vi = t * per + lattice_index(n, i, j);
          double b1 = double(i) / n, b2 = double(j) / n, u = b1 + b2;
          double v = u > 0 ? b2 / u : 0.0;
          Sample p = sample(ev, inputs, shape, P, N, u, v);
          // At the corner A the fold's dP/dv vanishes: the normal a hair inside.
          if (u < geo::kFoldCornerU) p.N = sample(ev, inputs, shape, P, N, geo::kFoldCornerU, v).N;
          store_vertex(out, vi, to_world, p.P, p.N, b1, b2);
        }
    }
  };
  tbb::task_arena arena(std::max(1, threads));
  arena.execute(
      [&] { tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, kTrianglesPerTask), tris); });
  out.mesh.indices.reserve(3 * static_cast<std::size_t>(n) * n * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const auto base = static_cast<unsigned>(t * per);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i + j < n; ++i) {
        unsigned a = base + lattice_index(n, i, j), b = base + lattice_index(n, i + 1, j),
                 c = base + lattice_index(n, i, j + 1);
        out.mesh.indices.insert(out.mesh.indices.end(), {a, b, c});
        if (i + j + 1 < n) {
          unsigned e = base + lattice_index(n, i + 1, j + 1);
          out.mesh.indices.insert(out.mesh.indices.end(), {b, e, c});
        }
      }
  }
  return out;
}

TessellatedSurface tessellate(const geo::ShapeParams& shape,
                              const shading::CompiledShader& displacement,
                              const Transform& to_world, int n, int threads) {
  TessellatedSurface out;
  sample_vertices(shape, displacement, to_world, n, threads, out);
  grid_triangles(n, out.mesh.indices);
  return out;
}

Hit TessellatedSurface::hit(double t, unsigned prim, float b1, float b2) const {
  const unsigned* tri = &mesh.indices[3 * prim];
  double w0 = 1.0 - b1 - b2;
  Hit h;
  h.t = t;
  h.u = w0 * uvs[2 * tri[0]] + b1 * uvs[2 * tri[1]] + b2 * uvs[2 * tri[2]];
  h.v = w0 * uvs[2 * tri[0] + 1] + b1 * uvs[2 * tri[1] + 1] + b2 * uvs[2 * tri[2] + 1];
  h.prim = prim;
  h.b1 = b1;
  h.b2 = b2;
  return h;
}

/// The vertices' exact normals, interpolated, unless one of them is more
/// than 60 degrees from the triangle's own normal (a crease: a triangle
/// spanning a jump, whose vertices carry the normals of the two sides);
/// there the face normal is taken, as a mesh's crease angle does.
Vec3<double> TessellatedSurface::shading_normal(const Hit& hit) const {
  const unsigned* tri = &mesh.indices[3 * hit.prim];
  double w0 = 1.0 - hit.b1 - hit.b2;
  Vec3<double> interpolated;
  for (int c = 0; c < 3; ++c) {
    interpolated[c] = w0 * normals[3 * tri[0] + c] + hit.b1 * normals[3 * tri[1] + c] +
                      hit.b2 * normals[3 * tri[2] + c];
  }
  auto vertex = [&](int corner) { return vec3_of(&mesh.xyz[3 * tri[corner]]); };
  Vec3<double> face = cross(vertex(1) - vertex(0), vertex(2) - vertex(0));
  double face_length = std::sqrt(dot(face, face));
  bool crease = false;
  for (int corner = 0; corner < 3 && face_length > 0; ++corner) {
    Vec3<double> n = vec3_of(&normals[3 * tri[corner]]);
    double n_length = std::sqrt(dot(n, n));
    crease |= n_length > 0 && std::fabs(dot(face, n)) < kCreaseCosine * face_length * n_length;
  }
  return crease ? face : interpolated;
}

}  // namespace relief::render
