// Noise in the range domains: the three regimes (Taylor form, cell hull,
// global range) and their tightness against a dense sampling.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "shaders/range/range.h"

namespace relief {
namespace {

/// Sampled range of snoise2 over a box: a lower estimate of the true range.
Interval sampled2(double x0, double x1, double y0, double y1) {
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) {
      double v = perlin::snoise2(x0 + (x1 - x0) * i / 40, y0 + (y1 - y0) * j / 40, nullptr);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  return Interval(lo, hi);
}

TEST(RangeNoise, GlobalRangeIsRenderManUnitInterval) {
  Interval n = noise(Interval(-1e6, 1e6));
  EXPECT_GE(n.lo, 0.0 - 1e-12);
  EXPECT_LE(n.hi, 1.0 + 1e-12);
  EXPECT_LT(n.lo, 0.01);
  EXPECT_GT(n.hi, 0.99);
  Interval s = snoise(Interval(0, 100), Interval(0, 100), Interval(0, 100));
  EXPECT_GE(s.lo, -1.0 - 1e-12);
  EXPECT_LE(s.hi, 1.0 + 1e-12);
  // Unbounded inputs still give the global range, never NaN.
  Interval u = noise(Interval::entire());
  EXPECT_TRUE(u.bounded());
  EXPECT_FALSE(u.maybe_nan());
}

TEST(RangeNoise, SmallBoxesAreTight) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> c(-20, 20);
  for (double w : {1e-2, 1e-3, 1e-4}) {
    double worst = 0, sum = 0;
    const int n = 100;
    for (int i = 0; i < n; ++i) {
      double x = c(rng), y = c(rng);
      AffineSymbols::reset();
      Interval ra = range_of(
          snoise(ReducedAffine::variable(x, x + w, 0), ReducedAffine::variable(y, y + w, 1)));
      Interval truth = sampled2(x, x + w, y, y + w);
      EXPECT_LE(ra.lo, truth.lo);
      EXPECT_GE(ra.hi, truth.hi);
      double ratio = ra.width() / std::max(truth.width(), 1e-300);
      worst = std::max(worst, ratio);
      sum += ratio;
    }
    std::printf("[noise-tightness] box %-6g: bound/sampled width mean %.3f worst %.3f\n", w,
                sum / n, worst);
    // A first-order form: the excess over the true range is second order.
    EXPECT_LT(sum / n, w <= 1e-3 ? 1.5 : 4.0);
  }
}

TEST(RangeNoise, AffineNoiseKeepsCorrelation) {
  AffineSymbols::reset();
  Affine x = Affine::variable(3.1, 3.1001, kSymbolU);
  Affine n = noise(x);
  Interval d = (n - n).range();
  EXPECT_EQ(d.lo, 0.0);
  EXPECT_EQ(d.hi, 0.0);
  // noise(x) - noise'(c) x is nearly constant: the linear part is carried.
  double g[1];
  perlin::snoise1(3.10005, g);
  Interval flat = (n - x * (0.5 * g[0])).range();
  EXPECT_LT(flat.width(), 0.2 * n.range().width());
}

TEST(RangeNoise, CellnoiseIsConstantWithinACell) {
  Interval one = cellnoise(Interval(2.2, 2.8), Interval(-0.9, -0.1));
  EXPECT_TRUE(one.is_point());
  EXPECT_FALSE(one.discontinuous());
  EXPECT_EQ(one.lo, perlin::cellnoise2(2.5, -0.5));
  Interval many = cellnoise(Interval(2.2, 4.8));
  EXPECT_TRUE(many.discontinuous());
  EXPECT_GE(many.lo, 0.0);
  EXPECT_LE(many.hi, 1.0);
}

TEST(RangeNoise, DualNoiseHasTheAnalyticGradient) {
  Dual u = Dual::variable(1.37, 0), v = Dual::variable(-0.42, 1);
  Dual n = snoise(u * 2.0, v);
  double h = 1e-6;
  double du = (perlin::snoise2(2 * (1.37 + h), -0.42, nullptr) -
               perlin::snoise2(2 * (1.37 - h), -0.42, nullptr)) /
              (2 * h);
  double dv = (perlin::snoise2(2 * 1.37, -0.42 + h, nullptr) -
               perlin::snoise2(2 * 1.37, -0.42 - h, nullptr)) /
              (2 * h);
  EXPECT_NEAR(n.du, du, 1e-6);
  EXPECT_NEAR(n.dv, dv, 1e-6);
}

}  // namespace
}  // namespace relief
