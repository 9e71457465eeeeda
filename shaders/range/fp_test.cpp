// fp.h's rounding of double bounds outward to float: the one copy the box
// cache and the Embree adapter share.
#include "shaders/range/fp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace relief {
namespace {

constexpr float kFloatInf = std::numeric_limits<float>::infinity();
constexpr float kFloatMax = std::numeric_limits<float>::max();

TEST(FloatRounding, BracketsEveryDoubleWithinOneFloatUlp) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(-10, 10);
  for (int i = 0; i < 10000; ++i) {
    double x = uni(rng) * std::pow(10.0, static_cast<int>(uni(rng) * 3));
    float lo = fp::to_float_down(x), hi = fp::to_float_up(x);
    ASSERT_LE(static_cast<double>(lo), x);
    ASSERT_GE(static_cast<double>(hi), x);
    ASSERT_GT(static_cast<double>(std::nextafter(lo, kFloatInf)), x);
    ASSERT_LT(static_cast<double>(std::nextafter(hi, -kFloatInf)), x);
  }
}

TEST(FloatRounding, KeepsValuesThatAreFloats) {
  for (float f : {0.0f, -0.0f, 1.0f, -3.5f, 0x1p-149f, kFloatMax, kFloatInf, -kFloatInf}) {
    EXPECT_EQ(fp::to_float_down(f), f);
    EXPECT_EQ(fp::to_float_up(f), f);
  }
}

TEST(FloatRounding, OverflowAndNaNWidenOutward) {
  EXPECT_EQ(fp::to_float_down(1e300), kFloatMax);
  EXPECT_EQ(fp::to_float_up(1e300), kFloatInf);
  EXPECT_EQ(fp::to_float_down(-1e300), -kFloatInf);
  EXPECT_EQ(fp::to_float_up(-1e300), -kFloatMax);
  EXPECT_EQ(fp::to_float_down(std::nan("")), -kFloatInf);
  EXPECT_EQ(fp::to_float_up(std::nan("")), kFloatInf);
  // Below the smallest float subnormal, still on the right side of zero.
  EXPECT_EQ(fp::to_float_down(1e-300), 0.0f);
  EXPECT_EQ(fp::to_float_up(1e-300), 0x1p-149f);
  EXPECT_EQ(fp::to_float_down(-1e-300), -0x1p-149f);
}

}  // namespace
}  // namespace relief
