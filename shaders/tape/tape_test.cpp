// The tape: folding, CSE, DCE, structured control flow, budgets, and one test
// that walks every opcode in every domain.
#include <gtest/gtest.h>

#include <cmath>

#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "shaders/tape/tape.h"

namespace relief::tape {
namespace {

TEST(Tape, FoldsConstantsAndSharesSubexpressions) {
  Builder b;
  Reg x = b.input("x");
  Reg two = b.constant(2.0);
  Reg four = b.emit(Op::kMul, two, two);  // folded
  EXPECT_TRUE(b.is_constant(four));
  EXPECT_EQ(b.constant_value(four), 4.0);
  Reg s1 = b.emit(Op::kSin, x);
  Reg s2 = b.emit(Op::kSin, x);
  EXPECT_EQ(s1, s2);
  Reg p1 = b.emit(Op::kAdd, s1, four), p2 = b.emit(Op::kAdd, four, s1);  // commutative
  EXPECT_EQ(p1, p2);
  b.set_output("y", {p1});
  Tape t = b.finish();
  EXPECT_EQ(t.length(), 2u);  // sin, add
}

TEST(Tape, FoldedTranscendentalsStayRigorous) {
  Builder b;
  Reg c = b.emit(Op::kSin, b.constant(0.5));
  ASSERT_TRUE(b.is_constant(c));
  b.set_output("y", {c});
  Tape t = b.finish();
  const Constant& k = t.constants[0];
  long double exact = std::sin(0.5L);
  EXPECT_LE((long double)k.iv.lo, exact);
  EXPECT_GE((long double)k.iv.hi, exact);
  EXPECT_EQ(k.d, std::sin(0.5));
}

TEST(Tape, DeadCodeIsRemovedPerOutputSet) {
  Builder b;
  Reg x = b.input("x");
  Reg p = b.emit(Op::kMul, b.emit(Op::kSin, x), x);
  Reg n = b.emit(Op::kSqrt, b.emit(Op::kExp, b.emit(Op::kCos, x)));
  b.set_output("P", {p});
  b.set_output("N", {n});
  Tape all = b.finish();
  Tape bound = b.finish({"P"});
  EXPECT_EQ(all.length(), 5u);
  EXPECT_EQ(bound.length(), 2u);
  Evaluator<double> e1(all), e2(bound);
  e1.set_input("x", 0.7);
  e2.set_input("x", 0.7);
  e1.run();
  e2.run();
  EXPECT_EQ(e1.reg((*all.find_output("P"))[0]), e2.reg((*bound.find_output("P"))[0]));
}

/// y = x < 0.5 ? sin(x) : x*x ; loop: k = 0; while (k < 3) { y = y + k; k = k + 1 }
Tape branchy() {
  Builder b;
  Reg x = b.input("x");
  Reg cond = b.emit(Op::kLt, x, b.constant(0.5));
  b.begin_if(cond);
  Reg t = b.emit(Op::kSin, x);
  b.begin_else();
  Reg e = b.emit(Op::kMul, x, x);
  Reg y = b.end_if({{t, e}})[0];
  std::vector<Reg> v = b.begin_loop({y, b.constant(0.0)});
  b.loop_condition(b.emit(Op::kLt, v[1], b.constant(3.0)));
  Reg y2 = b.emit(Op::kAdd, v[0], v[1]);
  Reg k2 = b.emit(Op::kAdd, v[1], b.constant(1.0));
  b.end_loop({y2, k2});
  b.set_output("y", {v[0]});
  return b.finish();
}

TEST(Tape, ControlFlowInFloat) {
  Tape t = branchy();
  Evaluator<double> e(t);
  for (double x : {0.2, 0.8}) {
    e.set_input("x", x);
    e.run();
    double want = (x < 0.5 ? std::sin(x) : x * x) + 0 + 1 + 2;
    EXPECT_DOUBLE_EQ(e.reg((*t.find_output("y"))[0]), want);
  }
}

TEST(Tape, UndecidedBranchMergesAndFlags) {
  Tape t = branchy();
  Evaluator<Interval> e(t);
  e.set_input("x", Interval(0.3, 0.7));
  e.run();
  Interval y = e.reg((*t.find_output("y"))[0]);
  EXPECT_TRUE(y.discontinuous());
  for (double x = 0.3; x <= 0.7; x += 0.01) {
    double v = (x < 0.5 ? std::sin(x) : x * x) + 3;
    EXPECT_TRUE(y.contains(v)) << x;
  }
  Evaluator<ReducedAffine> r(t);
  r.set_input("x", ReducedAffine::variable(0.1, 0.2, 0));
  r.run();
  ReducedAffine ry = r.reg((*t.find_output("y"))[0]);
  EXPECT_FALSE(ry.discontinuous()) << ry.x0 << " " << ry.err;  // decided: x < 0.5
}

TEST(Tape, UndecidableLoopMergesUpToTheCapThenIsUnbounded) {
  // while (x > 0.001) x = x * 0.5: the trip count depends on x.
  Builder b;
  Reg x = b.input("x");
  std::vector<Reg> v = b.begin_loop({x});
  b.loop_condition(b.emit(Op::kLt, b.constant(0.001), v[0]));
  b.end_loop({b.emit(Op::kMul, v[0], b.constant(0.5))});
  b.set_output("x", {v[0]});
  Tape t = b.finish();
  Evaluator<Interval> e(t);
  e.set_input("x", Interval(0.5, 1.0));
  e.run();
  Interval r = e.reg((*t.find_output("x"))[0]);
  EXPECT_TRUE(r.discontinuous());
  EXPECT_TRUE(r.contains(0.5 / 512) && r.contains(1.0 / 1024));  // every exit value
  // The exit state is not narrowed by the condition: the last undecided
  // iteration's whole state is merged, [1/1024, 1/512].
  EXPECT_LE(r.hi, 1.0 / 512 + 1e-12);
  // A loop that never decides: past the cap the result is unbounded, no hang.
  Builder b2;
  Reg y = b2.input("y");
  std::vector<Reg> w = b2.begin_loop({y});
  b2.loop_condition(b2.emit(Op::kLt, w[0], b2.constant(0.5)));
  b2.end_loop({b2.emit(Op::kMul, w[0], b2.constant(1.0000001))});
  b2.set_output("y", {w[0]});
  Tape t2 = b2.finish();
  Evaluator<Interval> e2(t2);
  e2.set_input("y", Interval(0.0, 1.0));
  e2.run();
  EXPECT_FALSE(e2.reg((*t2.find_output("y"))[0]).bounded());
}

TEST(Tape, RunawayLoopExceedsTheBudget) {
  Builder b;
  Reg y = b.input("y");
  std::vector<Reg> w = b.begin_loop({y});
  b.loop_condition(b.emit(Op::kLt, b.constant(0.0), w[0]));
  b.end_loop({b.emit(Op::kAdd, w[0], b.constant(1.0))});
  b.set_output("y", {w[0]});
  Tape t = b.finish();
  EvalOptions opt;
  opt.instruction_budget = 10000;
  opt.shader_name = "spin";
  Evaluator<double> e(t, opt);
  e.set_input("y", 1.0);
  try {
    e.run();
    FAIL() << "no budget error";
  } catch (const EvalError& err) {
    EXPECT_NE(std::string(err.what()).find("spin"), std::string::npos);
    EXPECT_NE(std::string(err.what()).find("budget"), std::string::npos);
  }
}

/// A loop that never ends, nested in an if, with a small budget.
Tape runaway_tape() {
  Builder b;
  Reg y = b.input("y");
  b.begin_if(b.emit(Op::kLt, b.constant(0.0), y));
  std::vector<Reg> w = b.begin_loop({y});
  b.loop_condition(b.emit(Op::kLt, b.constant(0.0), w[0]));
  b.end_loop({b.emit(Op::kAdd, w[0], b.constant(1.0))});
  b.begin_else();
  Reg out = b.end_if({{w[0], y}})[0];
  b.set_output("y", {out});
  return b.finish();
}

TEST(Tape, TryRunReportsTheBudgetAsAStatus) {
  Tape t = runaway_tape();
  EvalOptions opt;
  opt.instruction_budget = 10000;
  Evaluator<double> status_ev(t, opt), throwing_ev(t, opt);
  status_ev.set_input("y", 1.0);
  throwing_ev.set_input("y", 1.0);
  EXPECT_EQ(status_ev.try_run(), EvalStatus::kOverBudget);
  EXPECT_THROW(throwing_ev.run(), EvalError);
  // Both stop at the same instruction.
  EXPECT_EQ(status_ev.ops(), throwing_ev.ops());
  EXPECT_GT(status_ev.ops(), opt.instruction_budget);
  // The evaluator stays usable: a run that ends is kOk.
  status_ev.set_input("y", -1.0);
  EXPECT_EQ(status_ev.try_run(), EvalStatus::kOk);
  Evaluator<Interval> range_ev(t, opt);
  range_ev.set_input("y", Interval(1.0, 2.0));
  EXPECT_EQ(range_ev.try_run(), EvalStatus::kOverBudget);
}

/// Every computing opcode, every domain: the range domains hold the double
/// value at sampled points, and the point domains agree with double.
template <class T>
T make(double lo, double hi, int axis);
template <>
double make<double>(double lo, double hi, int) {
  return 0.5 * (lo + hi);
}
template <>
float make<float>(double lo, double hi, int) {
  return float(0.5 * (lo + hi));
}
template <>
Dual make<Dual>(double lo, double hi, int axis) {
  return Dual::variable(0.5 * (lo + hi), axis);
}
template <>
Interval make<Interval>(double lo, double hi, int) {
  return Interval(lo, hi);
}
template <>
ReducedAffine make<ReducedAffine>(double lo, double hi, int axis) {
  return ReducedAffine::variable(lo, hi, axis);
}
template <>
Affine make<Affine>(double lo, double hi, int axis) {
  return Affine::variable(lo, hi, axis == 0 ? kSymbolU : kSymbolV);
}

template <class T>
void walk_every_opcode() {
  for (int o = 0; o < kOpCount; ++o) {
    Op op = static_cast<Op>(o);
    if (is_control(op)) continue;
    Builder b;
    Reg x = b.input("x"), y = b.input("y");
    Reg z = b.emit(Op::kAdd, x, y);
    std::uint32_t imm = b.immediate(3.0);
    b.immediate(2.0);
    b.immediate(4.0);
    if (op == Op::kCheckIndex) imm = b.index_check(IndexCheck{1, "'a' at t.sl:1:1"});
    Reg r = b.emit(op, x, y, z, imm);
    b.set_output("r", {r});
    Tape t = b.finish();
    // kCopy is never emitted: the builder forwards its operand.
    if (op != Op::kCopy) {
      ASSERT_GE(t.length(), 1u) << op_name(op);
    }
    Evaluator<T> e(t);
    e.set_input("x", make<T>(0.21, 0.23, 0));
    e.set_input("y", make<T>(0.61, 0.64, 1));
    e.run();
    Interval range = range_of(e.reg((*t.find_output("r"))[0]));
    Evaluator<double> d(t);
    for (double px : {0.21, 0.22, 0.23})
      for (double py : {0.61, 0.625, 0.64}) {
        d.set_input("x", px);
        d.set_input("y", py);
        d.run();
        double v = d.reg((*t.find_output("r"))[0]);
        if constexpr (is_range_domain_v<T>) {
          if (op != Op::kDu && op != Op::kDv) {
            EXPECT_TRUE(range.contains(v)) << op_name(op) << " " << v;
          }
        }
      }
    if constexpr (!is_range_domain_v<T>) {
      d.set_input("x", 0.22);
      d.set_input("y", 0.625);
      d.run();
      double v = d.reg((*t.find_output("r"))[0]);
      if (op != Op::kDu && op != Op::kDv) {
        EXPECT_NEAR(range.lo, v, 1e-5 * (1 + std::fabs(v))) << op_name(op);
      }
    }
  }
}

TEST(Tape, EveryOpcodeInEveryDomain) {
  walk_every_opcode<double>();
  walk_every_opcode<float>();
  walk_every_opcode<Dual>();
  walk_every_opcode<Interval>();
  walk_every_opcode<ReducedAffine>();
  walk_every_opcode<Affine>();
}

template <class T>
EvalStatus check_index_at(const Tape& t, double x) {
  Evaluator<T> e(t);
  e.set_input("x", T(x));
  return e.try_run();
}

TEST(Tape, CheckIndexStopsPointDomainsOutsideItsArray) {
  Builder b;
  Reg x = b.input("x");
  Reg i = b.emit(Op::kCheckIndex, x, x, kNoReg, b.index_check(IndexCheck{3, "'a' at t.sl:2:5"}));
  b.set_output("r", {b.emit(Op::kMul, i, b.constant(2.0))});
  Tape t = b.finish();
  ASSERT_EQ(t.index_checks.size(), 1u);
  for (double ok : {0.0, 1.5, 2.999}) {
    EXPECT_EQ(check_index_at<double>(t, ok), EvalStatus::kOk) << ok;
    EXPECT_EQ(check_index_at<float>(t, ok), EvalStatus::kOk) << ok;
    EXPECT_EQ(check_index_at<Dual>(t, ok), EvalStatus::kOk) << ok;
  }
  for (double bad : {-0.01, 3.0, 7.0, std::nan("")}) {
    EXPECT_EQ(check_index_at<double>(t, bad), EvalStatus::kIndexOutOfBounds) << bad;
    EXPECT_EQ(check_index_at<float>(t, bad), EvalStatus::kIndexOutOfBounds) << bad;
    EXPECT_EQ(check_index_at<Dual>(t, bad), EvalStatus::kIndexOutOfBounds) << bad;
    // Ranges clamp their candidates instead (the lowering's select tree).
    EXPECT_EQ(check_index_at<Interval>(t, bad), EvalStatus::kOk) << bad;
    EXPECT_EQ(check_index_at<ReducedAffine>(t, bad), EvalStatus::kOk) << bad;
    EXPECT_EQ(check_index_at<Affine>(t, bad), EvalStatus::kOk) << bad;
  }
  EvalOptions eo;
  eo.shader_name = "s";
  Evaluator<double> e(t, eo);
  e.set_input("x", 4.5);
  EXPECT_EQ(e.try_run(), EvalStatus::kIndexOutOfBounds);
  EXPECT_EQ(e.stop_message(),
            "s: array index 4.5 is out of bounds for 'a' at t.sl:2:5 (3 elements)");
  e.set_input("x", 1.0);
  e.run();
  EXPECT_EQ(e.stop_message(), "");
  EXPECT_EQ(e.reg((*t.find_output("r"))[0]), 2.0);
  // A constant index is never folded away: the lowering resolves those.
  Builder c;
  Reg k = c.emit(Op::kCheckIndex, c.constant(5.0), c.constant(5.0), kNoReg,
                 c.index_check(IndexCheck{3, ""}));
  EXPECT_FALSE(c.is_constant(k));
}

TEST(Tape, DualDerivatives) {
  Builder b;
  Reg u = b.input("u");
  Reg s = b.emit(Op::kMul, b.emit(Op::kSin, u), u);
  b.set_output("du", {b.emit(Op::kDu, s)});
  Tape t = b.finish();
  Evaluator<Dual> e(t);
  e.set_input("u", Dual::variable(0.4, 0));
  e.run();
  EXPECT_NEAR(e.reg((*t.find_output("du"))[0]).v, std::cos(0.4) * 0.4 + std::sin(0.4), 1e-15);
}

}  // namespace
}  // namespace relief::tape
