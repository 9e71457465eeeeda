// The checked-form verifier (see verifier.h): one walk over every user
// function and the shader that keeps the first violation it finds.
#include "shaders/lang/verifier.h"

#include <algorithm>

namespace relief::lang {
namespace {

class Verifier {
 public:
  std::string run(const Program& program) {
    for (const auto& fn : program.functions) function(*fn);
    function_ = nullptr;
    if (!program.shader) return "no shader";
    for (const ParamDecl& p : program.shader->params) shader_param(p);
    stmt(*program.shader->body);
    return problem_;
  }

 private:
  void fail(const std::string& what) {
    if (problem_.empty()) problem_ = what;
  }
  void same(Type a, Type b, const char* what) {
    if (a != b) {
      fail(std::string(what) + ": " + std::string(type_name(a)) + " vs " +
           std::string(type_name(b)));
    }
  }
  void scalar(const Expr& e, const char* what) {
    if (!is_scalar(e.type)) fail(std::string(what) + " is not scalar");
  }
  /// False, with a failure, when `e` does not have `n` operands.
  bool arity(const Expr& e, std::size_t n) {
    if (e.operands.size() != n) fail("wrong operand count in " + dump(e));
    return e.operands.size() == n;
  }

  // ---- declarations ----

  void function(const FunctionDecl& fn) {
    function_ = &fn;
    for (const ParamDecl& p : fn.params) {
      if (!p.symbol || p.symbol->kind != SymbolKind::kFuncParam) fail("function parameter symbol");
    }
    stmt(*fn.body);
  }

  void shader_param(const ParamDecl& p) {
    if (!p.symbol || p.symbol->kind != SymbolKind::kParam) fail("shader parameter symbol");
    if (!p.default_value) {
      fail("shader parameter without default");
    } else {
      expr(*p.default_value);
      same(p.default_value->type, p.type, "parameter default");
    }
  }

  // ---- expressions ----

  /// The operands first, then the node itself.
  void expr(const Expr& e) {
    if (!problem_.empty()) return;
    for (const ExprPtr& o : e.operands) {
      if (!o) return fail("null operand");
      expr(*o);
    }
    if (e.type == Type::kError) return fail("unresolved type in " + dump(e));
    node(e);
  }

  void node(const Expr& e) {
    switch (e.kind) {
      case ExprKind::kNumber:
        return same(e.type, Type::kFloat, "number");
      case ExprKind::kString:
        return same(e.type, Type::kString, "string");
      case ExprKind::kVariable:
        if (!e.symbol) return fail("unresolved variable " + e.text);
        return same(e.type, e.symbol->type, "variable");
      case ExprKind::kUnary:
        return unary(e);
      case ExprKind::kIncDec:
        return incdec(e);
      case ExprKind::kBinary:
        return binary(e);
      case ExprKind::kTernary:
        return ternary(e);
      case ExprKind::kAssign:
        return assign(e);
      case ExprKind::kCall:
        return call(e);
      case ExprKind::kConstruct:
        return construct(e);
      case ExprKind::kConvert:
        return convert(e);
      case ExprKind::kIndex:
        return index(e);
      case ExprKind::kArrayInit:
        for (const ExprPtr& o : e.operands) same(o->type, e.type, "array initializer element");
        if (e.array_size != static_cast<int>(e.operands.size())) fail("array initializer length");
        return;
      case ExprKind::kTuple:
      case ExprKind::kCast:
        return fail("parser-only node left in " + dump(e));
    }
  }

  void index(const Expr& e) {
    if (!arity(e, 2)) return;
    const Expr& base = *e.operands[0];
    if (base.kind != ExprKind::kVariable || !base.symbol || base.symbol->array_size < 0) {
      return fail("index of a non-array");
    }
    same(e.operands[1]->type, Type::kFloat, "array index");
    same(e.type, base.type, "array element");
  }

  /// A writable place: a variable or an element of an array variable.
  static bool is_place(const Expr& e) {
    return e.kind == ExprKind::kVariable ||
           (e.kind == ExprKind::kIndex && e.operands[0]->kind == ExprKind::kVariable);
  }

  void unary(const Expr& e) {
    if (!arity(e, 1)) return;
    const Expr& a = *e.operands[0];
    if (e.unary_op == UnaryOp::kNeg) {
      same(e.type, a.type, "negation");
    } else {
      scalar(a, "operand of !");
      same(e.type, Type::kBool, "!");
    }
  }

