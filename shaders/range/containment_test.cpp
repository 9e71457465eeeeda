// Randomized containment: for every operation of every range domain, the
// bound must hold the exact value at every sampled point of the operands'
// ranges. Points are picked adversarially two times in three (corners, edges,
// and the operation's extrema, jumps and poles, nudged by an ulp), the exact
// value is computed in long double, and random expression trees of depth up
// to 8 are checked the same way. RELIEF_LONG_TESTS=1 runs 100x more.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "shaders/range/range.h"
#include "shaders/range/test_ops.h"

namespace relief::testing {
namespace {

int scale() {
  const char* e = std::getenv("RELIEF_LONG_TESTS");
  return (e && std::string(e) == "1") ? 100 : 1;
}

/// A cell [u0,u1] x [v0,v1] and the operands x = a + b u + c v, y likewise.
struct Case {
  double u0, u1, v0, v1;
  double xa, xb, xc, ya, yb, yc;
};

template <class T>
struct Inputs;
template <>
struct Inputs<Interval> {
  static Interval u(const Case& k) { return Interval(k.u0, k.u1); }
  static Interval v(const Case& k) { return Interval(k.v0, k.v1); }
};
template <>
struct Inputs<ReducedAffine> {
  static ReducedAffine u(const Case& k) { return ReducedAffine::variable(k.u0, k.u1, 0); }
  static ReducedAffine v(const Case& k) { return ReducedAffine::variable(k.v0, k.v1, 1); }
};
template <>
struct Inputs<Affine> {
  static Affine u(const Case& k) { return Affine::variable(k.u0, k.u1, kSymbolU); }
  static Affine v(const Case& k) { return Affine::variable(k.v0, k.v1, kSymbolV); }
};

class Sampler {
 public:
  explicit Sampler(unsigned seed) : rng_(seed) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }
  /// A width from 1e-6 to 10, log-uniform; sometimes exactly 0.
  double width() {
    if (pick(20) == 0) return 0.0;
    return std::pow(10.0, uniform(-6.0, 1.0));
  }
  double coef() {
    switch (pick(6)) {
      case 0:
        return 0.0;
      case 1:
        return 1.0;
      case 2:
        return -1.0;
      default:
        return uniform(-3.0, 3.0);
    }
  }
  Case make_case() {
    Case k;
    double cu = pick(4) == 0 ? uniform(-100, 100) : uniform(-3, 3);
    double cv = uniform(-3, 3);
    double wu = width(), wv = width();
    k.u0 = cu - wu / 2;
    k.u1 = cu + wu / 2;
    k.v0 = cv - wv / 2;
    k.v1 = cv + wv / 2;
    k.xa = uniform(-2, 2);
    k.xb = coef();
    k.xc = coef();
    k.ya = uniform(-2, 2);
    k.yb = coef();
    k.yc = coef();
    if (k.xb == 0 && k.xc == 0) k.xb = 1;
    return k;
  }
  /// A point of the cell: 2 times in 3 a corner, an edge, or a point where
  /// x hits one of the operation's critical values (nudged by an ulp).
  void point(const Case& k, const std::vector<LD>& crit, double& u, double& v) {
    u = uniform(k.u0, k.u1);
    v = uniform(k.v0, k.v1);
    int mode = pick(6);
    if (mode == 0) {
      u = pick(2) ? k.u0 : k.u1;
      v = pick(2) ? k.v0 : k.v1;
    } else if (mode == 1) {
      (pick(2) ? u : v) = pick(2) ? (pick(2) ? k.u0 : k.u1) : (pick(2) ? k.v0 : k.v1);
      u = std::clamp(u, k.u0, k.u1);
      v = std::clamp(v, k.v0, k.v1);
    } else if (mode <= 3 && k.xb != 0.0) {
      // Solve a + b u + c v = crit for u.
      LD target = crit[pick(static_cast<int>(crit.size()))];
      LD us = (target - k.xa - LD(k.xc) * v) / k.xb;
      double ud = static_cast<double>(us);
      int nudge = pick(3) - 1;
      if (nudge) ud = std::nextafter(ud, nudge > 0 ? fp::kInf : -fp::kInf);
      if (ud >= k.u0 && ud <= k.u1) u = ud;
    }
  }

