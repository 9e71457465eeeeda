// relief render: determinism across threads and crops, depth of an
// undisplaced sphere, and EXR output with the contract channels.
#include "worker/render.h"

#include <gtest/gtest.h>
#include <algorithm>

#include <OpenImageIO/imageio.h>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "proto/test_scenes.h"
#include "worker/camera.h"

namespace relief::render {
namespace {

using scene::test_scenes::small_scene;

TEST(Render, BitIdenticalForAnyThreadCountAndCrop) {
  scene::Scene s = small_scene("displacement d() { P += 0.1 * snoise(P * 4) * normalize(N); }");
  RenderStats st;
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  Image a = render(s, one, st), b = render(s, two, st);
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  int covered = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x) covered += a.at(x, y)[3] > 0;
  EXPECT_GT(covered, 300);  // identical images must not be empty ones
  EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)), 0);
  // Crops assembled together equal the full render.
  Image l = render(s, two, st, Region{0, 0, 20, 40}), r = render(s, two, st, Region{20, 0, 48, 40});
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x) {
      const float* want = a.at(x, y);
      const float* got = x < 20 ? l.at(x, y) : r.at(x - 20, y);
      EXPECT_EQ(std::memcmp(want, got, Image::kChannels * sizeof(float)), 0) << x << "," << y;
    }
}

TEST(Render, OneRendererManyTilesInAnyOrderEqualsTheFullRender) {
  // What a farm worker does: one Renderer per job, tiles in any order, its
  // threads' state carried from tile to tile.
  scene::Scene s = small_scene("displacement d() { P += 0.1 * snoise(P * 4) * normalize(N); }");
  RenderStats st;
  RenderOptions o;
  o.threads = 2;
  Image full = render(s, o, st);
  Renderer r(s, o);
  const int t = 16;
  std::vector<std::array<int, 4>> tiles;
  for (int y = 0; y < 40; y += t)
    for (int x = 0; x < 48; x += t)
      tiles.push_back({x, y, std::min(x + t, 48), std::min(y + t, 40)});
  std::reverse(tiles.begin(), tiles.end());
  for (const auto& c : tiles) {
    RenderStats ts;
    Image img = r.render(c, ts);
    EXPECT_GT(ts.rays, 0u);
    for (int y = c[1]; y < c[3]; ++y)
      for (int x = c[0]; x < c[2]; ++x)
        ASSERT_EQ(std::memcmp(full.at(x, y), img.at(x - c[0], y - c[1]),
                              Image::kChannels * sizeof(float)),
                  0)
            << x << "," << y;
  }
  std::atomic<bool> stop{true};
  EXPECT_THROW(r.render(std::nullopt, st, {}, &stop), Cancelled);
}

/// The sphere's depth at every pixel; `exact_share` of the hits within 1e-5
/// relative, the rest within a box diagonal of half a pixel footprint.
void check_sphere_depth(const scene::Scene& s, double exact_share) {
  RenderStats st;
  Image img = render(s, RenderOptions{}, st);
  // The centre ray (between pixels 23 and 24 horizontally) -- use pixel (24, 20)
  // and compare with the analytic distance along the view axis.
  const scene::Camera& c = s.camera;
  double len = std::sqrt(13.0);
  double f[3] = {0, 3 / len, -2 / len};
  double right[3] = {1, 0, 0};
  double up[3] = {f[1] * right[2] - f[2] * right[1], f[2] * right[0] - f[0] * right[2],
                  f[0] * right[1] - f[1] * right[0]};
  up[0] = -up[0];
  up[1] = -up[1];
  up[2] = -up[2];
  double px = 2 * std::tan(c.fov_deg * M_PI / 360) / 40;
  int hits = 0, exact = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x) {
      double nx = (x + 0.5 - 24) * px, ny = -(y + 0.5 - 20) * px;
      double d[3], o[3] = {0, -3, 2};
      for (int k = 0; k < 3; ++k) d[k] = f[k] + right[k] * nx + up[k] * ny;
      // |o + t d|^2 = 1
      double A = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      double B = 2 * (o[0] * d[0] + o[1] * d[1] + o[2] * d[2]);
      double C = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - 1;
      double disc = B * B - 4 * A * C;
      const float* p = img.at(x, y);
      if (disc < 1e-3) continue;  // away from the silhouette
      double t = (-B - std::sqrt(disc)) / (2 * A);
      ASSERT_GT(p[3], 0.0f) << x << "," << y;
      // Z is the depth along the view axis (|f| = 1, and d.f = 1). Where
      // Newton refines, it is exact; where it cannot (near the pole, where
      // the parameterization is singular) the hit is the box's, within the
      // tolerance of half a pixel footprint. Analytic intersection of
      // undisplaced objects (issue 4) will make every pixel exact.
      // A box hit is the entry of a box at most that wide: along the ray it
      // errs by at most the box diagonal, sqrt(3) times its width.
      double tol = std::sqrt(3.0) * 0.5 * px * t * std::sqrt(A) + 1e-9;
      EXPECT_NEAR(p[4], t, tol) << x << "," << y;
      exact += std::fabs(p[4] - t) < 1e-5 * t;
      ++hits;
    }
  EXPECT_GT(hits, 200);
  EXPECT_GE(exact, hits * exact_share);
  // A miss has Z = +inf and A = 0.
  EXPECT_EQ(img.at(0, 0)[3], 0.0f);
  EXPECT_TRUE(std::isinf(img.at(0, 0)[4]));
}