  void incdec(const Expr& e) {
    if (!arity(e, 1)) return;
    const Expr& a = *e.operands[0];
    if (!is_place(a)) fail("++ of a non-variable");
    same(a.type, Type::kFloat, "++ operand");
  }

  void binary(const Expr& e) {
    if (!arity(e, 2)) return;
    Type a = e.operands[0]->type, b = e.operands[1]->type;
    switch (e.binary_op) {
      case BinaryOp::kAdd:
      case BinaryOp::kSub:
      case BinaryOp::kMul:
      case BinaryOp::kDiv:
        return arithmetic(e, a, b);
      case BinaryOp::kMod:
        same(a, Type::kFloat, "% operand");
        return same(b, Type::kFloat, "% operand");
      case BinaryOp::kDot:
      case BinaryOp::kCross:
        return product(e, a, b);
      case BinaryOp::kEq:
      case BinaryOp::kNe:
        same(a, b, "equality operands");
        return same(e.type, Type::kBool, "equality result");
      case BinaryOp::kLt:
      case BinaryOp::kLe:
      case BinaryOp::kGt:
      case BinaryOp::kGe:
        return comparison(e, a, b);
      case BinaryOp::kAnd:
      case BinaryOp::kOr:
        scalar(*e.operands[0], "logical operand");
        scalar(*e.operands[1], "logical operand");
        return same(e.type, Type::kBool, "logical result");
    }
  }

  void arithmetic(const Expr& e, Type a, Type b) {
    same(a, b, "arithmetic operands");
    same(e.type, a, "arithmetic result");
    if (a != Type::kFloat && !is_triple(a)) fail("arithmetic on " + std::string(type_name(a)));
  }

  void product(const Expr& e, Type a, Type b) {
    if (e.binary_op == BinaryOp::kDot) {
      if (!is_triple(a) || !is_triple(b)) fail("dot of non-triples");
      return same(e.type, Type::kFloat, "dot result");
    }
    if (!is_spatial(a) || !is_spatial(b)) fail("cross of non-spatial triples");
    same(e.type, Type::kVector, "cross result");
  }

  void comparison(const Expr& e, Type a, Type b) {
    same(a, Type::kFloat, "comparison operand");
    same(b, Type::kFloat, "comparison operand");
    same(e.type, Type::kBool, "comparison result");
  }

  void ternary(const Expr& e) {
    if (!arity(e, 3)) return;
    scalar(*e.operands[0], "?: condition");
    same(e.operands[1]->type, e.type, "?: branch");
    same(e.operands[2]->type, e.type, "?: branch");
  }

  void assign(const Expr& e) {
    if (!arity(e, 2)) return;
    const Expr& target = *e.operands[0];
    if (!is_place(target)) fail("assignment to a non-variable");
    if (target.array_size != e.operands[1]->array_size && e.operands[1]->array_size != 0 &&
        target.array_size != 0) {
      fail("array assignment of another length");
    }
    same(e.operands[1]->type, target.type, "assigned value");
    same(e.type, target.type, "assignment result");
    if (target.symbol && !target.symbol->writable) fail("assignment to read-only " + target.text);
  }

  void construct(const Expr& e) {
    if (!is_triple(e.type) || e.target != e.type) fail("construct of a non-triple");
    if (e.operands.size() != 1 && e.operands.size() != 3) fail("construct operand count");
    // point "space" (Q): one triple of the target type, taken as given in the space.
    if (e.operands.size() == 1 && is_triple(e.operands[0]->type) && !e.space.empty()) {
      same(e.operands[0]->type, e.type, "construct from a triple");
      return;
    }
    for (const ExprPtr& o : e.operands) same(o->type, Type::kFloat, "construct component");
  }

  void convert(const Expr& e) {
    if (!arity(e, 1)) return;
    const Expr& from = *e.operands[0];
    // A colour to a spatial triple and back only as a cast written so.
    const bool triple_cast = e.explicit_cast && is_triple(from.type) && is_triple(e.type);
    if (from.type == e.type || (conversion_cost(from.type, e.type) < 0 && !triple_cast)) {
      fail("bad conversion " + dump(e));
    }
  }

  void call(const Expr& e) {
    if (e.function) return user_call(e);
    if (e.builtin == BuiltinId::kCount) return fail("unresolved call " + e.text);
    builtin_call(e);
  }

