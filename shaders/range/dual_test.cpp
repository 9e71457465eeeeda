// Dual and the plain domains: values agree with long double, and Dual
// derivatives agree with central differences, for every operation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "shaders/range/range.h"
#include "shaders/range/test_ops.h"

namespace relief::testing {
namespace {

bool smooth_at(Op op) {
  switch (op) {
    case Op::kSign:
    case Op::kFloor:
    case Op::kCeil:
    case Op::kRound:
    case Op::kStepConst:
    case Op::kStep:
    case Op::kCellnoise1:
    case Op::kCellnoise2:
    case Op::kMod:
    case Op::kFaceforwardX:
    case Op::kMin:
    case Op::kMax:
    case Op::kAbs:
    case Op::kClamp:
      return false;
    default:
      return true;
  }
}

TEST(PointDomains, ValuesMatchLongDouble) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> d(-3, 3);
  long checked = 0;
  for (int o = 0; o < static_cast<int>(Op::kLast); ++o) {
    Op op = static_cast<Op>(o);
    if (op == Op::kLastUnary) continue;
    for (int i = 0; i < 2000; ++i) {
      double x = d(rng), y = d(rng);
      LD exact = exact_op(op, x, y);
      if (!std::isfinite(static_cast<double>(exact)) || std::fabs(exact) > 1e12) continue;
      double fd = apply_op<double>(op, x, y);
      float ff = apply_op<float>(op, float(x), float(y));
      Dual dd = apply_op<Dual>(op, Dual(x), Dual(y));
      LD tol = 1e-12L * (1 + std::fabs(exact));
      // Jumps: a double rounding can land on the other side of one.
      if (!smooth_at(op)) {
        LD e2 = exact_op(op, std::nextafter(x, 10.0), y);
        LD e3 = exact_op(op, std::nextafter(x, -10.0), y);
        if (e2 != exact || e3 != exact) continue;
      }
      EXPECT_NEAR(double(fd), double(exact), double(tol)) << op_name(op) << " x=" << x;
      EXPECT_NEAR(double(dd.v), double(exact), double(tol)) << op_name(op) << " x=" << x;
      if (std::isfinite(ff) && std::fabs(exact) < 1e4 && smooth_at(op)) {
        EXPECT_NEAR(ff, double(exact), 2e-4 * (1 + std::fabs(double(exact)))) << op_name(op);
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 50000);
}

TEST(Dual, DerivativesMatchCentralDifferences) {
  std::mt19937_64 rng(10);
  std::uniform_real_distribution<double> d(-2, 2);
  long checked = 0;
  for (int o = 0; o < static_cast<int>(Op::kLast); ++o) {
    Op op = static_cast<Op>(o);
    if (op == Op::kLastUnary || !smooth_at(op)) continue;
    for (int i = 0; i < 500; ++i) {
      double u = d(rng), v = d(rng);
      // x = 0.7u + 0.2v + 0.1, y = -0.3u + 0.9v + 0.5: both depend on u and v.
      auto xval = [](double uu, double vv) { return 0.7 * uu + 0.2 * vv + 0.1; };
      auto yval = [](double uu, double vv) { return -0.3 * uu + 0.9 * vv + 0.5; };
      Dual U = Dual::variable(u, 0), V = Dual::variable(v, 1);
      Dual r = apply_op<Dual>(op, U * 0.7 + V * 0.2 + 0.1, U * -0.3 + V * 0.9 + 0.5);
      if (!std::isfinite(r.v) || std::fabs(r.du) > 1e4 || std::fabs(r.dv) > 1e4) continue;
      const double h = 1e-6;
      auto f = [&](double uu, double vv) {
        return double(exact_op(op, xval(uu, vv), yval(uu, vv)));
      };
      double du = (f(u + h, v) - f(u - h, v)) / (2 * h);
      double dv = (f(u, v + h) - f(u, v - h)) / (2 * h);
      if (!std::isfinite(du) || !std::isfinite(dv)) continue;
      // Skip points next to a kink of the op (tan poles, mod jumps...).
      double du2 = (f(u + 2 * h, v) - f(u - 2 * h, v)) / (4 * h);
      if (std::fabs(du2 - du) > 1e-3 * (1 + std::fabs(du))) continue;
      EXPECT_NEAR(r.du, du, 1e-5 * (1 + std::fabs(du))) << op_name(op) << " u=" << u;
      EXPECT_NEAR(r.dv, dv, 1e-5 * (1 + std::fabs(dv))) << op_name(op) << " v=" << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 10000);
}

TEST(Dual, FlagsReportNaN) {
  EXPECT_EQ(flags_of(sqrt(Dual(-1.0))), kMaybeNaN);
  EXPECT_EQ(flags_of(Dual(1.0)), kNoFlags);
  EXPECT_EQ(flags_of(std::sqrt(-1.0)), kMaybeNaN);
}

}  // namespace
}  // namespace relief::testing
