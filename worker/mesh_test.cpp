// Triangle meshes: loading (OBJ and PLY, ASCII and binary, normals computed
// with the crease rule), bad models refused with their name, the folded
// square of a triangle, sound range bounds over its cells, no cracks on a
// closed displaced mesh (and the test finds them when the normals are the
// faces'), and a mesh scene's render bit-identical for any thread count.
#include "worker/mesh.h"

#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "shaders/lang/stock_library.h"
#include "worker/intersect.h"
#include "worker/render.h"

namespace relief::render {
namespace {

const std::string kModels = "/usr/share/assimp/models/";

shading::CompiledShader compile(const char* src) {
  lang::Diagnostics d;
  auto s = shading::compile_shader("t.sl", src, lang::stock_library(), d);
  EXPECT_TRUE(s) << d.to_string();
  return s ? *s : shading::CompiledShader{};
}

/// An icosphere of radius 1 (an icosahedron split `levels` times), as OBJ
/// text without normals: closed, every edge shared by two triangles.
std::string icosphere_obj(int levels) {
  const double g = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3<double>> v = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                                 {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                                 {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p = normalize(p);
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto middle = [&](int a, int b) {
      auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(normalize((v[a] + v[b]) * 0.5));
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> next;
    for (auto [a, b, c] : f) {
      int ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
      next.push_back({a, ab, ca});
      next.push_back({b, bc, ab});
      next.push_back({c, ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = next;
  }
  std::ostringstream o;
  o.precision(17);
  for (auto& p : v) o << "v " << p.x << " " << p.y << " " << p.z << "\n";
  for (auto [a, b, c] : f) o << "f " << a + 1 << " " << b + 1 << " " << c + 1 << "\n";
  return o.str();
}

TEST(Mesh, LoadsObjAndPlyAsciiAndBinary) {
  if (!std::filesystem::exists(kModels + "PLY/Wuson.ply")) GTEST_SKIP() << "no assimp-testmodels";
  auto w = load_mesh_file(kModels + "PLY/Wuson.ply", "Wuson.ply");
  EXPECT_EQ(w->triangles(), 3732u);
  EXPECT_TRUE(w->file_normals);
  EXPECT_TRUE(w->has_st);
  auto spider = load_mesh_file(kModels + "OBJ/spider.obj", "spider.obj");
  // 1368 faces, 56 of them with a repeated corner (segments): left out, said.
  EXPECT_EQ(spider->triangles(), 1312u);
  ASSERT_FALSE(spider->notes.empty());
  EXPECT_NE(spider->notes[0].find("56 triangles with a repeated corner"), std::string::npos)
      << spider->notes[0];
  auto ascii = load_mesh_file(kModels + "PLY/cube.ply", "cube.ply");
  auto binary = load_mesh_file(kModels + "PLY/cube_binary.ply", "cube_binary.ply");
  EXPECT_EQ(ascii->triangles(), 12u);
  EXPECT_EQ(binary->triangles(), ascii->triangles());
  for (const auto* m : {w.get(), spider.get(), ascii.get(), binary.get()})
    for (const auto& n : m->corner_N) EXPECT_NEAR(length(n), 1.0, 1e-9);
}

TEST(Mesh, ComputedNormalsAreSharedAtAVertexUnlessACreaseSplitsThem) {
  const std::string obj = icosphere_obj(1);
  auto smooth = load_mesh(obj, "ico.obj");
  EXPECT_FALSE(smooth->file_normals);
  EXPECT_FALSE(smooth->has_st);
  MeshOptions faceted;
  faceted.crease_angle_deg = 5;  // the icosphere's faces meet at ~20 degrees
  auto flat = load_mesh(obj, "ico.obj", faceted);
  ASSERT_EQ(smooth->triangles(), 80u);
  std::map<std::uint32_t, Vec3<double>> seen;
  for (std::size_t t = 0; t < smooth->triangles(); ++t)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t vi = smooth->tris[t][k];
      const Vec3<double>& n = smooth->corner_N[3 * t + k];
      auto [it, fresh] = seen.emplace(vi, n);
      if (!fresh) {
        EXPECT_EQ(std::memcmp(&it->second, &n, sizeof n), 0) << vi;
      }
      // On a sphere the smooth normal is close to the radial direction.
      EXPECT_GT(dot(n, normalize(smooth->P[vi])), 0.99);
      EXPECT_NEAR(length(flat->corner_N[3 * t + k] - flat->face_N[t]), 0.0, 1e-12);
    }
}

TEST(Mesh, BadModelsAreRefusedWithTheirNameAndNeverCrash) {
  std::vector<std::pair<std::string, std::string>> bad = {
      {"", "the file is empty"},
      {"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "vertex 1 is (nan"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "cannot read the model"},
      {"v 0 0 0\nv 1 0 0\nl 1 2\n", "cannot read the model"},
      {"v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "no triangle"},
  };
  for (const auto& [text, want] : bad) {
    try {
      load_mesh(text, "models/bad.obj");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("models/bad.obj: "), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
    }
  }
  // 10^8 faces declared in a few bytes; a body that makes Assimp's
  // triangulation assert (it aborts its process: the child's, not ours).
  std::string huge =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty "
      "float z\nelement face 100000000\nproperty list uchar int vertex_indices\nend_header\n0 0 "
      "0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_THROW(load_mesh(huge, "huge.ply"), std::runtime_error);
  std::string abort_ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float "
      "y\nproperty float z\nelement face 100000\nproperty list uchar int "
      "vertex_indices\nend_header\n" +
      std::string(100100, '\0');
  try {
    load_mesh(abort_ply, "abort.ply");
    ADD_FAILURE() << "accepted the aborting model";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("importer"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_mesh("v 0 0 0\n", "x.off"), std::runtime_error);
  EXPECT_THROW(load_mesh_file("/nonexistent/rock.obj", "rock.obj"), std::runtime_error);
  // Debian's invalid models: each refused (or, malformed2.obj, read anyway).
  if (std::filesystem::exists(kModels + "invalid"))
    for (const auto& e : std::filesystem::directory_iterator(kModels + "invalid")) {
      std::string name = e.path().filename().string();
      try {
        load_mesh_file(e.path().string(), name);
        EXPECT_EQ(name, "malformed2.obj");
      } catch (const std::runtime_error& err) {
        EXPECT_EQ(std::string(err.what()).rfind(name + ": ", 0), 0u) << err.what();
      }
    }
}

TEST(Mesh, ATrianglesFoldedSquareCoversItOnceWithBarycentricGlobals) {
  auto m = load_mesh("v 0 0 0\nv 2 0 0\nv 0 1 1\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n", "t.obj");
  geo::ShapeParams s = triangle_shape(*m, 0);
  auto at = [&](double u, double v) { return geo::evaluate(s, u, v); };
  EXPECT_EQ(length(at(0, 0.3).P - m->P[m->tris[0][0]]), 0.0);  // u = 0 is the corner A
  EXPECT_EQ(length(at(1, 0).P - m->P[m->tris[0][1]]), 0.0);
  EXPECT_EQ(length(at(1, 1).P - m->P[m->tris[0][2]]), 0.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(0, 1);
  for (int i = 0; i < 100; ++i) {
    double u = uni(rng), v = uni(rng);
    auto sp = at(u, v);
    // u, v are the barycentric coordinates of B and C; s, t interpolate.
    Vec3<double> want = m->P[m->tris[0][0]] * (1 - sp.bu - sp.bv) + m->P[m->tris[0][1]] * sp.bu +
                        m->P[m->tris[0][2]] * sp.bv;
    EXPECT_NEAR(length(sp.P - want), 0.0, 1e-14);
    EXPECT_NEAR(sp.bu + sp.bv, u, 1e-15);
    EXPECT_NEAR(sp.s, sp.bu, 1e-12);
    EXPECT_NEAR(sp.t, sp.bv, 1e-12);
    // The foot of a point over the base returns its (u, v) and height.
    std::array<double, 3> uvl;
    ASSERT_TRUE(geo::base_foot(s, sp.P + sp.N * 0.1, uvl));
    EXPECT_NEAR(uvl[0], u, 1e-9);
    EXPECT_NEAR(uvl[1], v, 1e-9);
    EXPECT_NEAR(uvl[2], 0.1, 1e-9);
  }
}

TEST(Mesh, RangeBoundsOfATrianglesCellsHoldItsDisplacedPoints) {
  auto sh = compile(
      "displacement bumps(float Km = 0.2) { P += Km * snoise(P * 5) * normalize(N); "
      "N = calculatenormal(P); }");
  auto m = load_mesh(icosphere_obj(1), "ico.obj");
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uni(0, 1);
  for (BoundsDomain dom :
       {BoundsDomain::kReducedAffine, BoundsDomain::kAffine, BoundsDomain::kInterval}) {
    DisplacedSurface s;
    s.shader = &sh;
    s.domain = dom;
    s.shape = triangle_shape(*m, 0);
    Intersector is(s);
    for (int c = 0; c < 60; ++c) {
      const unsigned t = static_cast<unsigned>(c % m->triangles());
      is.select(triangle_shape(*m, t), t);
      double w = std::pow(0.5, c % 6), u0 = uni(rng) * (1 - w), v0 = uni(rng) * (1 - w);
      Box b = is.bound(u0, u0 + w, v0, v0 + w);
      for (int k = 0; k < 40; ++k) {
        double u = u0 + w * uni(rng), v = v0 + w * uni(rng);
        if (k == 0) u = u0;  // the cell's edges, the fold's corner among them
        auto p = is.try_point(u, v);
        ASSERT_TRUE(p);
        for (int a = 0; a < 3; ++a) {
          EXPECT_LE(b.lo[a], (*p)[a]) << int(dom) << " " << t << " " << u << " " << v;
          EXPECT_GE(b.hi[a], (*p)[a]) << int(dom) << " " << t << " " << u << " " << v;
        }
      }
    }
  }
}

/// Rays from outside a closed displaced icosphere, aimed through its shared
/// edges and vertices at the centre: how many pass the surface (no hit
/// before the centre), over every triangle, each tested where its root box
/// meets the ray.
int rays_through(const TriangleMesh& m, const shading::CompiledShader& sh, int& rays) {
  DisplacedSurface s;
  s.shader = &sh;
  s.shape = triangle_shape(m, 0);
  Intersector is(s);
  std::vector<Box> boxes;
  for (std::size_t t = 0; t < m.triangles(); ++t) {
    is.select(triangle_shape(m, t), static_cast<unsigned>(t));
    boxes.push_back(is.bound(0, 1, 0, 1));
  }
  std::vector<Vec3<double>> targets;
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (const auto& tri : m.tris)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
      if (++edges[{std::min(a, b), std::max(a, b)}] != 1) continue;
      for (double f : {0.0, 0.3, 0.5}) targets.push_back(m.P[a] * (1 - f) + m.P[b] * f);
    }
  int passed = 0;
  rays = 0;
  for (const Vec3<double>& p : targets) {
    Ray r;
    r.d = normalize(p) * -1.0;
    r.o = normalize(p) * 3.0;
    r.footprint1 = 1e-3;
    double best = kUnlimitedT;
    for (std::size_t t = 0; t < m.triangles(); ++t) {
      double t0, t1;
      if (!slab(r, boxes[t], t0, t1)) continue;
      is.select(triangle_shape(m, t), static_cast<unsigned>(t));
      r.tmax = best;
      IntersectStats st;
      if (auto h = is.closest(r, st)) best = std::min(best, h->t);
    }
    ++rays;
    passed += !(best < 3.0);  // the centre is at t = 3
  }
  return passed;
}

TEST(Mesh, AClosedDisplacedMeshHasNoCracksAtItsSharedEdges) {
  // Outwards by 0 to Km along the normal: where two triangles displaced
  // their shared edge along different normals, a gap would open.
  auto sh = compile(
      "displacement bumps(float Km = 0.08) { P += Km * noise(P * 3) * normalize(N); "
      "N = calculatenormal(P); }");
  const std::string obj = icosphere_obj(2);
  int rays = 0;
  EXPECT_EQ(rays_through(*load_mesh(obj, "ico.obj"), sh, rays), 0);
  EXPECT_EQ(rays, 1440);  // 480 shared edges, 3 targets each (docs/render.md)
  // The test sees cracks: with each triangle's own face normal (a crease at
  // every edge) rays slip between the displaced faces.
  MeshOptions faceted;
  faceted.crease_angle_deg = 0;
  EXPECT_GT(rays_through(*load_mesh(obj, "ico.obj", faceted), sh, rays), 10);
}

TEST(Mesh, AMeshSceneRendersBitIdenticalForAnyThreadCount) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("relief-mesh-test-" + std::to_string(getpid()));
  fs::create_directories(dir / "models");
  { std::ofstream(dir / "models" / "ico.obj") << icosphere_obj(2); }
  const std::string json = R"({
    "camera": {"eye": [0, -4, 1], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40,
               "width": 40, "height": 32},
    "render": {"tile": 8},
    "shaders": {"bumps": {"source": "displacement bumps(float Km = 0.1) { P += Km * snoise(P * 4) * normalize(N); N = calculatenormal(P); }"}},
    "lights": [{"type": "distant", "from": [1, -2, 3], "to": [0, 0, 0]}],
    "objects": [{"shape": {"type": "mesh", "file": "models/ico.obj"},
                 "displacement": {"shader": "bumps"}}]})";
  std::vector<scene::Error> errors;
  auto s = scene::parse_scene(json, dir.string(), errors);
  ASSERT_TRUE(s) << (errors.empty() ? "" : errors[0].to_string());
  RenderStats st;
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const std::uint64_t loads = MeshCache::process().loads();
  Image a = render(*s, one, st), b = render(*s, two, st);
  EXPECT_EQ(MeshCache::process().loads(), loads + 1);  // read once for both renders
  int covered = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 40; ++x) covered += a.at(x, y)[3] > 0;
  EXPECT_GT(covered, 200);
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)), 0);
  // A farm job (no folder) never reads a path on the worker, absolute or not.
  {
    scene::Scene farm = *s;
    farm.base_dir.clear();
    farm.objects[0].shape.file = (dir / "models" / "ico.obj").string();
    try {
      Renderer r(farm, one);
      ADD_FAILURE() << "a farm job read a model from a path";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("a farm job names each model by its blob"),
                std::string::npos)
          << e.what();
    }
  }
  // A farm job's scene names the model by a blob it cannot have here.
  s->objects[0].shape.blob = std::string(64, 'a');
  s->objects[0].shape.bytes = 1;
  try {
    Renderer r(*s, one);
    ADD_FAILURE() << "rendered a blob it has no path for";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0].shape.file"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace relief::render