 private:
  std::mt19937_64 rng_;
};

struct Tally {
  long samples = 0;
  long violations = 0;
  std::string first;
};

/// Checks one exact value against a bound. A NaN exact value needs kMaybeNaN
/// (or an unbounded range); an infinite one needs that side unbounded.
void check(const Interval& r, LD exact, Tally& t, const std::string& what) {
  ++t.samples;
  bool ok;
  if (std::isnan(exact)) {
    ok = r.maybe_nan() || (r.lo == -fp::kInf && r.hi == fp::kInf);
  } else if (std::isinf(exact)) {
    ok = exact > 0 ? r.hi == fp::kInf : r.lo == -fp::kInf;
  } else {
    ok = LD(r.lo) <= exact && exact <= LD(r.hi);
  }
  if (!ok) {
    if (t.violations == 0) t.first = what;
    ++t.violations;
  }
}

std::string describe(const char* domain, const char* op, const Case& k, double u, double v,
                     const Interval& r, LD exact) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%s %s cell u[%.17g,%.17g] v[%.17g,%.17g] x=%.17g%+.17g*u%+.17g*v "
                "y=%.17g%+.17g*u%+.17g*v at u=%.17g v=%.17g: bound [%.17g,%.17g] exact %.20Lg",
                domain, op, k.u0, k.u1, k.v0, k.v1, k.xa, k.xb, k.xc, k.ya, k.yb, k.yc, u, v, r.lo,
                r.hi, exact);
  return buf;
}

template <class T>
const char* domain_name();
template <>
const char* domain_name<Interval>() {
  return "Interval";
}
template <>
const char* domain_name<ReducedAffine>() {
  return "ReducedAffine";
}
template <>
const char* domain_name<Affine>() {
  return "Affine";
}

template <class T>
class Containment : public ::testing::Test {};
using Domains = ::testing::Types<Interval, ReducedAffine, Affine>;
TYPED_TEST_SUITE(Containment, Domains);

TYPED_TEST(Containment, EveryOperation) {
  using T = TypeParam;
  const int cells = 1000 * scale();
  const int points = 24;
  long total = 0;
  for (int o = 0; o < static_cast<int>(Op::kLast); ++o) {
    Op op = static_cast<Op>(o);
    if (op == Op::kLastUnary) continue;
    Sampler s(1234 + o);
    Tally t;
    std::vector<LD> crit = critical_points(op);
    for (int c = 0; c < cells; ++c) {
      AffineSymbols::reset();
      Case k = s.make_case();
      T u = Inputs<T>::u(k), v = Inputs<T>::v(k);
      T x = T(k.xa) + u * k.xb + v * k.xc;
      T y = T(k.ya) + u * k.yb + v * k.yc;
      Interval r = range_of(apply_op(op, x, y));
      for (int p = 0; p < points; ++p) {
        double pu, pv;
        s.point(k, crit, pu, pv);
        LD ex = LD(k.xa) + LD(k.xb) * pu + LD(k.xc) * pv;
        LD ey = LD(k.ya) + LD(k.yb) * pu + LD(k.yc) * pv;
        LD exact = exact_op(op, ex, ey);
        long before = t.violations;
        check(r, exact, t, "");
        if (t.violations == 1 && before == 0) {
          t.first = describe(domain_name<T>(), op_name(op), k, pu, pv, r, exact);
        }
      }
    }
    EXPECT_EQ(t.violations, 0) << t.violations << " of " << t.samples
                               << " violate; first: " << t.first;
    total += t.samples;
  }
  std::printf("[containment] %s: %ld samples over %d operations\n", domain_name<T>(), total,
              static_cast<int>(Op::kLast) - 1);
  EXPECT_GE(total, 300000L);
}

// ---- random expression trees ----
struct Node {
  Op op;
  int a = -1, b = -1;  // children; leaves use op kLast with leaf id in a
  double constant = 0;
};