  void user_call(const Expr& e) {
    if (e.function->params.size() != e.operands.size()) return fail("user call arity");
    for (std::size_t i = 0; i < e.operands.size(); ++i) {
      same(e.operands[i]->type, e.function->params[i].type, "user call argument");
      if ((e.function->params[i].array_length >= 0) != (e.operands[i]->array_size >= 0)) {
        fail("array argument mismatch");
      }
      if (e.function->params[i].is_output && !is_place(*e.operands[i])) {
        fail("output argument is not a variable");
      }
    }
    same(e.type, e.function->return_type, "user call result");
  }

  void builtin_call(const Expr& e) {
    const Builtin& b = builtin(e.builtin);
    if (e.overload < 0 || static_cast<std::size_t>(e.overload) >= b.overloads.size()) {
      return fail("bad overload index");
    }
    const BuiltinOverload& o = b.overloads[e.overload];
    std::size_t n = e.operands.size();
    if (n < o.min_args || (!o.variadic && n > o.params.size())) return fail("built-in arity");
    for (std::size_t i = 0; i < n; ++i) {
      const BuiltinParam& p = o.params[std::min(i, o.params.size() - 1)];
      if (p.cls == ParamClass::kOptions) continue;  // the checker typed each pair
      same(e.operands[i]->type, p.type, "built-in argument");
      if ((p.cls == ParamClass::kArray) != (e.operands[i]->array_size >= 0)) {
        fail("array argument mismatch");
      }
      if (p.cls == ParamClass::kOutput && !is_place(*e.operands[i])) {
        fail("output argument is not a variable");
      }
    }
    same(e.type, o.result, "built-in result");
  }

  // ---- statements ----

  void stmt(const Stmt& s) {
    if (!problem_.empty()) return;
    switch (s.kind) {
      case StmtKind::kBlock:
        for (const StmtPtr& st : s.stmts) stmt(*st);
        return;
      case StmtKind::kDecl:
        return declaration(s);
      case StmtKind::kExpr:
        return expr(*s.expr);
      case StmtKind::kIf:
        condition(*s.expr, "if condition");
        stmt(*s.then_stmt);
        if (s.else_stmt) stmt(*s.else_stmt);
        return;
      case StmtKind::kWhile:
        condition(*s.expr, "while condition");
        return stmt(*s.body);
      case StmtKind::kFor:
        return for_stmt(s);
      case StmtKind::kReturn:
        return return_stmt(s);
      case StmtKind::kIlluminance:
      case StmtKind::kIlluminate:
      case StmtKind::kSolar:
        return light_stmt(s);
      case StmtKind::kBreak:
      case StmtKind::kContinue:
      case StmtKind::kEmpty:
      case StmtKind::kFunction:  // verified with the program's functions
        return;
    }
  }

  void condition(const Expr& c, const char* what) {
    expr(c);
    scalar(c, what);
  }

  void declaration(const Stmt& s) {
    for (const Declarator& d : s.declarators) {
      if (!d.symbol) fail("unresolved declarator " + d.name);
      if (d.init) {
        expr(*d.init);
        same(d.init->type, s.decl_type, "initializer");
        if (d.symbol && (d.symbol->array_size >= 0) != (d.init->array_size >= 0)) {
          fail("array initializer mismatch");
        }
      }
    }
  }

  void for_stmt(const Stmt& s) {
    if (s.init) stmt(*s.init);
    if (s.expr) condition(*s.expr, "for condition");
    if (s.step) expr(*s.step);
    stmt(*s.body);
  }

  void return_stmt(const Stmt& s) {
    if (!s.expr) return;
    expr(*s.expr);
    if (!function_) return fail("shader returns a value");
    same(s.expr->type, function_->return_type, "return value");
  }

  /// An optional operand of a light statement, of type `t`.
  void typed_operand(const ExprPtr& e, Type t, const char* what) {
    if (!e) return;
    expr(*e);
    same(e->type, t, what);
  }

  void light_stmt(const Stmt& s) {
    if (!s.args.empty()) fail("unconsumed illuminance arguments");
    typed_operand(s.position, Type::kPoint, "position");
    typed_operand(s.axis, Type::kVector, "axis");
    typed_operand(s.angle, Type::kFloat, "angle");
    if (s.kind == StmtKind::kIlluminance && (!s.position || !s.light_L || !s.light_Cl)) {
      fail("incomplete illuminance");
    }
    stmt(*s.body);
  }

  const FunctionDecl* function_ = nullptr;
  std::string problem_;
};

}  // namespace

std::string verify_checked(const Program& program) { return Verifier().run(program); }

}  // namespace relief::lang
