// Analytic intersection of undisplaced shapes against the direct intersector
// on a flat shader (two independent methods) and against closed forms.
#include "worker/analytic.h"

#include <gtest/gtest.h>

#include <random>

#include "shaders/lang/stock_library.h"

namespace relief::render {
namespace {

TEST(Analytic, AgreesWithTheDirectIntersectorOnEveryShape) {
  lang::Diagnostics d;
  auto flat =
      shading::compile_shader("flat.sl", "displacement flat() { }", lang::stock_library(), d);
  ASSERT_TRUE(flat);
  std::vector<geo::ShapeParams> shapes(5);
  shapes[0].corners = {{{0, 0, 0}, {1, 0, 0.3}, {0, 1, -0.2}, {1, 1, 0.6}}};  // a twisted patch
  shapes[1].type = geo::ShapeParams::Type::kSphere;
  shapes[1].zmin = -0.5;
  shapes[1].thetamax = 270;
  shapes[2].type = geo::ShapeParams::Type::kDisk;
  shapes[2].height = 0.2;
  shapes[3].type = geo::ShapeParams::Type::kCylinder;
  shapes[3].thetamax = 300;
  shapes[4].type = geo::ShapeParams::Type::kSphere;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uni(-1.2, 1.2);
  for (std::size_t si = 0; si < shapes.size(); ++si) {
    DisplacedSurface s;
    s.shader = &*flat;
    s.shape = shapes[si];
    Intersector it(s);
    int both = 0;
    for (int i = 0; i < 150; ++i) {
      Ray r;
      bool from_above = si == 0 || si == 2;  // the patch and the disk face up
      if (from_above) {
        r.o = {0.5 + uni(rng) * 0.5, 0.5 + uni(rng) * 0.5, 4.0};
        r.d = {uni(rng) * 0.1, uni(rng) * 0.1, -1.0};
      } else {
        r.o = {uni(rng) * 0.3, -4.0, uni(rng) * 0.3 + 0.2};
        r.d = {uni(rng) * 0.25, 1.0, uni(rng) * 0.25};
      }
      r.footprint1 = 1e-5;
      IntersectStats st;
      auto a = intersect_analytic(s.shape, r);
      auto b = it.closest(r, st);
      // A ray within a few footprints of an edge may legitimately differ.
      if (a && b) {
        EXPECT_NEAR(a->t, b->t, 1e-4) << si;
        ++both;
      }
      if (a && !b) ADD_FAILURE() << "direct missed an analytic hit, shape " << si;
    }
    EXPECT_GT(both, 10) << si;
  }
}

TEST(Analytic, SphereDepthIsExact) {
  geo::ShapeParams s;
  s.type = geo::ShapeParams::Type::kSphere;
  s.radius = 2;
  Ray r;
  r.o = {0.5, -10, 0.3};
  r.d = {0, 1, 0};
  auto h = intersect_analytic(s, r);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->t, 10 - std::sqrt(4 - 0.25 - 0.09), 1e-12);
}

}  // namespace
}  // namespace relief::render
