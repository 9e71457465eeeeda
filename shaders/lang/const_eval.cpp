// Constant folder over the checked AST's canonical form.
#include "shaders/lang/const_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace relief::lang {
namespace {

using Opt = std::optional<ConstValue>;

ConstValue scalar(double x, Type type = Type::kFloat) {
  ConstValue c;
  c.type = type;
  c.v = {x, x, x};
  return c;
}

int width(Type t) { return is_triple(t) ? 3 : 1; }

bool finite(const ConstValue& c) {
  if (c.type == Type::kString) return true;
  for (int i = 0; i < width(c.type); ++i) {
    if (!std::isfinite(c.v[i])) return false;
  }
  return true;
}

template <typename F>
ConstValue componentwise(Type type, const ConstValue& a, const ConstValue& b, F f) {
  ConstValue r;
  r.type = type;
  for (int i = 0; i < 3; ++i) r.v[i] = f(a.v[i], b.v[i]);
  return r;
}

double rsl_mod(double a, double b) { return a - b * std::floor(a / b); }

constexpr double kPi = 3.14159265358979323846;

/// A built-in of one float that folds to fn(x) where `defined` (or always).
struct UnaryFold {
  BuiltinId id;
  double (*fn)(double);
  bool (*defined)(double);
};

// `defined` is written as the negation of the undefined case so that NaN
// arguments go on to fn (and a non-finite result, which is not folded).
const UnaryFold kUnaryFolds[] = {
    {BuiltinId::kSqrt, [](double x) { return std::sqrt(x); }, [](double x) { return !(x < 0); }},
    {BuiltinId::kInverseSqrt, [](double x) { return 1.0 / std::sqrt(x); },
     [](double x) { return !(x <= 0); }},
    {BuiltinId::kExp, [](double t) { return std::exp(t); }, nullptr},
    {BuiltinId::kSin, [](double t) { return std::sin(t); }, nullptr},
    {BuiltinId::kCos, [](double t) { return std::cos(t); }, nullptr},
    {BuiltinId::kTan, [](double t) { return std::tan(t); }, nullptr},
    {BuiltinId::kAsin, [](double x) { return std::asin(x); },
     [](double x) { return !(std::abs(x) > 1); }},
    {BuiltinId::kAcos, [](double x) { return std::acos(x); },
     [](double x) { return !(std::abs(x) > 1); }},
    {BuiltinId::kRadians, [](double x) { return x * (kPi / 180.0); }, nullptr},
    {BuiltinId::kDegrees, [](double x) { return x * (180.0 / kPi); }, nullptr},
    {BuiltinId::kAbs, [](double x) { return std::abs(x); }, nullptr},
    {BuiltinId::kSign, [](double x) { return x > 0   ? 1.0
                                             : x < 0 ? -1.0
                                                     : 0.0; }, nullptr},
    {BuiltinId::kFloor, [](double x) { return std::floor(x); }, nullptr},
    {BuiltinId::kCeil, [](double x) { return std::ceil(x); }, nullptr},
    {BuiltinId::kRound, [](double x) { return std::round(x); }, nullptr},
};

const UnaryFold* unary_fold_of(BuiltinId id) {
  for (const UnaryFold& u : kUnaryFolds)
    if (u.id == id) return &u;
  return nullptr;
}

/// log(x), or log(x, base) for a base that is positive and not 1.
Opt fold_log(double x, const std::vector<ConstValue>& a) {
  if (x <= 0) return std::nullopt;
  if (a.size() == 2) {
    if (a[1].v[0] <= 0 || a[1].v[0] == 1) return std::nullopt;
    return scalar(std::log(x) / std::log(a[1].v[0]));
  }
  return scalar(std::log(x));
}

ConstValue fold_smoothstep(const std::vector<ConstValue>& a) {
  double lo = a[0].v[0], hi = a[1].v[0], t = a[2].v[0];
  if (t <= lo) return scalar(0.0);
  if (t >= hi) return scalar(1.0);
  double u = (t - lo) / (hi - lo);
  return scalar(u * u * (3 - 2 * u));
}

/// min and max of two or more, component by component, from the left.
ConstValue fold_min_max(BuiltinId id, const std::vector<ConstValue>& a) {
  ConstValue r = a[0];
  for (std::size_t k = 1; k < a.size(); ++k) {
    r = componentwise(r.type, r, a[k], [&](double p, double q) {
      return id == BuiltinId::kMin ? std::min(p, q) : std::max(p, q);
    });
  }
  return r;
}

ConstValue fold_clamp(const std::vector<ConstValue>& a) {
  ConstValue r =
      componentwise(a[0].type, a[0], a[1], [](double p, double q) { return std::max(p, q); });
  return componentwise(a[0].type, r, a[2], [](double p, double q) { return std::min(p, q); });
}

ConstValue fold_mix(const std::vector<ConstValue>& a) {
  double t = a[2].v[0];
  return componentwise(a[0].type, a[0], a[1],
                       [t](double p, double q) { return p * (1 - t) + q * t; });
}

/// A pure math built-in of constant arguments; nullopt outside its domain
/// and for the built-ins that do not fold.
Opt fold_call(const Expr& e, const std::vector<ConstValue>& a) {
  double x = a.empty() ? 0.0 : a[0].v[0];
  if (const UnaryFold* u = unary_fold_of(e.builtin)) {
    if (u->defined && !u->defined(x)) return std::nullopt;
    return scalar(u->fn(x));
  }
  switch (e.builtin) {
    case BuiltinId::kPow:
      return scalar(std::pow(x, a[1].v[0]));
    case BuiltinId::kLog:
      return fold_log(x, a);
    case BuiltinId::kAtan:
      return a.size() == 2 ? scalar(std::atan2(x, a[1].v[0])) : scalar(std::atan(x));
    case BuiltinId::kMod:
      if (a[1].v[0] == 0) return std::nullopt;
      return scalar(rsl_mod(x, a[1].v[0]));
    case BuiltinId::kStep:
      return scalar(a[1].v[0] < x ? 0.0 : 1.0);
    case BuiltinId::kSmoothstep:
      return fold_smoothstep(a);
    case BuiltinId::kMin:
    case BuiltinId::kMax:
      return fold_min_max(e.builtin, a);
    case BuiltinId::kClamp:
      return fold_clamp(a);
    case BuiltinId::kMix:
      return fold_mix(a);
    default:
      return std::nullopt;
  }
}

ConstValue boolean(bool v) { return scalar(v ? 1.0 : 0.0, Type::kBool); }

Opt fold_unary(const Expr& e) {
  Opt a = fold_constant(*e.operands[0]);
  if (!a) return std::nullopt;
  if (e.unary_op == UnaryOp::kNeg) {
    ConstValue r = *a;
    r.v = -r.v;
    return r;
  }
  return scalar(a->v[0] == 0 ? 1.0 : 0.0, Type::kBool);
}

/// Division, which does not fold by a zero component.
Opt fold_divide(Type type, const ConstValue& a, const ConstValue& b) {
  for (int i = 0; i < width(b.type); ++i) {
    if (b.v[i] == 0) return std::nullopt;
  }
  return componentwise(type, a, b, [](double p, double q) { return p / q; });
}

bool equal(const ConstValue& a, const ConstValue& b) {
  if (a.type == Type::kString) return a.text == b.text;
  for (int i = 0; i < width(a.type); ++i)
    if (a.v[i] != b.v[i]) return false;
  return true;
}

/// a op b for two folded operands (&& and || have short-circuited already).
Opt fold_binary_op(const Expr& e, const ConstValue& a, const ConstValue& b) {
  switch (e.binary_op) {
    case BinaryOp::kAdd:
      return componentwise(e.type, a, b, [](double p, double q) { return p + q; });
    case BinaryOp::kSub:
      return componentwise(e.type, a, b, [](double p, double q) { return p - q; });
    case BinaryOp::kMul:
      return componentwise(e.type, a, b, [](double p, double q) { return p * q; });
    case BinaryOp::kDiv:
      return fold_divide(e.type, a, b);
    case BinaryOp::kMod:
      if (b.v[0] == 0) return std::nullopt;
      return scalar(rsl_mod(a.v[0], b.v[0]));
    case BinaryOp::kDot:
      return scalar(dot(a.v, b.v));
    case BinaryOp::kCross: {
      ConstValue r;
      r.type = Type::kVector;
      r.v = cross(a.v, b.v);
      return r;
    }
    case BinaryOp::kEq:
      return boolean(equal(a, b));
    case BinaryOp::kNe:
      return boolean(!equal(a, b));
    case BinaryOp::kLt:
      return boolean(a.v[0] < b.v[0]);
    case BinaryOp::kLe:
      return boolean(a.v[0] <= b.v[0]);
    case BinaryOp::kGt:
      return boolean(a.v[0] > b.v[0]);
    case BinaryOp::kGe:
      return boolean(a.v[0] >= b.v[0]);
    case BinaryOp::kAnd:
    case BinaryOp::kOr:
      return boolean(b.v[0] != 0);
  }
  return std::nullopt;
}

Opt fold_binary(const Expr& e) {
  Opt a = fold_constant(*e.operands[0]);
  if (!a) return std::nullopt;
  // && and || short-circuit: the right side need not be constant.
  if (e.binary_op == BinaryOp::kAnd && a->v[0] == 0) return boolean(false);
  if (e.binary_op == BinaryOp::kOr && a->v[0] != 0) return boolean(true);
  Opt b = fold_constant(*e.operands[1]);
  if (!b) return std::nullopt;
  return fold_binary_op(e, *a, *b);
}

Opt fold_ternary(const Expr& e) {
  Opt c = fold_constant(*e.operands[0]);
  if (!c) return std::nullopt;
  return fold_constant(*e.operands[c->v[0] != 0 ? 1 : 2]);
}

Opt fold_convert(const Expr& e) {
  Opt a = fold_constant(*e.operands[0]);
  if (!a) return std::nullopt;
  ConstValue r = *a;
  if (!is_triple(a->type)) r.v = {a->v[0], a->v[0], a->v[0]};
  r.type = e.type;
  return r;
}

/// A constructor in the current space (or rgb) of 1 or 3 constants.
Opt fold_construct(const Expr& e) {
  if (!(e.space.empty() || e.space == "current" || e.space == "rgb")) return std::nullopt;
  ConstValue r;
  r.type = e.type;
  for (std::size_t i = 0; i < 3; ++i) {
    Opt c = fold_constant(*e.operands[e.operands.size() == 3 ? i : 0]);
    if (!c) return std::nullopt;
    r.v[i] = c->v[0];
  }
  return r;
}

Opt fold_builtin_call(const Expr& e) {
  if (e.function || e.builtin == BuiltinId::kCount) return std::nullopt;
  std::vector<ConstValue> args;
  for (const ExprPtr& o : e.operands) {
    Opt c = fold_constant(*o);
    if (!c) return std::nullopt;
    args.push_back(*c);
  }
  Opt result = fold_call(e, args);
  if (result) result->type = e.type;
  return result;
}

Opt fold_node(const Expr& e) {
  switch (e.kind) {
    case ExprKind::kNumber:
      return scalar(e.number);
    case ExprKind::kString: {
      ConstValue c;
      c.type = Type::kString;
      c.text = e.text;
      return c;
    }
    case ExprKind::kVariable:
      if (e.symbol && e.symbol->kind == SymbolKind::kConstant) return scalar(e.symbol->constant);
      return std::nullopt;
    case ExprKind::kUnary:
      return fold_unary(e);
    case ExprKind::kBinary:
      return fold_binary(e);
    case ExprKind::kTernary:
      return fold_ternary(e);
    case ExprKind::kConvert:
      return fold_convert(e);
    case ExprKind::kConstruct:
      return fold_construct(e);
    case ExprKind::kCall:
      return fold_builtin_call(e);
    default:
      return std::nullopt;
  }
}

}  // namespace

std::optional<ConstValue> fold_constant(const Expr& e) {
  Opt result = fold_node(e);
  if (result && !finite(*result)) return std::nullopt;
  // A float or bool keeps its value in every component (so that it converts
  // to a triple by reading v).
  if (result && result->type != Type::kString && !is_triple(result->type)) {
    result->v[1] = result->v[2] = result->v[0];
  }
  return result;
}

std::string to_string(const ConstValue& value) {
  char buf[96];
  if (value.type == Type::kString) return "\"" + value.text + "\"";
  if (is_triple(value.type)) {
    std::snprintf(buf, sizeof buf, "(%g, %g, %g)", value.v[0], value.v[1], value.v[2]);
  } else {
    std::snprintf(buf, sizeof buf, "%g", value.v[0]);
  }
  return buf;
}

}  // namespace relief::lang