TEST(Render, UndisplacedSphereDepthIsAnalytic) {
  // No displacement shader: the exact analytic intersection.
  std::vector<scene::Error> errs;
  auto s = scene::parse_scene(R"({
    "camera": {"eye": [0, -3, 2], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40,
               "width": 48, "height": 40},
    "render": {"tile": 8},
    "objects": [{"shape": {"type": "sphere", "radius": 1}}]})",
                              "", errs);
  ASSERT_TRUE(s);
  check_sphere_depth(*s, 1.0);
}

TEST(Render, NoShadowRayForALightTheSurfaceShaderDoesNotRead) {
  // A constant surface shader reads no light: its shadow rays would answer
  // nobody, so none is traced, and the image equals the one without shadows.
  auto scene_with = [](const char* surface, bool shadows) {
    std::vector<scene::Error> errs;
    auto s = scene::parse_scene(std::string(R"({
      "camera": {"eye": [0, -3, 2], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40,
                 "width": 32, "height": 32},
      "render": {"tile": 8, "shadows": )") +
                                    (shadows ? "true" : "false") + R"(},
      "shaders": {"d": {"source": "displacement d() { P += 0.05 * snoise(P * 4) * normalize(N); }"},
                  "s": {"source": ")" +
                                    surface + R"("}},
      "lights": [{"type": "distant", "from": [1, -1, 2], "to": [0, 0, 0]}],
      "objects": [{"shape": {"type": "sphere", "radius": 1}, "displacement": {"shader": "d"},
                   "surface": {"shader": "s"}}]})",
                                "", errs);
    EXPECT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
    return *s;
  };
  const char* constant = "surface c() { Oi = Os; Ci = Os * Cs * 0.5; }";
  const char* diffuse =
      "surface m() { normal Nf = faceforward(normalize(N), I); Oi = Os; Ci = Os * diffuse(Nf); }";
  RenderStats on, off, lit;
  Image a = render(scene_with(constant, true), RenderOptions{}, on);
  Image b = render(scene_with(constant, false), RenderOptions{}, off);
  render(scene_with(diffuse, true), RenderOptions{}, lit);
  EXPECT_EQ(on.rays, off.rays);  // camera rays only
  EXPECT_EQ(off.rays, 32u * 32u);
  EXPECT_GT(lit.rays, on.rays + 100);  // the diffuse shader's lit pixels trace one each
  EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)), 0);
}

TEST(Render, DirectIntersectionOfAFlatDisplacementStaysWithinTolerance) {
  // The same sphere through the range machinery: Newton refines most pixels,
  // and the rest (near the pole, where the parameterization is singular)
  // stay within the tolerance.
  check_sphere_depth(small_scene("displacement d() { }"), 0.8);
}

