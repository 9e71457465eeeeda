// Symbolic derivatives for the lowering (see lowerer.h): Du, Dv, Deriv,
// area and filterstep's default width differentiate their operand here, op
// by op, into ordinary instructions.
#include <cmath>

#include "shaders/compile/lowerer.h"

namespace relief::shading::detail {

/// The chain rule over the instructions that computed a value, along one
/// axis, with a memo so that a shared subexpression is differentiated once.
struct Lowerer::DerivativeRules {
  Lowerer& l;
  int axis;
  std::unordered_map<Reg, Reg>& memo;
  int depth;

  Reg zero() { return l.k(0.0); }
  Reg d(Reg y) { return l.derivative(y, axis, memo, depth + 1); }
  bool is_zero(Reg y) { return l.b_.is_constant(y) && l.b_.constant_value(y) == 0.0; }
  /// f'(a) * da, skipping f' where da is 0 (most operands do not vary).
  template <class F>
  Reg times(Reg da, F&& f) {
    return is_zero(da) ? zero() : l.op(Op::kMul, f(), da);
  }
  Reg pick(Reg cond, Reg t, Reg e) { return t == e ? t : l.op(Op::kSelect, cond, t, e); }

  Reg input(const std::string& n);
  Reg arithmetic(const tape::Instr& in, Reg x);
  Reg transcendental(const tape::Instr& in, Reg x);
  Reg piecewise(const tape::Instr& in);
};

/// A global's derivative: P and I read dPdu/dPdv, s and t the shape's
/// dsdu .. dtdv, u and v are 1 or 0, E and dsdu .. dtdv 0 (du, dv and time
/// are constants); kNoReg for the others (N, Ng, dPdu, ...).
Reg Lowerer::DerivativeRules::input(const std::string& n) {
  if (n == "u") return l.k(axis == 0 ? 1.0 : 0.0);
  if (n == "v") return l.k(axis == 1 ? 1.0 : 0.0);
  if (n == "s") return l.input1(axis == 0 ? "dsdu" : "dsdv");
  if (n == "t") return l.input1(axis == 0 ? "dtdu" : "dtdv");
  if (n.rfind("E.", 0) == 0 || n.rfind("ds", 0) == 0 || n.rfind("dt", 0) == 0) return zero();
  if (n.size() == 3 && (n[0] == 'P' || n[0] == 'I') && n[1] == '.')
    return l.input1((axis == 0 ? "dPdu" : "dPdv") + n.substr(1));
  return tape::kNoReg;
}

Reg Lowerer::DerivativeRules::arithmetic(const tape::Instr& in, Reg x) {
  const Reg a = in.a, b = in.b;
  switch (in.op) {
    case Op::kCopy:
      return d(a);
    case Op::kNeg:
      return l.op(Op::kNeg, d(a));
    case Op::kAdd:
      return l.op(Op::kAdd, d(a), d(b));
    case Op::kSub:
      return l.op(Op::kSub, d(a), d(b));
    case Op::kMul:
      return l.op(Op::kAdd, times(d(a), [&] { return b; }), times(d(b), [&] { return a; }));
    case Op::kDiv:  // (a' - x b') / b
      return l.op(Op::kDiv, l.op(Op::kSub, d(a), times(d(b), [&] { return x; })), b);
    case Op::kSqr:
      return times(d(a), [&] { return l.op(Op::kMul, l.k(2.0), a); });
    case Op::kSqrt:
      return times(d(a), [&] { return l.op(Op::kDiv, l.k(0.5), x); });
    case Op::kInverseSqrt:  // -x / (2 a)
      return times(d(a), [&] { return l.op(Op::kDiv, l.op(Op::kMul, l.k(-0.5), x), a); });
    case Op::kMix:  // a + c (b - a)
      return l.op(Op::kAdd,
                  l.op(Op::kAdd, d(a), times(l.op(Op::kSub, d(b), d(a)), [&] { return in.c; })),
                  times(d(in.c), [&] { return l.op(Op::kSub, b, a); }));
    case Op::kRadians:
      return times(d(a), [&] { return l.k(M_PI / 180.0); });
    case Op::kDegrees:
      return times(d(a), [&] { return l.k(180.0 / M_PI); });
    default:
      return transcendental(in, x);
  }
}

Reg Lowerer::DerivativeRules::transcendental(const tape::Instr& in, Reg x) {
  const Reg a = in.a, b = in.b;
  auto one_over = [&](Reg y) { return l.op(Op::kDiv, l.k(1.0), y); };
  switch (in.op) {
    case Op::kExp:
      return times(d(a), [&] { return x; });
    case Op::kLog:
      return times(d(a), [&] { return one_over(a); });
    case Op::kPow:
      if (l.b_.is_constant(b)) {
        double e = l.b_.constant_value(b);
        return times(d(a), [&] { return l.op(Op::kMul, l.k(e), l.op(Op::kPow, a, l.k(e - 1.0))); });
      }
      if (l.b_.is_constant(a))
        return times(d(b), [&] { return l.op(Op::kMul, x, l.op(Op::kLog, a)); });
      return tape::kNoReg;
    case Op::kSin:
      return times(d(a), [&] { return l.op(Op::kCos, a); });
    case Op::kCos:
      return times(d(a), [&] { return l.op(Op::kNeg, l.op(Op::kSin, a)); });
    case Op::kTan:
      return times(d(a), [&] { return l.op(Op::kAdd, l.k(1.0), l.op(Op::kSqr, x)); });
    case Op::kAsin:
    case Op::kAcos: {
      Reg g = times(d(a), [&] {
        return l.op(Op::kInverseSqrt, l.op(Op::kSub, l.k(1.0), l.op(Op::kSqr, a)));
      });
      return in.op == Op::kAsin ? g : l.op(Op::kNeg, g);
    }
    case Op::kAtan:
      return times(d(a), [&] { return one_over(l.op(Op::kAdd, l.k(1.0), l.op(Op::kSqr, a))); });
    case Op::kAtan2:  // atan2(a, b): (b a' - a b') / (a^2 + b^2)
      return l.op(Op::kDiv,
                  l.op(Op::kSub, times(d(a), [&] { return b; }), times(d(b), [&] { return a; })),
                  l.op(Op::kAdd, l.op(Op::kSqr, a), l.op(Op::kSqr, b)));
    default:
      return piecewise(in);
  }
}

Reg Lowerer::DerivativeRules::piecewise(const tape::Instr& in) {
  const Reg a = in.a, b = in.b, c = in.c;
  switch (in.op) {
    case Op::kAbs:
      return times(d(a), [&] { return l.op(Op::kSign, a); });
    case Op::kSign:
    case Op::kFloor:
    case Op::kCeil:
    case Op::kRound:
    case Op::kStep:
    case Op::kLt:
    case Op::kLe:
    case Op::kEq:
    case Op::kNe:
    case Op::kAnd:
    case Op::kOr:
    case Op::kNot:
    case Op::kCellnoise1:
    case Op::kCellnoise2:
    case Op::kCellnoise3:
      return zero();  // piecewise constant: 0 wherever it has a derivative
    case Op::kMod:    // a - b floor(a / b)
      return l.op(Op::kSub, d(a),
                  times(d(b), [&] { return l.op(Op::kFloor, l.op(Op::kDiv, a, b)); }));
    case Op::kMin:
      return pick(l.op(Op::kLt, a, b), d(a), d(b));
    case Op::kMax:
      return pick(l.op(Op::kLt, b, a), d(a), d(b));
    case Op::kClamp:  // clamp(a, lo = b, hi = c)
      return pick(l.op(Op::kLt, a, b), d(b), pick(l.op(Op::kLt, c, a), d(c), d(a)));
    case Op::kSelect:
      return pick(a, d(b), d(c));
    case Op::kSmoothstep: {
      if (!l.b_.is_constant(a) || !l.b_.is_constant(b)) return tape::kNoReg;
      double w = l.b_.constant_value(b) - l.b_.constant_value(a);
      if (!(w > 0)) return tape::kNoReg;
      return times(d(c), [&] {  // 6 t (1 - t) / w, t clamped to [0, 1]
        Reg t = l.op(Op::kClamp, l.op(Op::kDiv, l.op(Op::kSub, c, a), l.k(w)), l.k(0.0), l.k(1.0));
        return l.op(Op::kMul, l.op(Op::kMul, l.k(6.0 / w), t), l.op(Op::kSub, l.k(1.0), t));
      });
    }
    default:
      return tape::kNoReg;  // noise, textures, derivatives, index checks
  }
}

/// d x / d u (axis 0) or d x / d v (axis 1), differentiated symbolically
/// through the instructions that computed x (the chain rule, op by op), so
/// that every domain evaluates the same expression and the range domains
/// bound it as soundly as any other. Where the rules stop (noise, textures,
/// a value merged by control flow, N, a second derivative, a chain deeper
/// than 256), the kDu/kDv opcode stands in for that operand: exact in Dual,
/// unbounded under ranges.
Reg Lowerer::derivative(Reg x, int axis) {
  std::unordered_map<Reg, Reg> memo;
  return derivative(x, axis, memo, 0);
}

Reg Lowerer::derivative(Reg x, int axis, std::unordered_map<Reg, Reg>& memo, int depth) {
  if (auto it = memo.find(x); it != memo.end()) return it->second;
  using Kind = tape::Builder::Definition::Kind;
  constexpr int kMaxDepth = 256;
  tape::Builder::Definition def = b_.definition(x);
  DerivativeRules rules{*this, axis, memo, depth};
  Reg r = tape::kNoReg;
  if (def.kind == Kind::kConstant) r = k(0.0);
  if (def.kind == Kind::kInput) r = rules.input(def.input);
  if (def.kind == Kind::kComputed && depth <= kMaxDepth) r = rules.arithmetic(def.ins, x);
  if (r == tape::kNoReg) r = op(axis == 0 ? Op::kDu : Op::kDv, x);
  memo[x] = r;
  return r;
}

}  // namespace relief::shading::detail
