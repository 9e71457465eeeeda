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

Opt fold_call(const Expr& e, const std::vector<ConstValue>& a) {
  auto f1 = [&](auto fn) -> Opt { return scalar(fn(a[0].v[0])); };
  double x = a.empty() ? 0.0 : a[0].v[0];
  switch (e.builtin) {
    case BuiltinId::kSqrt:
      if (x < 0) return std::nullopt;
      return scalar(std::sqrt(x));
    case BuiltinId::kInverseSqrt:
      if (x <= 0) return std::nullopt;
      return scalar(1.0 / std::sqrt(x));
    case BuiltinId::kPow:
      return scalar(std::pow(x, a[1].v[0]));
    case BuiltinId::kExp:
      return f1([](double t) { return std::exp(t); });
    case BuiltinId::kLog:
      if (x <= 0) return std::nullopt;
      if (a.size() == 2) {
        if (a[1].v[0] <= 0 || a[1].v[0] == 1) return std::nullopt;
        return scalar(std::log(x) / std::log(a[1].v[0]));
      }
      return scalar(std::log(x));
    case BuiltinId::kSin:
      return f1([](double t) { return std::sin(t); });
    case BuiltinId::kCos:
      return f1([](double t) { return std::cos(t); });
    case BuiltinId::kTan:
      return f1([](double t) { return std::tan(t); });
    case BuiltinId::kAsin:
      if (std::abs(x) > 1) return std::nullopt;
      return scalar(std::asin(x));
    case BuiltinId::kAcos:
      if (std::abs(x) > 1) return std::nullopt;
      return scalar(std::acos(x));
    case BuiltinId::kAtan:
      return a.size() == 2 ? scalar(std::atan2(x, a[1].v[0])) : scalar(std::atan(x));
    case BuiltinId::kRadians:
      return scalar(x * (3.14159265358979323846 / 180.0));
    case BuiltinId::kDegrees:
      return scalar(x * (180.0 / 3.14159265358979323846));
    case BuiltinId::kAbs:
      return scalar(std::abs(x));
    case BuiltinId::kSign:
      return scalar(x > 0 ? 1.0 : x < 0 ? -1.0 : 0.0);
    case BuiltinId::kFloor:
      return scalar(std::floor(x));
    case BuiltinId::kCeil:
      return scalar(std::ceil(x));
    case BuiltinId::kRound:
      return scalar(std::round(x));
    case BuiltinId::kMod:
      if (a[1].v[0] == 0) return std::nullopt;
      return scalar(rsl_mod(x, a[1].v[0]));
    case BuiltinId::kStep:
      return scalar(a[1].v[0] < x ? 0.0 : 1.0);
    case BuiltinId::kSmoothstep: {
      double lo = a[0].v[0], hi = a[1].v[0], t = a[2].v[0];
      if (t <= lo) return scalar(0.0);
      if (t >= hi) return scalar(1.0);
      double u = (t - lo) / (hi - lo);
      return scalar(u * u * (3 - 2 * u));
    }
    case BuiltinId::kMin:
    case BuiltinId::kMax: {
      ConstValue r = a[0];
      for (std::size_t k = 1; k < a.size(); ++k) {
        r = componentwise(r.type, r, a[k], [&](double p, double q) {
          return e.builtin == BuiltinId::kMin ? std::min(p, q) : std::max(p, q);
        });
      }
      return r;
    }
    case BuiltinId::kClamp: {
      ConstValue r =
          componentwise(a[0].type, a[0], a[1], [](double p, double q) { return std::max(p, q); });
      return componentwise(a[0].type, r, a[2], [](double p, double q) { return std::min(p, q); });
    }
    case BuiltinId::kMix: {
      double t = a[2].v[0];
      return componentwise(a[0].type, a[0], a[1],
                           [t](double p, double q) { return p * (1 - t) + q * t; });
    }
    default:
      return std::nullopt;
  }
}

}  // namespace