TEST(Render, EveryObjectIsFoundThroughTheSceneBvh) {
  // Two displaced spheres whose root boxes are unbounded (normalize(N) over a
  // whole sphere meets the zero vector): the BVH boxes come from subcells.
  std::vector<scene::Error> errs;
  auto s = scene::parse_scene(R"({
    "camera": {"eye": [0, -6, 0], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40,
               "width": 60, "height": 30},
    "render": {"tile": 16},
    "shaders": {"d": {"source": "displacement d() { P += 0.1 * snoise(P * 3) * normalize(N); }"}},
    "objects": [
      {"shape": {"type": "sphere", "radius": 0.8}, "transform": {"translate": [-1.2, 0, 0]},
       "displacement": {"shader": "d"}},
      {"shape": {"type": "sphere", "radius": 0.8}, "transform": {"translate": [1.2, 0, 0]},
       "displacement": {"shader": "d"}}]})",
                              "", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  RenderStats st;
  Image img = render(*s, RenderOptions{}, st);
  // Sphere centres project to x = 30 -+ 1.2 / (6 * tan(20 deg)) * 15 px.
  double off = 1.2 / (6 * std::tan(20 * M_PI / 180)) * 15;
  EXPECT_EQ(img.at(static_cast<int>(30 - off), 15)[3], 1.0f);
  EXPECT_EQ(img.at(static_cast<int>(30 + off), 15)[3], 1.0f);
  EXPECT_EQ(img.at(30, 15)[3], 0.0f);  // the gap between them
  EXPECT_GT(st.geometry_bytes, 0u);    // Embree's BVH, by its memory monitor
}

TEST(Render, TrianglesAndAnalyticObjectsKeepTheClosestHit) {
  // Tessellated, the displaced sphere is triangles while the undisplaced
  // patch behind it stays analytic (a user geometry): the closest hit must
  // win whichever of the two Embree visits first. (The patch used to cover
  // the sphere when the triangle was found first.) The patch is bent so that
  // its box starts in front of the sphere while its surface lies behind it:
  // Embree cannot cull its box by the triangle's distance, and must call it.
  // A second analytic object (the flat wall) puts the patch in a BVH node.
  std::vector<scene::Error> errs;
  auto s = scene::parse_scene(R"({
    "camera": {"eye": [0, -6, 1], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40,
               "width": 48, "height": 40},
    "render": {"tile": 8, "shadows": false},
    "shaders": {"d": {"source": "displacement d() { P += 0.02 * snoise(P * 3) * normalize(N); }"}},
    "objects": [
      {"shape": {"type": "patch", "P": [[-6, 3, -6], [6, 3, -6], [-6, 3, 6], [6, -3, 6]]}},
      {"shape": {"type": "patch", "P": [[-9, 8, -9], [9, 8, -9], [-9, 8, 9], [9, 8, 9]]}},
      {"shape": {"type": "sphere", "radius": 1}, "displacement": {"shader": "d"}}]})",
                              "", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  RenderStats st;
  Image direct = render(*s, RenderOptions{}, st);
  s->render.geometry = "tessellate";
  s->render.tessellation = 128;
  Image tess = render(*s, RenderOptions{}, st);
  // The sphere is 5 to 7 units away, the patch 7 or more: check the pixels
  // inside the sphere's silhouette (they and their 4 neighbours on it).
  auto on_sphere = [&](int x, int y) { return direct.at(x, y)[4] < 6.5f; };
  int inside = 0;
  for (int y = 1; y < 39; ++y)
    for (int x = 1; x < 47; ++x) {
      if (!on_sphere(x, y) || !on_sphere(x - 1, y) || !on_sphere(x + 1, y) ||
          !on_sphere(x, y - 1) || !on_sphere(x, y + 1))
        continue;
      ++inside;
      EXPECT_NEAR(tess.at(x, y)[4], direct.at(x, y)[4], 0.05) << x << "," << y;
    }
  EXPECT_GT(inside, 100);
}

/// Spikes of scenes/spikes.json (base radius 0.002 on a 10 x 10 lattice),
/// seen from straight above at 512 x 512: how many show at least one pixel
/// well above the ground, in a 6 x 6 crop around each apex.
int spikes_seen(const std::string& geometry) {
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/spikes.json", errs);
  EXPECT_TRUE(s);
  s->camera.eye = {0.5, 0.5, 10};
  s->camera.look_at = {0.5, 0.5, 0};
  s->camera.up = {0, 1, 0};
  s->camera.fov_deg = 2 * std::atan(0.05) * 180 / M_PI;  // the patch fills the image
  s->camera.width = s->camera.height = 512;
  s->render.geometry = geometry;
  s->render.tessellation = 256;
  s->render.shadows = false;
  int seen = 0;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      int cx = static_cast<int>((i + 0.5) / 10 * 512),
          cy = static_cast<int>((1 - (j + 0.5) / 10) * 512);
      RenderStats st;
      Image img = render(*s, RenderOptions{}, st, Region{cx - 3, cy - 3, cx + 3, cy + 3});
      bool up = false;
      for (int y = 0; y < 6; ++y)
        for (int x = 0; x < 6; ++x) up |= img.at(x, y)[4] < 10 - 0.1;  // Z: 10 on the ground
      seen += up;
    }
  return seen;
}