/// Ops safe to nest (no rare-path only ops); every op appears at some depth.
const Op kTreeOps[] = {Op::kAdd,         Op::kSub,        Op::kMul,        Op::kDiv,   Op::kSqr,
                       Op::kSqrt,        Op::kExp,        Op::kLog,        Op::kSin,   Op::kCos,
                       Op::kAtan,        Op::kAbs,        Op::kMin,        Op::kMax,   Op::kNeg,
                       Op::kFloor,       Op::kMod,        Op::kPow17,      Op::kTan,   Op::kAsin,
                       Op::kStep,        Op::kSnoise2,    Op::kRecip,      Op::kAtan2, Op::kPowHalf,
                       Op::kSmoothConst, Op::kCellnoise1, Op::kInverseSqrt};

struct Tree {
  std::vector<Node> nodes;  // children before parents; root last
  int build(Sampler& s, int depth) {
    Node n;
    if (depth == 0 || s.pick(5) == 0) {
      n.op = Op::kLast;
      n.a = s.pick(3);  // u, v or a constant
      n.constant = s.uniform(-2, 2);
    } else {
      n.op = kTreeOps[s.pick(sizeof(kTreeOps) / sizeof(kTreeOps[0]))];
      n.a = build(s, depth - 1);
      n.b = is_unary(n.op) ? n.a : build(s, depth - 1);
    }
    nodes.push_back(n);
    return static_cast<int>(nodes.size()) - 1;
  }
  template <class T>
  T eval(const T& u, const T& v) const {
    std::vector<T> val(nodes.size());
    for (size_t i = 0; i < nodes.size(); ++i) {
      const Node& n = nodes[i];
      if (n.op == Op::kLast) {
        val[i] = n.a == 0 ? u : (n.a == 1 ? v : T(n.constant));
      } else {
        val[i] = apply_op(n.op, val[n.a], val[n.b]);
      }
    }
    return val.back();
  }
  /// The exact value. `nan_seen`: a node was NaN on the way while all before
  /// it were finite (a later min, max or comparison can turn a NaN back into a
  /// number). `pole_seen`: a node was infinite first (1/0, log 0): the point
  /// is a pole, where the function has no real value to enclose.
  LD exact(LD u, LD v, bool& nan_seen, bool& pole_seen) const {
    std::vector<LD> val(nodes.size());
    nan_seen = false;
    pole_seen = false;
    for (size_t i = 0; i < nodes.size(); ++i) {
      const Node& n = nodes[i];
      if (n.op == Op::kLast) {
        val[i] = n.a == 0 ? u : (n.a == 1 ? v : LD(n.constant));
      } else {
        val[i] = exact_op(n.op, val[n.a], val[n.b]);
      }
      if (!nan_seen && !pole_seen) {
        nan_seen = std::isnan(val[i]);
        pole_seen = std::isinf(val[i]);
      }
    }
    return val.back();
  }
};

TYPED_TEST(Containment, RandomExpressionTrees) {
  using T = TypeParam;
  const int trees = 20000 * scale();
  const int points = 16;
  Sampler s(777);
  Tally t;
  long poles = 0;
  std::vector<LD> none = {0.0L};
  for (int i = 0; i < trees; ++i) {
    Tree tree;
    tree.build(s, 1 + s.pick(8));
    AffineSymbols::reset();
    Case k = s.make_case();
    k.xa = 0;
    k.xb = 1;
    k.xc = 0;
    T r_val = tree.eval(Inputs<T>::u(k), Inputs<T>::v(k));
    Interval r = range_of(r_val);
    for (int p = 0; p < points; ++p) {
      double pu, pv;
      s.point(k, none, pu, pv);
      bool nan_seen, pole_seen;
      LD exact = tree.exact(pu, pv, nan_seen, pole_seen);
      if (pole_seen) {
        ++poles;
        continue;
      }
      // The bound covers real-valued points; a point that met a NaN must be
      // reported through kMaybeNaN instead.
      if (nan_seen) exact = std::numeric_limits<LD>::quiet_NaN();
      long before = t.violations;
      check(r, exact, t, "");
      if (t.violations == 1 && before == 0) {
        t.first =
            describe(domain_name<T>(), "tree", k, pu, pv, r, exact) + " tree #" + std::to_string(i);
      }
    }
  }
  std::printf("[containment] %s trees: %ld samples (%ld more at poles, skipped)\n",
              domain_name<T>(), t.samples, poles);
  EXPECT_EQ(t.violations, 0) << t.violations << " of " << t.samples
                             << " violate; first: " << t.first;
}

}  // namespace
}  // namespace relief::testing
