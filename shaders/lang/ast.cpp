// AST helpers: operator spellings, symbol allocation, S-expression dumps.
#include "shaders/lang/ast.h"

#include <cstdio>

namespace relief::lang {

std::string_view op_spelling(UnaryOp op) {
  switch (op) {
    case UnaryOp::kNeg:
      return "-";
    case UnaryOp::kNot:
      return "!";
    case UnaryOp::kPreInc:
      return "++";
    case UnaryOp::kPreDec:
      return "--";
    case UnaryOp::kPostInc:
      return "++";
    case UnaryOp::kPostDec:
      return "--";
  }
  return "?";
}

std::string_view op_spelling(BinaryOp op) {
  switch (op) {
    case BinaryOp::kAdd:
      return "+";
    case BinaryOp::kSub:
      return "-";
    case BinaryOp::kMul:
      return "*";
    case BinaryOp::kDiv:
      return "/";
    case BinaryOp::kMod:
      return "%";
    case BinaryOp::kDot:
      return ".";
    case BinaryOp::kCross:
      return "^";
    case BinaryOp::kEq:
      return "==";
    case BinaryOp::kNe:
      return "!=";
    case BinaryOp::kLt:
      return "<";
    case BinaryOp::kLe:
      return "<=";
    case BinaryOp::kGt:
      return ">";
    case BinaryOp::kGe:
      return ">=";
    case BinaryOp::kAnd:
      return "&&";
    case BinaryOp::kOr:
      return "||";
  }
  return "?";
}

std::string_view op_spelling(AssignOp op) {
  switch (op) {
    case AssignOp::kAssign:
      return "=";
    case AssignOp::kAdd:
      return "+=";
    case AssignOp::kSub:
      return "-=";
    case AssignOp::kMul:
      return "*=";
    case AssignOp::kDiv:
      return "/=";
  }
  return "?";
}

BinaryOp compound_op(AssignOp op) {
  switch (op) {
    case AssignOp::kSub:
      return BinaryOp::kSub;
    case AssignOp::kMul:
      return BinaryOp::kMul;
    case AssignOp::kDiv:
      return BinaryOp::kDiv;
    default:
      return BinaryOp::kAdd;
  }
}

Symbol* Program::new_symbol() {
  symbols.push_back(std::make_unique<Symbol>());
  symbols.back()->id = static_cast<std::uint32_t>(symbols.size() - 1);
  return symbols.back().get();
}

namespace {

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string head(std::string_view name, Type type, bool with_types) {
  std::string s(name);
  if (with_types) s += ":" + std::string(type_name(type));
  return s;
}

std::string list(std::string h, const std::vector<ExprPtr>& operands, bool with_types) {
  std::string s = "(" + h;
  for (const ExprPtr& e : operands) s += " " + (e ? dump(*e, with_types) : std::string("null"));
  return s + ")";
}

std::string opt(const ExprPtr& e, bool with_types) {
  return e ? dump(*e, with_types) : std::string("null");
}
std::string opt(const StmtPtr& s, bool with_types) {
  return s ? dump(*s, with_types) : std::string("null");
}

}  // namespace

std::string dump(const Expr& e, bool with_types) {
  switch (e.kind) {
    case ExprKind::kNumber:
      return number_text(e.number);
    case ExprKind::kString:
      return "\"" + e.text + "\"";
    case ExprKind::kVariable:
      return head(e.text, e.type, with_types) +
             (with_types && e.array_size >= 0 ? "[" + std::to_string(e.array_size) + "]" : "");
    case ExprKind::kUnary:
      return list(head(e.unary_op == UnaryOp::kNeg ? "neg" : "!", e.type, with_types), e.operands,
                  with_types);
    case ExprKind::kIncDec: {
      bool pre = e.unary_op == UnaryOp::kPreInc || e.unary_op == UnaryOp::kPreDec;
      std::string name = pre ? std::string(op_spelling(e.unary_op)) + "pre"
                             : "post" + std::string(op_spelling(e.unary_op));
      return list(head(name, e.type, with_types), e.operands, with_types);
    }
    case ExprKind::kBinary:
      return list(head(op_spelling(e.binary_op), e.type, with_types), e.operands, with_types);
    case ExprKind::kTernary:
      return list(head("?:", e.type, with_types), e.operands, with_types);
    case ExprKind::kAssign:
      return list(head(op_spelling(e.assign_op), e.type, with_types), e.operands, with_types);
    case ExprKind::kCall:
      return list(head(e.function ? "call " + e.text : e.text, e.type, with_types), e.operands,
                  with_types);
    case ExprKind::kConstruct:
      return list(head(type_name(e.target), e.type, with_types) +
                      (e.space.empty() ? "" : " \"" + e.space + "\""),
                  e.operands, with_types);
    case ExprKind::kConvert:
      return list(head("convert", e.type, with_types), e.operands, with_types);
    case ExprKind::kTuple:
      return list("tuple", e.operands, with_types);
    case ExprKind::kCast:
      return list(
          "cast " + std::string(type_name(e.target)) + (e.has_space ? " \"" + e.space + "\"" : ""),
          e.operands, with_types);
    case ExprKind::kIndex:
      return list(head("[]", e.type, with_types), e.operands, with_types);
    case ExprKind::kArrayInit:
      return list(head("{}", e.type, with_types), e.operands, with_types);
  }
  return "?";
}

std::string dump(const Stmt& s, bool with_types) {
  switch (s.kind) {
    case StmtKind::kBlock: {
      std::string out = "{";
      for (const StmtPtr& st : s.stmts) out += " " + opt(st, with_types);
      return out + " }";
    }
    case StmtKind::kDecl: {
      std::string out = std::string(s.is_extern ? "(extern " : "(decl ");
      if (s.detail != Detail::kDefault) out += std::string(detail_name(s.detail)) + " ";
      out += type_name(s.decl_type);
      for (const Declarator& d : s.declarators) {
        out += " " + d.name;
        if (d.is_array) {
          out += "[" + (d.array_size ? dump(*d.array_size, with_types) : std::string()) + "]";
        }
        if (d.init) out += "=" + dump(*d.init, with_types);
      }
      return out + ")";
    }
    case StmtKind::kExpr:
      return opt(s.expr, with_types) + ";";
    case StmtKind::kIf:
      return "(if " + opt(s.expr, with_types) + " " + opt(s.then_stmt, with_types) +
             (s.else_stmt ? " else " + opt(s.else_stmt, with_types) : std::string()) + ")";
    case StmtKind::kWhile:
      return "(while " + opt(s.expr, with_types) + " " + opt(s.body, with_types) + ")";
    case StmtKind::kFor:
      return "(for " + opt(s.init, with_types) + " " + opt(s.expr, with_types) + " " +
             opt(s.step, with_types) + " " + opt(s.body, with_types) + ")";
    case StmtKind::kBreak:
      return "(break)";
    case StmtKind::kContinue:
      return "(continue)";
    case StmtKind::kReturn:
      return "(return " + opt(s.expr, with_types) + ")";
    case StmtKind::kIlluminance:
      return "(illuminance" + (s.category.empty() ? "" : " \"" + s.category + "\"") + " " +
             opt(s.position, with_types) + " " + opt(s.axis, with_types) + " " +
             opt(s.angle, with_types) + " " + opt(s.body, with_types) + ")";
    case StmtKind::kIlluminate:
      return "(illuminate " + opt(s.position, with_types) + " " + opt(s.axis, with_types) + " " +
             opt(s.angle, with_types) + " " + opt(s.body, with_types) + ")";
    case StmtKind::kSolar:
      return "(solar " + opt(s.axis, with_types) + " " + opt(s.angle, with_types) + " " +
             opt(s.body, with_types) + ")";
    case StmtKind::kEmpty:
      return ";";
    case StmtKind::kFunction:
      return "(function " + (s.function ? s.function->name : std::string("?")) + ")";
  }
  return "?";
}

}  // namespace relief::lang