TEST(Render, DirectHitsEverySpikeAndTessellationMissesSome) {
  int direct = spikes_seen("direct"), tess = spikes_seen("tessellate");
  EXPECT_EQ(direct, 100);
  EXPECT_LT(tess, 100) << "the baseline finds every spike: the test no longer shows why "
                          "direct intersection exists";
  std::printf("[spikes] direct %d/100, tessellation 256: %d/100\n", direct, tess);
}

TEST(Render, NailWallIsWhereTheShaftIsInEveryRangeDomain) {
  // The wall rule must not fire on coarse cells: with interval bounds it once
  // drew the shaft as the square prism of their boxes, many footprints in
  // front of the round shaft. Every domain must put the wall where the
  // reduced-affine render puts it, within a footprint on average.
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/nail.json", errs);
  ASSERT_TRUE(s);
  s->camera.width = s->camera.height = 96;
  s->render.shadows = false;
  RenderStats st;
  Image ref = render(*s, RenderOptions{}, st);
  double fp = 2 * std::tan(s->camera.fov_deg * M_PI / 360) / 96;
  for (const char* dom : {"interval", "affine"}) {
    RenderOptions o;
    o.bounds = dom;
    Image img = render(*s, o, st);
    double sum = 0;
    int both = 0;
    for (int y = 0; y < 96; ++y)
      for (int x = 0; x < 96; ++x) {
        const float* a = img.at(x, y);
        const float* b = ref.at(x, y);
        if (a[3] > 0 && b[3] > 0) {
          sum += std::fabs(double(a[4]) - b[4]) / (fp * b[4]);
          ++both;
        }
      }
    ASSERT_GT(both, 1000) << dom;
    EXPECT_LT(sum / both, 0.5) << dom << ": mean depth difference in footprints";
  }
}

TEST(Render, NailShaftIsAClosedWall) {
  // The nail's shaft is a jump of the displacement (a discontinuous if on the
  // radius): it must render as a solid wall, with no holes along its height.
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/nail.json", errs);
  ASSERT_TRUE(s);
  s->camera.width = s->camera.height = 128;
  const Region shaft_rows{0, 30, 128, 60};  // rows of shaft against the background
  RenderStats st;
  Image img = render(*s, RenderOptions{}, st, shaft_rows);
  for (int y = 0; y < img.height; ++y) {
    int runs = 0, width = 0;
    bool in = false;
    for (int x = 0; x < img.width; ++x) {
      bool hit = img.at(x, y)[3] > 0;
      if (hit && !in) ++runs;
      width += hit;
      in = hit;
    }
    EXPECT_EQ(runs, 1) << "row " << 30 + y << ": the shaft has a hole or is missing";
    EXPECT_GE(width, 3) << "row " << 30 + y;
  }
}

TEST(Render, NailWallShadesWithTheWallsNormal) {
  // A wall hit takes the normal of the wall, horizontal and radial on the
  // nail's shaft, not the normal of the surface on either side of the jump
  // (the head's vertical one, or the tip's cone): at a fine tolerance the
  // shaft once came out flat, lit like the head.
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/nail.json", errs);
  ASSERT_TRUE(s);
  s->camera.width = s->camera.height = 128;
  s->render.shadows = false;
  for (double tol : {0.1, 0.5}) {
    for (const char* dom : {"reduced-affine", "interval"}) {
      RenderOptions o;
      o.bounds = dom;
      o.tolerance_px = tol;
      const Region shaft_middle{0, 40, 128, 55};
      RenderStats st;
      Image img = render(*s, o, st, shaft_middle);
      int hits = 0;
      for (int y = 0; y < img.height; ++y) {
        double amin = 1e9, amax = -1e9;
        for (int x = 0; x < img.width; ++x) {
          const float* p = img.at(x, y);
          if (p[3] == 0) continue;
          ++hits;
          EXPECT_LT(std::fabs(p[7]), 0.05) << dom << " " << tol << " at " << x << "," << 40 + y;
          double a = std::atan2(p[6], p[5]);
          amin = std::min(amin, a);
          amax = std::max(amax, a);
        }
        // Round: the normal turns across the shaft, by well over 60 degrees.
        EXPECT_GT(amax - amin, M_PI / 3) << dom << " " << tol << " row " << 40 + y;
      }
      EXPECT_GT(hits, 40);
    }
  }
}

