// The base surface over a cell in its exact reduced-affine form: it holds
// every point of the cell, and it is no wider than the generic evaluation.
#include "worker/cell_surface.h"

#include <gtest/gtest.h>

#include <random>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"

namespace relief::geo {
namespace {

tape::Tape reads_everything() {
  lang::Diagnostics d;
  auto s = shading::compile_shader("t.sl", "displacement d() { P += 0.1 * (N + dPdu + dPdv); }",
                                   lang::stock_library(), d);
  EXPECT_TRUE(s) << d.to_string();
  return s ? s->bound : tape::Tape{};
}

void expect_inside(double x, const ReducedAffine& f, const char* what) {
  Interval r = f.range();
  EXPECT_LE(r.lo, x) << what;
  EXPECT_GE(r.hi, x) << what;
}

TEST(CellSurface, PatchFormsHoldEveryPointOfTheCell) {
  tape::Tape t = reads_everything();
  GlobalInputs in(t);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> coord(-3.0, 3.0), unit(0.0, 1.0);
  for (int shape = 0; shape < 60; ++shape) {
    ShapeParams s;
    for (auto& c : s.corners) c = {coord(rng), coord(rng), coord(rng)};
    if (shape % 3 == 0) s.corners[3] = s.corners[1] + s.corners[2] - s.corners[0];  // flat
    if (shape % 5 == 0)  // far from the origin: rounding relative to the corners
      for (auto& c : s.corners) c = c * 1e6;
    CellSurface cs(s, in);
    for (int cell = 0; cell < 20; ++cell) {
      double w = std::ldexp(1.0, -int(unit(rng) * 12)), h = std::ldexp(1.0, -int(unit(rng) * 12));
      double u0 = unit(rng) * (1 - w), v0 = unit(rng) * (1 - h);
      auto u = parameter<ReducedAffine>(u0, u0 + w, 0), v = parameter<ReducedAffine>(v0, v0 + h, 1);
      SurfacePoint<ReducedAffine> form = cs.at(u, v), generic = evaluate(s, u, v);
      for (int k = 0; k < 3; ++k) {
        // No wider than the generic path (up to its own rounding).
        EXPECT_LE(form.P[k].radius(), generic.P[k].radius() * (1 + 1e-9) + 1e-12);
      }
      for (int n = 0; n < 30; ++n) {
        double pu = u0 + w * (n % 6) / 5.0, pv = v0 + h * (n / 6) / 4.0;
        if (n >= 25) pu = u0 + w * unit(rng), pv = v0 + h * unit(rng);
        SurfacePoint<double> p = evaluate(s, pu, pv);
        for (int k = 0; k < 3; ++k) {
          expect_inside(p.P[k], form.P[k], "P");
          expect_inside(p.dPdu[k], form.dPdu[k], "dPdu");
          expect_inside(p.dPdv[k], form.dPdv[k], "dPdv");
          if (std::isfinite(p.N[k]) && form.N[k].bounded()) expect_inside(p.N[k], form.N[k], "N");
        }
      }
    }
  }
}

TEST(CellSurface, PatchInDualMatchesTheGenericEvaluation) {
  tape::Tape t = reads_everything();
  GlobalInputs in(t);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> coord(-3.0, 3.0), unit(0.0, 1.0);
  for (int shape = 0; shape < 40; ++shape) {
    ShapeParams s;
    for (auto& c : s.corners) c = {coord(rng), coord(rng), coord(rng)};
    if (shape % 2 == 0) s.corners[3] = s.corners[1] + s.corners[2] - s.corners[0];  // flat
    CellSurface cs(s, in);
    for (int n = 0; n < 10; ++n) {
      Dual u = Dual::variable(unit(rng), 0), v = Dual::variable(unit(rng), 1);
      SurfacePoint<Dual> a = cs.at(u, v), b = evaluate(s, u, v);
      auto near = [](const Dual& x, const Dual& y) {
        EXPECT_NEAR(x.v, y.v, 1e-12 * (1 + std::fabs(y.v)));
        EXPECT_NEAR(x.du, y.du, 1e-9 * (1 + std::fabs(y.du)));
        EXPECT_NEAR(x.dv, y.dv, 1e-9 * (1 + std::fabs(y.dv)));
      };
      for (int k = 0; k < 3; ++k) {
        near(a.P[k], b.P[k]);
        near(a.dPdu[k], b.dPdu[k]);
        near(a.dPdv[k], b.dPdv[k]);
        near(a.N[k], b.N[k]);
      }
    }
  }
}

TEST(CellSurface, AFlatPatchIsExactlyAffine) {
  tape::Tape t = reads_everything();
  GlobalInputs in(t);
  ShapeParams s;  // the unit square
  CellSurface cs(s, in);
  auto u = parameter<ReducedAffine>(0.25, 0.5, 0), v = parameter<ReducedAffine>(0.5, 0.75, 1);
  SurfacePoint<ReducedAffine> f = cs.at(u, v);
  EXPECT_EQ(f.P.x.x0, 0.375);
  EXPECT_NEAR(f.P.x.xu, 0.125, 1e-15);  // the radius of u, rounded up
  EXPECT_NEAR(f.P.y.xv, 0.125, 1e-15);
  EXPECT_EQ(f.P.x.xv, 0.0);
  EXPECT_LT(f.P.x.err, 1e-13);  // rounding only: no product of forms
  EXPECT_LT(f.N.z.range().lo, 1.0 + 1e-12);
  EXPECT_GT(f.N.z.range().lo, 1.0 - 1e-12);
}

TEST(CellSurface, WhatTheTapeDoesNotReadIsLeftOut) {
  lang::Diagnostics d;
  auto sh = shading::compile_shader("t.sl", "displacement d() { P += 0.1 * u; }",
                                    lang::stock_library(), d);
  ASSERT_TRUE(sh);
  GlobalInputs in(sh->bound);
  SurfaceNeeds n = needs_of(in);
  EXPECT_TRUE(n.P);
  EXPECT_FALSE(n.N);
  EXPECT_FALSE(n.dPdu);
  EXPECT_FALSE(n.dPdv);
  ShapeParams sphere;
  sphere.type = ShapeParams::Type::kSphere;
  CellSurface cs(sphere, in);
  auto u = parameter<ReducedAffine>(0.25, 0.5, 0), v = parameter<ReducedAffine>(0.5, 0.75, 1);
  SurfacePoint<ReducedAffine> f = cs.at(u, v);
  EXPECT_GT(f.P.x.radius(), 0.0);
  EXPECT_EQ(f.N.x.radius(), 0.0);
  EXPECT_EQ(f.dPdu.y.radius(), 0.0);
}

}  // namespace
}  // namespace relief::geo
