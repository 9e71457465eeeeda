// Interval: rounding, special values, and the tightness of the trigonometric
// period reduction.
#include <gtest/gtest.h>

#include <cmath>

#include "shaders/range/range.h"

namespace relief {
namespace {

TEST(Rounding, StepsOutwardByAtLeastOneUlp) {
  for (double x : {1.0, -1.0, 3.0, 1e-300, -1e300, 0.1, 0x1p-1022, 5e-324}) {
    EXPECT_LT(fp::down(x), x);
    EXPECT_GT(fp::up(x), x);
    // A sum that underflows is exact, so add_* need not move subnormals.
    if (std::fabs(x) >= DBL_MIN) {
      EXPECT_LE(fp::add_down(x), std::nextafter(x, -INFINITY));
      EXPECT_GE(fp::add_up(x), std::nextafter(x, INFINITY));
    }
  }
  EXPECT_LT(fp::down(0.0), 0.0);
  EXPECT_EQ(fp::down(INFINITY), DBL_MAX);
  EXPECT_EQ(fp::up(-INFINITY), -DBL_MAX);
  EXPECT_EQ(fp::down(-INFINITY), -INFINITY);
}

TEST(Rounding, ScopeTurnsOffFlushToZero) {
  unsigned saved = _mm_getcsr();
  _mm_setcsr(saved | 0x8040u);
  {
    fp::RangeEvalScope scope;
    volatile double tiny = 0x1p-1070;
    EXPECT_GT(tiny * 0.5, 0.0);  // gradual underflow inside the scope
  }
  EXPECT_EQ(_mm_getcsr() & 0x8040u, 0x8040u);  // restored
  _mm_setcsr(saved);
}

TEST(Interval, ArithmeticEnclosesDecimalSums) {
  Interval a(0.1), b(0.2);
  Interval s = a + b;
  EXPECT_LT(s.lo, 0.3L + 0 * 0.0L);
  long double exact = 0.1L + 0.2L;  // not the double sum
  EXPECT_LE((long double)s.lo, exact);
  EXPECT_GE((long double)s.hi, exact);
}

TEST(Interval, DivisionByRangeWithZeroIsUnbounded) {
  Interval r = Interval(1, 2) / Interval(-1, 1);
  EXPECT_EQ(r.lo, -INFINITY);
  EXPECT_EQ(r.hi, INFINITY);
  Interval h = Interval(1, 2) / Interval(0, 1);
  EXPECT_GE(h.lo, 0.0);
  EXPECT_LE(h.lo, 1.0);
  EXPECT_EQ(h.hi, INFINITY);
  Interval z = Interval(-1, 1) / Interval(0, 0);
  EXPECT_TRUE(z.maybe_nan());
  EXPECT_FALSE(z.bounded());
  Interval zz = Interval(-1, 1) / Interval(-2, 3);
  EXPECT_TRUE(zz.maybe_nan());  // 0/0 is possible
}

TEST(Interval, SqrtAndLogOfPartlyNegativeClipAndFlag) {
  Interval s = sqrt(Interval(-1, 4));
  EXPECT_TRUE(s.maybe_nan());
  EXPECT_EQ(s.lo, 0.0);
  EXPECT_GE(s.hi, 2.0);
  EXPECT_LT(s.hi, 2.0 + 1e-14);
  Interval l = log(Interval(-1, 1));
  EXPECT_TRUE(l.maybe_nan());
  EXPECT_EQ(l.lo, -INFINITY);
  EXPECT_GE(l.hi, 0.0);
  EXPECT_FALSE(sqrt(Interval(0, 4)).maybe_nan());
}

TEST(Interval, ExpOfHugeRangeSaturatesWithoutNaN) {
  Interval e = exp(Interval(-1e308, 1e308));
  EXPECT_EQ(e.lo, 0.0);
  EXPECT_EQ(e.hi, INFINITY);
  EXPECT_FALSE(e.maybe_nan());
  Interval e2 = exp(Interval(700, 800));
  EXPECT_EQ(e2.hi, INFINITY);
  EXPECT_GT(e2.lo, 1e300);
}

TEST(Interval, NaNNeverShrinksABound) {
  Interval n(NAN);
  EXPECT_TRUE(n.maybe_nan());
  EXPECT_FALSE(n.bounded());
  Interval m(0.0, NAN);
  EXPECT_EQ(m.lo, -INFINITY);
  EXPECT_EQ(m.hi, INFINITY);
  EXPECT_FALSE((Interval(1, 2) + n).bounded());
  EXPECT_FALSE((Interval(1, 2) * n).bounded());
  EXPECT_TRUE((Interval(1, 2) * n).maybe_nan());
  EXPECT_FALSE(sin(n).maybe_nan() && sin(n).bounded() && sin(n).width() < 2.0);
  // Infinite operands: 0 * inf is 0 over the reals, inf - inf stays unbounded.
  Interval inf_r(1.0, INFINITY);
  EXPECT_TRUE((Interval(0.0) * inf_r).contains(0.0));
  Interval d = inf_r - inf_r;
  EXPECT_EQ(d.lo, -INFINITY);
  EXPECT_EQ(d.hi, INFINITY);
}

TEST(Interval, SineOfSmallRangeIsTight) {
  // sin over [1, 1.001] is monotone: its true range is [sin 1, sin 1.001].
  Interval s = sin(Interval(1.0, 1.001));
  EXPECT_NEAR(s.lo, std::sin(1.0), 1e-14);
  EXPECT_NEAR(s.hi, std::sin(1.001), 1e-14);
  // Across the maximum at pi/2 the top is exactly 1.
  Interval m = sin(Interval(1.5, 1.6));
  EXPECT_EQ(m.hi, 1.0);
  EXPECT_NEAR(m.lo, std::sin(1.5), 1e-14);
  // Only a full period gives [-1, 1].
  Interval w = sin(Interval(0.0, 6.0));
  EXPECT_GT(w.hi - w.lo, 1.9);
  EXPECT_EQ(sin(Interval(0.0, 7.0)).lo, -1.0);
  // Large arguments: period reduction stays exact enough for a narrow bound.
  double x = 1e6;
  Interval big = sin(Interval(x, x + 1e-3));
  EXPECT_LT(big.width(), 2e-3);
  EXPECT_TRUE(big.contains(std::sin(x)));
}

TEST(Interval, TanPoleIsUnboundedAndFlagged) {
  Interval t = tan(Interval(1.5, 1.7));
  EXPECT_FALSE(t.bounded());
  EXPECT_TRUE(t.discontinuous());
  EXPECT_TRUE(tan(Interval(0.1, 0.2)).bounded());
}

TEST(Interval, DiscontinuousFunctionsFlagOnlyAcrossAJump) {
  EXPECT_TRUE(floor(Interval(0.5, 1.5)).discontinuous());
  EXPECT_FALSE(floor(Interval(0.2, 0.7)).discontinuous());
  EXPECT_TRUE(step(Interval(0.5), Interval(0.0, 1.0)).discontinuous());
  EXPECT_FALSE(step(Interval(0.5), Interval(0.6, 1.0)).discontinuous());
  EXPECT_TRUE(mod(Interval(0.5, 1.5), Interval(1.0)).discontinuous());
  Interval one_branch = mod(Interval(1.2, 1.7), Interval(1.0));
  EXPECT_FALSE(one_branch.discontinuous());
  EXPECT_NEAR(one_branch.lo, 0.2, 1e-14);
  EXPECT_NEAR(one_branch.hi, 0.7, 1e-14);
  EXPECT_TRUE(sign(Interval(-1, 1)).discontinuous());
  EXPECT_TRUE(round(Interval(0.4, 0.6)).discontinuous());
  EXPECT_TRUE(ceil(Interval(0.9, 1.1)).discontinuous());
  EXPECT_TRUE(atan2(Interval(-1, 1), Interval(-2, -1)).discontinuous());
  // The flag is kept through later arithmetic.
  Interval f = floor(Interval(0.5, 1.5)) * 2.0 + sin(Interval(0.1));
  EXPECT_TRUE(f.discontinuous());
  EXPECT_TRUE(cellnoise(Interval(0.5, 1.5)).discontinuous());
  EXPECT_FALSE(cellnoise(Interval(0.2, 0.7)).discontinuous());
}

TEST(Interval, MaybeNaNFlagPaths) {
  EXPECT_TRUE(asin(Interval(0.5, 1.5)).maybe_nan());
  EXPECT_TRUE(acos(Interval(-1.5, 0.0)).maybe_nan());
  EXPECT_TRUE(pow(Interval(-1, 1), 0.5).maybe_nan());
  EXPECT_FALSE(pow(Interval(-1, 1), 2.0).maybe_nan());
  EXPECT_TRUE(inversesqrt(Interval(-1, 1)).maybe_nan());
  EXPECT_TRUE(mod(Interval(1.0), Interval(-1, 1)).maybe_nan());
  // Kept through arithmetic.
  EXPECT_TRUE((sqrt(Interval(-1, 1)) + 1.0).maybe_nan());
  EXPECT_FALSE(asin(Interval(-0.5, 0.5)).maybe_nan());
}

TEST(Interval, PowCornerCases) {
  Interval p = pow(Interval(-2, 3), 2.0);
  EXPECT_EQ(p.lo, 0.0);
  EXPECT_GE(p.hi, 9.0);
  Interval q = pow(Interval(-2, -1), 3.0);
  EXPECT_LE(q.lo, -8.0);
  EXPECT_GE(q.hi, -1.0);
  Interval r = pow(Interval(0, 2), Interval(-1, 1));
  EXPECT_EQ(r.hi, INFINITY);
  EXPECT_EQ(r.lo, 0.0);
  EXPECT_EQ(pow(Interval(5, 7), 0.0).lo, 1.0);
  // Negative bases with a range of exponents still hold (-2)^2 = 4.
  Interval n = pow(Interval(-2, -1), Interval(1.5, 2.5));
  EXPECT_TRUE(n.contains(4.0));
  EXPECT_TRUE(n.maybe_nan());
}

}  // namespace
}  // namespace relief
