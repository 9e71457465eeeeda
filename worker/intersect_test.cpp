// The direct intersector against independent references: analytic depth of
// undisplaced shapes, a ray-marched height field, and narrow spikes.
#include "worker/intersect.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "shaders/lang/stock_library.h"

namespace relief::render {
namespace {

shading::CompiledShader compile(const char* src) {
  lang::Diagnostics d;
  auto s = shading::compile_shader("t.sl", src, lang::stock_library(), d);
  EXPECT_TRUE(s) << d.to_string();
  return s ? *s : shading::CompiledShader{};
}

Ray down(double x, double y, double dx = 0.0, double dy = 0.0) {
  Ray r;
  r.o = {x, y, 5.0};
  r.d = {dx, dy, -1.0};
  r.footprint1 = 1e-4;
  return r;
}

TEST(Intersect, UndisplacedTiltedPatchMatchesAnalyticDepth) {
  auto sh = compile("displacement flat() { }");
  DisplacedSurface s;
  s.shader = &sh;
  s.shape.corners = {{{0, 0, 0}, {1, 0, 0.5}, {0, 1, 0}, {1, 1, 0.5}}};
  Intersector it(s);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> uni(-0.2, 1.2);
  int hits = 0;
  for (int i = 0; i < 200; ++i) {
    Ray r = down(uni(rng), uni(rng), 0.05, -0.03);
    // Plane z = x/2: oz + t dz = (ox + t dx)/2.
    double t = (0.5 * r.o[0] - r.o[2]) / (r.d[2] - 0.5 * r.d[0]);
    double x = r.o[0] + t * r.d[0], y = r.o[1] + t * r.d[1];
    bool inside = x >= 0 && x <= 1 && y >= 0 && y <= 1;
    IntersectStats st;
    auto h = it.closest(r, st);
    if (inside && x > 1e-3 && x < 1 - 1e-3 && y > 1e-3 && y < 1 - 1e-3) {
      ASSERT_TRUE(h) << x << " " << y;
      EXPECT_NEAR(h->t, t, 1e-6 * t);
      EXPECT_TRUE(h->refined);
      ++hits;
    } else if (!inside && (x < -1e-3 || x > 1 + 1e-3 || y < -1e-3 || y > 1 + 1e-3)) {
      EXPECT_FALSE(h) << x << " " << y;
    }
  }
  EXPECT_GT(hits, 80);
}

TEST(Intersect, ACellsBoundDoesNotDependOnWhatTheThreadEvaluatedBefore) {
  // Affine arithmetic names each rounding error by a fresh symbol from a
  // per-thread counter. The sphere's cell surface makes some before the
  // bounding tape runs, and the tape reset the counter at its start: its
  // symbols could then take the numbers of the surface's, which depend on the
  // evaluations before, and two independent errors would cancel as one. A
  // cell's box and model must come out the same whatever came before.
  auto sh = compile(
      "displacement d() { P += N * 0.05 * sin(9 * u) * cos(7 * v) + 0.02 * noise(P * 4); }");
  for (BoundsDomain dom : {BoundsDomain::kAffine, BoundsDomain::kReducedAffine}) {
    DisplacedSurface s;
    s.shader = &sh;
    s.shape.type = geo::ShapeParams::Type::kSphere;
    s.domain = dom;
    Intersector it(s);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> pick(0.0, 0.9);
    for (int i = 0; i < 50; ++i) {
      const double u0 = pick(rng), v0 = pick(rng), w = 0.1 / (1 + i % 7);
      LinearModel a, b;
      AffineSymbols::reset();  // as on a thread's first evaluation
      const CacheNode first = it.node(u0, u0 + w, v0, v0 + w, &a);
      // Other cells, larger and smaller, in between.
      for (int j = 1; j <= 3; ++j) it.node(0.05 * j, 0.05 * j + w * j, 0.1, 0.1 + w, nullptr);
      const CacheNode again = it.node(u0, u0 + w, v0, v0 + w, &b);
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(first.lo[k], again.lo[k]) << int(dom) << " cell " << i << " axis " << k;
        EXPECT_EQ(first.hi[k], again.hi[k]) << int(dom) << " cell " << i << " axis " << k;
        EXPECT_EQ(a.err[k], b.err[k]) << int(dom) << " cell " << i << " axis " << k;
      }
    }
  }
}

TEST(Intersect, UndisplacedSphereAndDiskMatchAnalyticDepth) {
  auto sh = compile("displacement flat() { }");
  for (auto type : {geo::ShapeParams::Type::kSphere, geo::ShapeParams::Type::kDisk}) {
    DisplacedSurface s;
    s.shader = &sh;
    s.shape.type = type;
    s.shape.height = 0.25;
    Intersector it(s);
    for (double x : {-0.6, -0.2, 0.0, 0.3, 0.7})
      for (double y : {-0.5, 0.1, 0.45}) {
        Ray r = down(x, y);
        IntersectStats st;
        auto h = it.closest(r, st);
        double want =
            type == geo::ShapeParams::Type::kDisk ? 5.0 - 0.25 : 5.0 - std::sqrt(1 - x * x - y * y);
        ASSERT_TRUE(h) << x << " " << y;
        EXPECT_NEAR(h->t, want, 1e-6 * want) << int(type) << " " << x << " " << y;
      }
  }
}

double height(double u, double v) { return 0.15 * std::sin(7 * u) * std::cos(5 * v) + 0.05; }

/// An independent reference: dense marching along the ray with bisection.
std::optional<double> march(const Ray& r) {
  auto f = [&](double t, bool& in) {
    double x = r.o[0] + t * r.d[0], y = r.o[1] + t * r.d[1], z = r.o[2] + t * r.d[2];
    in = x >= 0 && x <= 1 && y >= 0 && y <= 1;
    return z - height(std::clamp(x, 0.0, 1.0), std::clamp(y, 0.0, 1.0));
  };
  double prev_t = 4.0;
  bool in0;
  double prev = f(prev_t, in0);
  for (double t = 4.0; t <= 6.0; t += 1e-4) {
    bool in;
    double g = f(t, in);
    if (in && in0 && (g <= 0) != (prev <= 0)) {
      double a = prev_t, b = t;
      for (int i = 0; i < 60; ++i) {
        double m = 0.5 * (a + b);
        bool im;
        ((f(m, im) <= 0) == (prev <= 0) ? a : b) = m;
      }
      return 0.5 * (a + b);
    }
    prev = g;
    prev_t = t;
    in0 = in;
  }
  return std::nullopt;
}

TEST(Intersect, HeightFieldAgreesWithARayMarchedReference) {
  auto sh = compile("displacement hf() { P += (0.15 * sin(7 * u) * cos(5 * v) + 0.05) * N; }");
  for (auto dom : {BoundsDomain::kReducedAffine, BoundsDomain::kAffine, BoundsDomain::kInterval}) {
    DisplacedSurface s;
    s.shader = &sh;
    s.domain = dom;
    Intersector it(s);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> uni(0.05, 0.95);
    int compared = 0;
    for (int i = 0; i < 60; ++i) {
      Ray r = down(uni(rng), uni(rng), 0.08, 0.05);
      auto ref = march(r);
      IntersectStats st;
      auto h = it.closest(r, st);
      if (ref) {
        ASSERT_TRUE(h) << "missed a hit the reference finds";
        double tol = s.tolerance_px * (r.footprint0 + r.footprint1 * *ref) + 1e-7;
        EXPECT_NEAR(h->t, *ref, tol) << int(dom);
        ++compared;
      }
    }
    EXPECT_GT(compared, 25);
  }
}

TEST(Intersect, FlatCellRuleEndsSmoothCellsWithExactHits) {
  // A smooth field seen at a fine footprint: near the leaves every cell is
  // close to its linear model, so the rule ends most rays two levels early,
  // and its hits (Newton from where the ray meets the model) are exact.
  auto sh = compile("displacement hf() { P += (0.15 * sin(7 * u) * cos(5 * v) + 0.05) * N; }");
  DisplacedSurface s;
  s.shader = &sh;
  Intersector it(s);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uni(0.05, 0.95);
  IntersectStats st;
  int compared = 0;
  for (int i = 0; i < 80; ++i) {
    Ray r = down(uni(rng), uni(rng), 0.08, 0.05);
    auto ref = march(r);
    auto h = it.closest(r, st);
    if (!ref) continue;
    ASSERT_TRUE(h) << "missed a hit the reference finds";
    EXPECT_TRUE(h->refined);
    EXPECT_NEAR(h->t, *ref, 1e-7);  // the march's own precision
    ++compared;
  }
  EXPECT_GT(compared, 30);
  EXPECT_GT(st.flat_hits, std::uint64_t(compared / 2));
  // Rays between two crests meet boxes whose models they miss.
  EXPECT_GT(st.flat_misses, 0u);
  // Affine forms give the model too (every symbol but e_u, e_v as error);
  // intervals have none and keep the plain leaves.
  for (auto dom : {BoundsDomain::kAffine, BoundsDomain::kInterval}) {
    s.domain = dom;
    Intersector other(s);
    IntersectStats so;
    for (int i = 0; i < 10; ++i) other.closest(down(uni(rng), uni(rng), 0.08, 0.05), so);
    if (dom == BoundsDomain::kAffine)
      EXPECT_GT(so.flat_hits, 0u);
    else
      EXPECT_EQ(so.flat_hits + so.flat_misses + so.flat_evals, 0u);
  }
}

TEST(Intersect, AStepsWallIsHitOnTheWall) {
  // A step of 0.2 at u = 0.5: a ray along +x at z = 0.1 meets the wall at
  // x = 0.5. The wall's leaf is a box thinner than the tolerance; its hit is
  // where the ray crosses the wall, well inside that box (its entry lies up
  // to a tolerance in front), whether the cell counts as a wall or as a
  // spurious one that the ray is seen to cross.
  auto sh = compile("displacement d() { P += 0.2 * step(0.5, u) * N; }");
  DisplacedSurface s;
  s.shader = &sh;
  Intersector it(s);
  for (double y : {0.3, 0.41, 0.5, 0.62, 0.77}) {
    Ray r;
    r.o = {0.1, y, 0.1};
    r.d = {1.0, 0.0, 0.0};
    r.footprint1 = 1e-3;
    IntersectStats st;
    auto h = it.closest(r, st);
    ASSERT_TRUE(h) << y;
    double x = r.o.x + h->t * r.d.x;
    double tolerance = s.tolerance_px * r.footprint1 * h->t;
    EXPECT_LE(std::fabs(x - 0.5), 0.25 * tolerance) << y << ": the box's entry, not the wall";
  }
}

TEST(Intersect, AShaftsWallIsHitWhereTheRayCrossesIt) {
  // The nail: a disk whose displacement jumps by 1.5 at radius 0.1, so its
  // shaft is a round wall, x^2 + y^2 = 0.01. Horizontal and oblique rays at
  // the shaft, grazing ones near its silhouette included, must hit it where
  // they meet that cylinder: a wall's leaf box is thin across the wall but
  // as tall as the jump, and its entry (or a plane fitted to it) lies up to
  // a footprint off the round wall; a grazing ray may pass through a leaf's
  // box without crossing the wall in it at all. Rays beside the shaft miss.
  auto sh = compile(R"(displacement nail(float shaft_radius = 0.1) {
      float r = 1 - v;
      float h = 0.05 * (1 - r * r);
      if (r < shaft_radius) h += 1.5;
      P += h * normalize(N);
    })");
  DisplacedSurface s;
  s.shader = &sh;
  s.shape.type = geo::ShapeParams::Type::kDisk;
  Intersector it(s);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> offset(-0.0995, 0.0995), height(0.3, 1.3),
      slope(-0.3, 0.3), angle(0.0, 2 * M_PI);
  int hits = 0;
  for (int i = 0; i < 300; ++i) {
    double a = angle(rng), x = offset(rng);
    // A ray towards the axis from 3 away, turned by a, passing x beside it.
    Vec3<double> side(std::cos(a), std::sin(a), 0.0), ahead(-std::sin(a), std::cos(a), 0.0);
    Ray r;
    r.o = side * x - ahead * 3.0 + Vec3<double>(0.0, 0.0, height(rng));
    r.d = ahead + Vec3<double>(0.0, 0.0, slope(rng));
    r.footprint1 = 1e-3;
    // The cylinder's nearer root: |o_xy + t d_xy| = 0.1.
    double A = r.d.x * r.d.x + r.d.y * r.d.y, B = 2 * (r.o.x * r.d.x + r.o.y * r.d.y),
           C = r.o.x * r.o.x + r.o.y * r.o.y - 0.01;
    double t_true = (-B - std::sqrt(B * B - 4 * A * C)) / (2 * A);
    double z = r.o.z + t_true * r.d.z;
    if (z < 0.1 || z > 1.5) continue;  // over the head or past the shaft's top
    IntersectStats st;
    auto h = it.closest(r, st);
    ASSERT_TRUE(h) << i << ": the ray " << x << " beside the axis misses the shaft";
    double footprint = r.footprint1 * t_true;
    EXPECT_LE(std::fabs(h->t - t_true) * length(r.d), 0.01 * footprint)
        << i << ": " << x << " beside the axis, " << (h->t - t_true) * length(r.d) / footprint
        << " footprints off the wall";
    ++hits;
  }
  EXPECT_GT(hits, 200);
  std::uniform_real_distribution<double> beside(0.102, 0.2);
  for (int i = 0; i < 100; ++i) {
    double x = (i % 2 ? 1 : -1) * beside(rng);
    Ray r;
    r.o = {x, -3.0, height(rng)};
    r.d = {0.0, 1.0, 0.0};
    r.footprint1 = 1e-3;
    IntersectStats st;
    EXPECT_FALSE(it.closest(r, st)) << x << " beside the axis: a hit beside the shaft";
  }
}