TEST(Render, TessellatedWallTakesItsTrianglesNormal) {
  // The tessellation baseline: a triangle spanning the nail's jump has
  // vertices with the normals of the two sides (vertical, and the tip's
  // cone); interpolated, they lit the shaft like the head. Past a 60-degree
  // crease the triangle's own normal is taken, horizontal on the shaft.
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/nail.json", errs);
  ASSERT_TRUE(s);
  s->camera.width = s->camera.height = 128;
  s->render.shadows = false;
  s->render.geometry = "tessellate";
  s->render.tessellation = 512;
  const Region shaft_middle{0, 40, 128, 55};
  RenderStats st;
  Image img = render(*s, RenderOptions{}, st, shaft_middle);
  int hits = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const float* p = img.at(x, y);
      if (p[3] == 0) continue;
      ++hits;
      EXPECT_LT(std::fabs(p[7]), 0.05) << x << "," << 40 + y;
    }
  EXPECT_GT(hits, 40);
}

/// h(u, v) of the height-field scene below, written again here on purpose:
/// the reference must not share code with the renderer.
double field(double x, double y) { return 0.12 * std::sin(9 * x) * std::cos(7 * y) + 0.04; }

TEST(Render, HeightFieldDepthMatchesARayMarchedReferenceOnEveryPixel) {
  std::vector<scene::Error> errs;
  auto s = scene::parse_scene(R"({
    "camera": {"eye": [0.5, -0.9, 1.1], "look_at": [0.5, 0.5, 0], "up": [0, 0, 1], "fov_deg": 45,
               "width": 40, "height": 40},
    "render": {"tile": 8, "shadows": false},
    "shaders": {"hf": {"source": "displacement hf() { P += (0.12 * sin(9 * u) * cos(7 * v) + 0.04) * N; }"}},
    "objects": [{"shape": {"type": "patch", "P": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]},
                 "displacement": {"shader": "hf"}}]})",
                              "", errs);
  ASSERT_TRUE(s);
  RenderStats st;
  Image img = render(*s, RenderOptions{}, st);
  const scene::Camera& c = s->camera;
  double f[3] = {0, 1.4, -1.1};
  double fl = std::sqrt(1.4 * 1.4 + 1.1 * 1.1);
  for (double& x : f) x /= fl;
  double right[3] = {1, 0, 0};  // f x up, normalized: (f1*1 - f2*0, ...) = (1.4/fl, ...)
  double rl = 1.0;
  // right = f x (0,0,1) = (f1, -f0, 0) normalized
  right[0] = f[1];
  right[1] = -f[0];
  right[2] = 0;
  rl = std::sqrt(right[0] * right[0] + right[1] * right[1]);
  for (double& x : right) x /= rl;
  double up[3] = {right[1] * f[2] - right[2] * f[1], right[2] * f[0] - right[0] * f[2],
                  right[0] * f[1] - right[1] * f[0]};
  double px = 2 * std::tan(c.fov_deg * M_PI / 360) / 40;
  int compared = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) {
      double nx = (x + 0.5 - 20) * px, ny = -(y + 0.5 - 20) * px;
      double d[3];
      for (int k = 0; k < 3; ++k) d[k] = f[k] + right[k] * nx + up[k] * ny;
      const double o[3] = {0.5, -0.9, 1.1};
      // Dense marching with bisection.
      auto g = [&](double t, bool& in) {
        double p[3] = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
        in = p[0] >= 0 && p[0] <= 1 && p[1] >= 0 && p[1] <= 1;
        return p[2] - field(std::clamp(p[0], 0.0, 1.0), std::clamp(p[1], 0.0, 1.0));
      };
      std::optional<double> ref;
      bool in0;
      double t0 = 0.2, g0 = g(t0, in0);
      for (double t = t0 + 2e-4; t < 4; t += 2e-4) {
        bool in;
        double gt = g(t, in);
        if (in && in0 && (gt <= 0) != (g0 <= 0)) {
          double a = t - 2e-4, b = t;
          for (int i = 0; i < 50; ++i) {
            double m = 0.5 * (a + b);
            bool im;
            ((g(m, im) <= 0) == (g0 <= 0) ? a : b) = m;
          }
          ref = 0.5 * (a + b);
          break;
        }
        g0 = gt;
        in0 = in;
      }
      const float* p = img.at(x, y);
      if (!ref) continue;
      // Skip the patch's outline, where a pixel straddles the edge.
      double hx = o[0] + *ref * d[0], hy = o[1] + *ref * d[1];
      if (hx < 0.02 || hx > 0.98 || hy < 0.02 || hy > 0.98) continue;
      ASSERT_GT(p[3], 0.0f) << "pixel " << x << "," << y << " misses a hit the reference finds";
      double dl = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      double tol = std::sqrt(3.0) * 0.5 * px * *ref * dl;
      // Silhouettes: a ray that grazes a crest within the tolerance before
      // its hit may be reported there (hit against miss is decided to
      // tolerance_px), so such pixels are not compared.
      double clearance = 1e9;
      for (double t = 0.2; t < *ref - 4 * tol / dl; t += 2e-4) {
        bool in;
        double gt = g(t, in);
        if (in) clearance = std::min(clearance, gt);
      }
      if (clearance < 2 * tol) continue;
      EXPECT_NEAR(p[4], *ref, tol + 1e-5) << x << "," << y;  // Z = t, as d.f = 1
      ++compared;
    }
  EXPECT_GT(compared, 300);
}

