// Affine and ReducedAffine: correlations, known exact answers, and how close
// the reduced form stays to full affine on smooth expressions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "shaders/range/range.h"

namespace relief {
namespace {

template <class T>
struct Make;
template <>
struct Make<ReducedAffine> {
  static ReducedAffine u(double a, double b) { return ReducedAffine::variable(a, b, 0); }
  static ReducedAffine v(double a, double b) { return ReducedAffine::variable(a, b, 1); }
};
template <>
struct Make<Affine> {
  static Affine u(double a, double b) { return Affine::variable(a, b, kSymbolU); }
  static Affine v(double a, double b) { return Affine::variable(a, b, kSymbolV); }
};

template <class T>
class AffineForms : public ::testing::Test {};
using Forms = ::testing::Types<ReducedAffine, Affine>;
TYPED_TEST_SUITE(AffineForms, Forms);

TYPED_TEST(AffineForms, XMinusXIsExactlyZero) {
  using T = TypeParam;
  AffineSymbols::reset();
  T u = Make<T>::u(0.3, 0.9), v = Make<T>::v(-1, 2);
  for (const T& x : {u, v}) {
    Interval r = range_of(x - x);
    EXPECT_EQ(r.lo, 0.0);
    EXPECT_EQ(r.hi, 0.0);
  }
}

TEST(ReducedAffine, ErrorTermDoesNotCancel) {
  // The reduced form's error term is not a symbol: x - x keeps twice its
  // error. That is the price of a fixed size; Affine cancels it (below).
  ReducedAffine x = ReducedAffine::variable(0.3, 0.9, 0) * 1.7 + 0.1;
  Interval r = range_of(x - x);
  EXPECT_LE(r.lo, 0.0);
  EXPECT_GE(r.hi, 0.0);
  EXPECT_NEAR(r.width(), 4 * x.err, 1e-9 * x.err);
  EXPECT_GT(x.err, 0.0);
}

TEST(ReducedAffine, SquareOfItsErrorTermIsNonnegative) {
  // mod() over a jump is all error: 0 +- 0.5. A product of two such values
  // spans [-0.25, 0.25]; the square of one value is [0, 0.25] (less the
  // rounding's few ulps).
  ReducedAffine e = ReducedAffine::from_interval(Interval(-0.5, 0.5));
  Interval prod = range_of(e * ReducedAffine::from_interval(Interval(-0.5, 0.5)));
  Interval sq = range_of(sqr(e));
  EXPECT_LT(prod.lo, 0.0);
  EXPECT_GT(sq.lo, -1e-12);
  EXPECT_GE(sq.hi, 0.25);
  EXPECT_LE(sq.hi, 0.25 * (1 + 1e-12));
  // Containment with every part present: x = x0 + xu e_u + xv e_v + d over
  // a grid of (e_u, e_v) in [-1, 1]^2 and d in [-err, err], ends included.
  ReducedAffine x = ReducedAffine::variable(-0.2, 0.7, 0) * 1.3 +
                    ReducedAffine::variable(0.1, 0.4, 1) * -0.6 +
                    ReducedAffine::from_interval(Interval(-0.05, 0.15));
  ASSERT_GT(x.err, 0.0);
  Interval r = range_of(sqr(x));
  EXPECT_LT(r.width(), range_of(x * (x + 0.0)).width());
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 20; ++j)
      for (int k = 0; k <= 20; ++k) {
        double eu = (i - 10) / 10.0, ev = (j - 10) / 10.0, d = x.err * ((k - 10) / 10.0);
        double p = x.x0 + x.xu * eu + x.xv * ev + d;
        EXPECT_TRUE(r.lo <= p * p && p * p <= r.hi) << eu << " " << ev << " " << d;
      }
}

TEST(Affine, XMinusXIsZeroEvenAfterNonlinearOps) {
  AffineSymbols::reset();
  Affine lin =
      Affine::variable(0.3, 0.9, kSymbolU) * 1.7 + Affine::variable(-1, 2, kSymbolV) * 0.25 + 0.125;
  EXPECT_EQ((lin - lin).range().lo, 0.0);
  EXPECT_EQ((lin - lin).range().hi, 0.0);
  AffineSymbols::reset();
  Affine x = exp(sin(Affine::variable(0.1, 0.4, kSymbolU)) * 3.0) / 7.0;
  Interval r = (x - x).range();
  EXPECT_EQ(r.lo, 0.0);
  EXPECT_EQ(r.hi, 0.0);
  Affine y = x * x;
  Interval ry = (y - y).range();
  EXPECT_EQ(ry.lo, 0.0);
  EXPECT_EQ(ry.hi, 0.0);
}

TYPED_TEST(AffineForms, SquareOfAnInputIsExact) {
  using T = TypeParam;
  AffineSymbols::reset();
  T u = Make<T>::u(-1, 1);
  Interval r = range_of(u * u);
  // Exact up to the relative 2^-45 margin the error sums carry.
  EXPECT_NEAR(r.lo, 0.0, 1e-12);
  EXPECT_NEAR(r.hi, 1.0, 1e-12);
  EXPECT_LE(r.lo, 0.0);
  EXPECT_GE(r.hi, 1.0);
}

TYPED_TEST(AffineForms, XSquaredMinusXSquaredHasTheKnownWidth) {
  using T = TypeParam;
  AffineSymbols::reset();
  // x = 2 + e: x*x = 4.5 + 4e +- 0.5 each time, so x*x - x*x = 0 +- 1
  // (interval arithmetic: [1,9] - [1,9] = [-8, 8]).
  T x = Make<T>::u(1, 3);
  Interval r = range_of(x * x - x * x);
  EXPECT_NEAR(r.lo, -1.0, 1e-12);
  EXPECT_NEAR(r.hi, 1.0, 1e-12);
  Interval xi(1, 3);
  Interval ri = xi * xi - xi * xi;
  EXPECT_LE(ri.lo, -8.0);
  EXPECT_GE(ri.hi, 8.0);
  EXPECT_LT(r.width() * 7.9, ri.width());
}

TYPED_TEST(AffineForms, XTimesOneMinusXIsTighterThanInterval) {
  using T = TypeParam;
  AffineSymbols::reset();
  T x = Make<T>::u(0.2, 0.4);
  Interval r = range_of(x * (1.0 - x));
  Interval xi(0.2, 0.4);
  Interval ri = xi * (1.0 - xi);
  // True range [0.16, 0.24]; interval gives [0.12, 0.32].
  EXPECT_LE(r.lo, 0.16);
  EXPECT_GE(r.hi, 0.24);
  EXPECT_LT(r.width(), 0.6 * ri.width());
}

TYPED_TEST(AffineForms, AffineIdentities) {
  using T = TypeParam;
  AffineSymbols::reset();
  T u = Make<T>::u(0, 1), v = Make<T>::v(2, 5);
  // (u + v) - u - v = 0, 3u - u - 2u = 0, (u*2 + v)/2 - u - v/2 = 0 up to rounding.
  for (Interval r : {range_of((u + v) - u - v), range_of(u * 3.0 - u - u * 2.0),
                     range_of((u * 2.0 + v) * 0.5 - u - v * 0.5)}) {
    EXPECT_LE(r.lo, 0.0);
    EXPECT_GE(r.hi, 0.0);
    EXPECT_LT(r.width(), 1e-14);
  }
}

TYPED_TEST(AffineForms, SineOfSmallRangeIsNearTheTrueRange) {
  using T = TypeParam;
  AffineSymbols::reset();
  T x = Make<T>::u(1.0, 1.01);
  Interval r = range_of(sin(x));
  double true_w = std::sin(1.01) - std::sin(1.0);
  EXPECT_LE(r.lo, std::sin(1.0));
  EXPECT_GE(r.hi, std::sin(1.01));
  EXPECT_LT(r.width(), true_w * 1.01);
  // Full affine keeps the correlation: sin(x) - sin(x) = 0.
  if constexpr (std::is_same_v<T, Affine>) {
    T s = sin(x);
    EXPECT_EQ(range_of(s - s).width(), 0.0);
  }
}

TYPED_TEST(AffineForms, SpecialCases) {
  using T = TypeParam;
  AffineSymbols::reset();
  T u = Make<T>::u(-1, 1);
  Interval d = range_of(T(1.0) / u);
  EXPECT_FALSE(d.bounded());
  Interval s = range_of(sqrt(u));
  EXPECT_TRUE(s.maybe_nan());
  EXPECT_GE(s.hi, 1.0);
  Interval l = range_of(log(u));
  EXPECT_TRUE(l.maybe_nan());
  T big = Make<T>::u(0, 1000);
  Interval e = range_of(exp(big));
  EXPECT_EQ(e.hi, INFINITY);
  EXPECT_FALSE(std::isnan(e.lo));
  T n = T(NAN);
  EXPECT_FALSE(range_of(n).bounded());
  EXPECT_TRUE(range_of(n + u).maybe_nan());
  EXPECT_FALSE(range_of(n * u).bounded());
  EXPECT_TRUE(range_of(floor(u * 2.0)).discontinuous());
  EXPECT_FALSE(range_of(floor(u * 0.4 + 0.5)).discontinuous());
  EXPECT_TRUE(range_of(step(T(0.0), u)).discontinuous());
  EXPECT_TRUE(range_of(mod(u, T(0.5))).discontinuous());
  EXPECT_TRUE(range_of(cellnoise(u * 3.0)).discontinuous());
  EXPECT_TRUE(range_of(floor(u * 2.0) + u).discontinuous());
  EXPECT_TRUE(range_of(asin(u * 2.0)).maybe_nan());
}

TEST(Affine, CondensationKeepsTheBoundAndTheInputs) {
  AffineSymbols::reset();
  Affine u = Affine::variable(0, 1, kSymbolU), v = Affine::variable(0, 1, kSymbolV);
  Affine acc(0.0);
  // Each sin adds a fresh symbol: far past K = 16 terms.
  for (int i = 0; i < 40; ++i) acc = acc + sin(u * (0.1 * i) + v * 0.05);
  EXPECT_LE(acc.n, Affine::kCapacity);
  EXPECT_NE(acc.coef(kSymbolU), 0.0);
  EXPECT_NE(acc.coef(kSymbolV), 0.0);
  // Containment at a few points.
  for (double pu : {0.0, 0.3, 1.0})
    for (double pv : {0.0, 0.7, 1.0}) {
      long double exact = 0;
      for (int i = 0; i < 40; ++i) exact += std::sin(0.1L * i * pu + 0.05L * pv);
      EXPECT_LE((long double)acc.range().lo, exact);
      EXPECT_GE((long double)acc.range().hi, exact);
    }
}

// The reduced form against full affine on smooth expressions of (u, v): the
// ratio of range widths, averaged over random cells. Printed for the docs.
template <class T>
T smooth_expr(int which, const T& u, const T& v) {
  switch (which) {
    case 0:
      return u * (1.0 - u) + v * v;  // polynomial
    case 1: {                        // the wave shader: distance reused twice
      T d = sqrt(u * u + v * v);
      return exp(-d * 3.0) * sin(d * 10.0);
    }
    case 2:
      return sqrt(u * u + v * v + 1.0) - u * 0.5;  // distance
    case 3: {                                      // a reused nonlinear term
      T t = sin(u * 6.0) * cos(v * 4.0);
      return t - t * t * 0.5 + u * v;
    }
    default: {  // normalize, as a displaced normal does
      Vec3<T> n = normalize(Vec3<T>(u, v, T(1.0)));
      return n.x + n.y * 0.5 + n.z;
    }
  }
}

TEST(ReducedAffine, StaysCloseToFullAffineOnSmoothExpressions) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> c(0.2, 1);
  const char* names[] = {"u(1-u)+v^2", "exp(-3d) sin(10d)", "sqrt(u^2+v^2+1)-u/2", "t-t^2/2+uv",
                         "normalize(u,v,1).(1,.5,1)"};
  for (double w : {0.1, 0.01, 0.001}) {
    for (int e = 0; e < 5; ++e) {
      double worst = 0, sum = 0;
      int n = 200;
      for (int i = 0; i < n; ++i) {
        double cu = c(rng), cv = c(rng);
        AffineSymbols::reset();
        Interval ra = range_of(smooth_expr(e, ReducedAffine::variable(cu, cu + w, 0),
                                           ReducedAffine::variable(cv, cv + w, 1)));
        Interval fa = range_of(smooth_expr(e, Affine::variable(cu, cu + w, kSymbolU),
                                           Affine::variable(cv, cv + w, kSymbolV)));
        double ratio = ra.width() / fa.width();
        worst = std::max(worst, ratio);
        sum += ratio;
      }
      std::printf("[reduced-vs-affine] width %-6g %-22s mean %.4f worst %.4f\n", w, names[e],
                  sum / n, worst);
      // The reduced form cannot cancel its error term, so it loses where a
      // nonlinear intermediate is reused, and most on wide cells; on the small
      // cells where subdivision spends its time it must stay near full affine.
      EXPECT_GE(sum / n, 1.0 - 1e-9);  // never tighter than full affine here
      if (w <= 0.01) {
        EXPECT_LT(sum / n, 1.05);
        EXPECT_LT(worst, 2.0);
      } else {
        EXPECT_LT(sum / n, 1.5);
        EXPECT_LT(worst, 4.0);
      }
    }
  }
}

}  // namespace
}  // namespace relief