TEST(Intersect, NarrowSpikesAreAllHit) {
  // 100 cones of base radius 0.002 and height 0.5 on a 10 x 10 lattice.
  auto sh = compile(R"(displacement spikes(float w = 0.002; float H = 0.5) {
      float cx = mod(u * 10, 1) - 0.5, cy = mod(v * 10, 1) - 0.5;
      float r = sqrt(cx * cx + cy * cy) * 0.1;
      P += H * max(0, 1 - r / w) * N;
    })");
  DisplacedSurface s;
  s.shader = &sh;
  Intersector it(s);
  int hit = 0;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      double x = (i + 0.5) / 10 + 0.0003, y = (j + 0.5) / 10;  // 0.15 radii off the apex
      IntersectStats st;
      auto h = it.closest(down(x, y), st);
      ASSERT_TRUE(h);
      double z = 5.0 - h->t;
      if (z > 0.3) ++hit;  // on the spike, not the ground
    }
  EXPECT_EQ(hit, 100);
}

TEST(Intersect, ShadowRaysStopAtTheFirstHit) {
  auto sh = compile("displacement hf() { P += (0.15 * sin(7 * u) * cos(5 * v) + 0.05) * N; }");
  DisplacedSurface s;
  s.shader = &sh;
  Intersector it(s);
  IntersectStats any, all;
  Ray r = down(0.4, 0.6, 0.1, 0.0);
  EXPECT_TRUE(it.occluded(r, any));
  EXPECT_TRUE(it.closest(r, all));
  EXPECT_LE(any.boxes_tested, all.boxes_tested);
  Ray miss = down(3.0, 3.0);
  EXPECT_FALSE(it.occluded(miss, any));
}

TEST(Intersect, SlabTestNeverLosesAGrazingBox) {
  Box b;
  b.lo = {0, 0, 0};
  b.hi = {1, 1, 1};
  Ray r;
  r.o = {-1, 1, 0.5};  // runs exactly along the box's top face
  r.d = {1, 0, 0};
  double t0, t1;
  EXPECT_TRUE(slab(r, b, t0, t1));
  r.o = {-1, 1.0000001, 0.5};
  EXPECT_FALSE(slab(r, b, t0, t1));
}

}  // namespace
}  // namespace relief::render