TEST(Render, UfoDomesFootIsHitWhereTheRayFirstMeetsIt) {
  // At 512 x 512, row 162 crosses the foot of ufo's dome, where sqrt gives
  // the profile an unbounded slope and the if a flagged (small) jump. Its
  // cells once looked like spurious walls: the samples' spread was small
  // against the bound, Newton did not converge on the steep foot, and the
  // cells were dropped, so 18 rays went on to the saucer's far side, 299
  // footprints behind. The reference here is independent of the renderer:
  // the ray marched in steps of 1e-5 through ufo's profile, a function of
  // the sphere's t alone (P = (1 + h(t)) N on the unit sphere).
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/ufo.json", errs);
  ASSERT_TRUE(s);
  s->camera.width = s->camera.height = 512;
  s->render.shadows = false;
  const int y = 162, x0 = 240, x1 = 272;
  RenderStats st;
  Image img = render(*s, RenderOptions{}, st, Region{x0, y, x1, y + 1});
  auto smooth = [](double a, double b, double x) {
    double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
    return t * t * (3 - 2 * t);
  };
  auto profile = [&](double t) {  // ufo.sl with its defaults
    double d = std::fabs(t - 0.5);
    double h = -0.45 * smooth(0.05, 0.5, d) + 0.3 * (1 - smooth(0, 0.06, d));
    if (t > 0.82) {
      double x = (t - 0.82) / (1 - 0.82);
      h += 0.35 * std::sqrt(x * (2 - x));
    } else {
      h -= 0.008 * std::fabs(std::sin(80 * t)) * smooth(0.06, 0.12, d);
    }
    return h;
  };
  Camera camera(s->camera, 1);
  for (int x = x0; x < x1; ++x) {
    WorldRay ray = camera.primary(x, y, 0);
    double t_ref = std::nan("");
    for (double t = 2.5; t < 6.0; t += 1e-5) {
      Vec3<double> p = ray.origin + ray.dir * t;
      double len = length(p);
      double sphere_t = (std::asin(std::clamp(p.z / len, -1.0, 1.0)) + M_PI / 2) / M_PI;
      if (len < 1 + profile(sphere_t)) {
        t_ref = t;
        break;
      }
    }
    ASSERT_TRUE(std::isfinite(t_ref)) << x << ": the reference ray misses";
    const float* px = img.at(x - x0, 0);
    ASSERT_GT(px[3], 0) << x << ": no hit";
    double z_ref = camera.depth(t_ref, ray.dir);
    double footprint = camera.footprint_at(t_ref, ray.dir);
    EXPECT_LE(std::fabs(px[4] - z_ref), footprint)
        << x << ": depth " << px[4] << " against " << z_ref << " (" << (px[4] - z_ref) / footprint
        << " footprints)";
  }
}

TEST(Render, ExrHasTheContractChannels) {
  scene::Scene s = small_scene("displacement d() { }");
  RenderStats st;
  Image img = render(s, RenderOptions{}, st);
  std::string path = ::testing::TempDir() + "/relief_render_test.exr";
  image::write_exr(img, path);
  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in);
  const OIIO::ImageSpec& spec = in->spec();
  EXPECT_EQ(spec.width, 48);
  EXPECT_EQ(spec.height, 40);
  std::vector<std::string> want = {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "cost"};
  for (const std::string& c : want) EXPECT_GE(spec.channelindex(c), 0) << c;
  EXPECT_GT(st.range_evals, 0u);
  EXPECT_GT(st.rays, 0u);
}

}  // namespace
}  // namespace relief::render