std::optional<ConstValue> fold_constant(const Expr& e) {
  Opt result;
  switch (e.kind) {
    case ExprKind::kNumber:
      result = scalar(e.number);
      break;
    case ExprKind::kString: {
      ConstValue c;
      c.type = Type::kString;
      c.text = e.text;
      result = c;
      break;
    }
    case ExprKind::kVariable:
      if (e.symbol && e.symbol->kind == SymbolKind::kConstant) result = scalar(e.symbol->constant);
      break;
    case ExprKind::kUnary: {
      Opt a = fold_constant(*e.operands[0]);
      if (!a) return std::nullopt;
      if (e.unary_op == UnaryOp::kNeg) {
        ConstValue r = *a;
        r.v = -r.v;
        result = r;
      } else {
        result = scalar(a->v[0] == 0 ? 1.0 : 0.0, Type::kBool);
      }
      break;
    }
    case ExprKind::kBinary: {
      Opt a = fold_constant(*e.operands[0]);
      if (!a) return std::nullopt;
      // && and || short-circuit: the right side need not be constant.
      if (e.binary_op == BinaryOp::kAnd && a->v[0] == 0) return scalar(0.0, Type::kBool);
      if (e.binary_op == BinaryOp::kOr && a->v[0] != 0) return scalar(1.0, Type::kBool);
      Opt b = fold_constant(*e.operands[1]);
      if (!b) return std::nullopt;
      auto cmp = [&](bool v) { return scalar(v ? 1.0 : 0.0, Type::kBool); };
      auto same_components = [&] {
        for (int i = 0; i < width(a->type); ++i)
          if (a->v[i] != b->v[i]) return false;
        return true;
      };
      bool equal = a->type == Type::kString ? a->text == b->text : same_components();
      switch (e.binary_op) {
        case BinaryOp::kAdd:
          result = componentwise(e.type, *a, *b, [](double p, double q) { return p + q; });
          break;
        case BinaryOp::kSub:
          result = componentwise(e.type, *a, *b, [](double p, double q) { return p - q; });
          break;
        case BinaryOp::kMul:
          result = componentwise(e.type, *a, *b, [](double p, double q) { return p * q; });
          break;
        case BinaryOp::kDiv:
          for (int i = 0; i < width(b->type); ++i) {
            if (b->v[i] == 0) return std::nullopt;
          }
          result = componentwise(e.type, *a, *b, [](double p, double q) { return p / q; });
          break;
        case BinaryOp::kMod:
          if (b->v[0] == 0) return std::nullopt;
          result = scalar(rsl_mod(a->v[0], b->v[0]));
          break;
        case BinaryOp::kDot:
          result = scalar(dot(a->v, b->v));
          break;
        case BinaryOp::kCross: {
          ConstValue r;
          r.type = Type::kVector;
          r.v = cross(a->v, b->v);
          result = r;
          break;
        }
        case BinaryOp::kEq:
          result = cmp(equal);
          break;
        case BinaryOp::kNe:
          result = cmp(!equal);
          break;
        case BinaryOp::kLt:
          result = cmp(a->v[0] < b->v[0]);
          break;
        case BinaryOp::kLe:
          result = cmp(a->v[0] <= b->v[0]);
          break;
        case BinaryOp::kGt:
          result = cmp(a->v[0] > b->v[0]);
          break;
        case BinaryOp::kGe:
          result = cmp(a->v[0] >= b->v[0]);
          break;
        case BinaryOp::kAnd:
          result = cmp(b->v[0] != 0);
          break;
        case BinaryOp::kOr:
          result = cmp(b->v[0] != 0);
          break;
      }
      break;
    }
    case ExprKind::kTernary: {
      Opt c = fold_constant(*e.operands[0]);
      if (!c) return std::nullopt;
      result = fold_constant(*e.operands[c->v[0] != 0 ? 1 : 2]);
      break;
    }
    case ExprKind::kConvert: {
      Opt a = fold_constant(*e.operands[0]);
      if (!a) return std::nullopt;
      ConstValue r = *a;
      if (!is_triple(a->type)) r.v = {a->v[0], a->v[0], a->v[0]};
      r.type = e.type;
      result = r;
      break;
    }
    case ExprKind::kConstruct: {
      if (!(e.space.empty() || e.space == "current" || e.space == "rgb")) return std::nullopt;
      ConstValue r;
      r.type = e.type;
      for (std::size_t i = 0; i < 3; ++i) {
        Opt c = fold_constant(*e.operands[e.operands.size() == 3 ? i : 0]);
        if (!c) return std::nullopt;
        r.v[i] = c->v[0];
      }
      result = r;
      break;
    }
    case ExprKind::kCall: {
      if (e.function || e.builtin == BuiltinId::kCount) return std::nullopt;
      std::vector<ConstValue> args;
      for (const ExprPtr& o : e.operands) {
        Opt c = fold_constant(*o);
        if (!c) return std::nullopt;
        args.push_back(*c);
      }
      result = fold_call(e, args);
      if (result) result->type = e.type;
      break;
    }
    default:
      return std::nullopt;
  }
  if (result && !finite(*result)) return std::nullopt;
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
