// The type checker. One pass over every user function and the shader; a
// second step over the call graph finds recursion.
#include "shaders/lang/checker.h"

#include "shaders/lang/const_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <unordered_map>

namespace relief::lang {
namespace {

constexpr Type kNoHint = Type::kVoid;
constexpr std::size_t kMaxOverloads = 64;
/// Candidates listed in a "no matching overload" message before "and N more".
constexpr std::size_t kCandidatesShown = 6;
/// The longest array (each element is one register, three for a triple).
constexpr int kMaxArrayLength = 4096;

std::string quoted(std::string_view s) { return "'" + std::string(s) + "'"; }
std::string tname(Type t) { return quoted(type_name(t)); }
/// 'float[4]', 'point[]' (any length), or 'float' for a non-array.
std::string array_tname(Type t, int length) {
  if (length < 0) return tname(t);
  return quoted(std::string(type_name(t)) + "[" + (length > 0 ? std::to_string(length) : "") + "]");
}
std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string where(const SourceManager& sources, SourceLoc loc) {
  return sources.name(loc.file) + ":" + std::to_string(loc.line) + ":" + std::to_string(loc.column);
}

std::string join(std::span<const std::string_view> items) {
  std::string s;
  for (std::size_t i = 0; i < items.size(); ++i) s += (i ? ", " : "") + std::string(items[i]);
  return s;
}

// A callable candidate: a user function or one built-in overload.
struct Candidate {
  FunctionDecl* function = nullptr;
  const Builtin* builtin = nullptr;
  int overload = -1;

  bool accepts_count(std::size_t n) const {
    if (function) return n == function->params.size();
    const BuiltinOverload& o = builtin->overloads[overload];
    return n >= o.min_args && (o.variadic || n <= o.params.size());
  }
  // Parameter i, repeating the variadic tail.
  Type param_type(std::size_t i) const {
    if (function) return function->params[i].type;
    const BuiltinOverload& o = builtin->overloads[overload];
    return o.params[std::min(i, o.params.size() - 1)].type;
  }
  ParamClass param_class(std::size_t i) const {
    if (function) return function->params[i].is_output ? ParamClass::kOutput : ParamClass::kValue;
    const BuiltinOverload& o = builtin->overloads[overload];
    return o.params[std::min(i, o.params.size() - 1)].cls;
  }
  /// -1: the parameter is not an array; 0: an array of any length; n: of n.
  int param_array(std::size_t i) const {
    if (function) return function->params[i].array_length;
    return param_class(i) == ParamClass::kArray ? 0 : -1;
  }
  Type result() const {
    return function ? function->return_type : builtin->overloads[overload].result;
  }
  std::string signature() const {
    if (builtin) return builtin->overloads[overload].signature(builtin->name);
    std::string s = std::string(type_name(function->return_type)) + " " + function->name + "(";
    for (std::size_t i = 0; i < function->params.size(); ++i) {
      if (i) s += ", ";
      if (function->params[i].is_output) s += "output ";
      s += type_name(function->params[i].type);
      if (function->params[i].is_array) s += "[]";
    }
    return s + ")";
  }
};

class Checker {
 public:
  Checker(Program& program, const SourceManager& sources, std::uint32_t main_file,
          Diagnostics& diags)
      : program_(program), sources_(sources), main_file_(main_file), diags_(diags) {}

  bool run() {
    std::size_t errors_before = diags_.error_count();
    if (!program_.shader) {
      diags_.error(sources_, SourceLoc{main_file_, 1, 1, 0},
                   "no shader found: expected a displacement, surface or light shader");
      return false;
    }
    kind_ = program_.shader->kind;
    make_globals();
    register_functions();
    for (auto& fn : program_.functions) {
      local_functions_.clear();
      if (!fn->nested) check_function(*fn);  // nested ones: where they are defined
    }
    local_functions_.clear();
    check_shader(*program_.shader);
    find_recursion();
    return diags_.error_count() == errors_before;
  }

 private:
  // --- reporting --------------------------------------------------------------

  void error(SourceLoc loc, std::string message) {
    diags_.error(sources_, loc, std::move(message));
  }
  void warning(SourceLoc loc, std::string message) {
    diags_.warning(sources_, loc, std::move(message));
  }

  // --- scopes and symbols -----------------------------------------------------

  using Scope = std::map<std::string, Symbol*, std::less<>>;

  void make_globals() {
    Scope globals;
    for (const GlobalInfo& g : all_globals()) {
      if (!(g.readable & kind_bit(kind_))) continue;
      if (g.illuminance_only && kind_ == ShaderKind::kSurface) continue;
      Symbol* s = program_.new_symbol();
      s->kind = SymbolKind::kGlobal;
      s->name = std::string(g.name);
      s->type = g.type;
      s->detail = g.detail;
      s->writable = (g.writable & kind_bit(kind_)) != 0;
      s->global = g.id;
      globals[s->name] = s;
    }
    Symbol* pi = program_.new_symbol();
    pi->kind = SymbolKind::kConstant;
    pi->name = "PI";
    pi->type = Type::kFloat;
    pi->detail = Detail::kUniform;
    pi->writable = false;
    pi->constant = 3.14159265358979323846;
    globals["PI"] = pi;
    globals_ = std::move(globals);
  }

  Symbol* lookup(std::string_view name) const {
    for (auto it = scopes_.rbegin(); it != scopes_.rend(); ++it) {
      auto found = it->find(name);
      if (found != it->end()) return found->second;
    }
    auto found = globals_.find(name);
    return found != globals_.end() ? found->second : nullptr;
  }

  // Declares `name` in the innermost scope, reporting redefinitions. User
  // functions may reuse global names (`float f(float t)` is common); in the
  // shader itself a local may hide a global (with a warning), a parameter not.
  Symbol* declare(std::string_view name, SourceLoc loc, SymbolKind kind, Type type) {
    if (!function_ && globals_.count(name) && kind == SymbolKind::kLocal) {
      // RenderMan compilers accept a local that hides a global (`float t =
      // ...`); say so, since reads of the name in its scope no longer see the
      // global.
      warning(loc, "local variable " + quoted(name) + " shadows the " +
                       std::string(name == "PI" ? "constant " : "shader global ") + quoted(name) +
                       " in its scope");
    } else if (!function_ && globals_.count(name)) {
      error(loc, "cannot redeclare " + std::string(name == "PI" ? "constant " : "shader global ") +
                     quoted(name));
    }
    if (auto it = scopes_.back().find(name); it != scopes_.back().end()) {
      error(loc, "redefinition of " + quoted(name) + " (previous declaration at " +
                     where(sources_, it->second->loc) + ")");
    }
    Symbol* s = program_.new_symbol();
    s->kind = kind;
    s->name = std::string(name);
    s->type = type;
    s->loc = loc;
    s->function = function_;
    scopes_.back()[s->name] = s;  // a redefinition still resolves, to the newest
    return s;
  }

  void record_read(const Symbol* s) {
    if (s->kind == SymbolKind::kGlobal) reads_->insert(s->global);
  }
  void record_write(const Symbol* s) {
    if (s->kind == SymbolKind::kGlobal) writes_->insert(s->global);
  }

  // Why `name` is not a variable here, for a lookup that failed.
  std::string unknown_variable(std::string_view name, const Expr* parent_dot) const {
    if (std::optional<GlobalId> g = find_global(name)) {
      const GlobalInfo& info = global_info(*g);
      if (info.illuminance_only && kind_ == ShaderKind::kSurface) {
        return quoted(name) + " is only defined inside an illuminance block";
      }
      return quoted(name) + " is not available in " + std::string(shader_kind_name(kind_)) +
             " shaders";
    }
    std::string msg = "use of undeclared variable " + quoted(name);
    if (parent_dot && name.size() == 1 &&
        std::string_view("xyzrgb").find(name[0]) != std::string_view::npos) {
      msg += " (there are no swizzles: use xcomp(), ycomp(), zcomp() or comp())";
    }
    return msg;
  }

  // --- conversions ------------------------------------------------------------

  static void wrap_convert(ExprPtr& e, Type to) {
    auto c = std::make_unique<Expr>();
    c->kind = ExprKind::kConvert;
    c->loc = e->loc;
    c->type = to;
    c->target = to;
    c->depth = e->depth + 1;
    c->operands.push_back(std::move(e));
    e = std::move(c);
  }

  // Converts `e` to `to` implicitly, or reports "cannot convert ... in <context>".
  bool coerce(ExprPtr& e, Type to, std::string_view context) {
    Type from = e->type;
    if (from == Type::kError || to == Type::kError) return false;
    if (from == to) return true;
    if (from == Type::kVoid) {
      error(start_loc(*e), "cannot use a void value in " + std::string(context));
      return false;
    }
    if (conversion_cost(from, to) < 0) {
      error(start_loc(*e),
            "cannot convert " + tname(from) + " to " + tname(to) + " in " + std::string(context));
      return false;
    }
    wrap_convert(e, to);
    return true;
  }

  // The common type of two operands of + - * / == != ?: , or kError.
  static Type unify(Type a, Type b) {
    if (a == Type::kBool) a = Type::kFloat;
    if (b == Type::kBool) b = Type::kFloat;
    if (a == b) return a == Type::kVoid ? Type::kError : a;
    if (a == Type::kFloat && is_triple(b)) return b;
    if (b == Type::kFloat && is_triple(a)) return a;
    if (is_spatial(a) && is_spatial(b)) {
      return a == Type::kPoint || b == Type::kPoint ? Type::kPoint : Type::kVector;
    }
    return Type::kError;
  }

  // --- expressions --------------------------------------------------------------

  // Checks `e`. A whole array is an error unless the caller set
  // allow_array_ for this one expression (array_operand()).
  void expr(ExprPtr& e, Type hint, const Expr* parent = nullptr) {
    bool allow_array = allow_array_;
    allow_array_ = false;
    switch (e->kind) {
      case ExprKind::kNumber:
        e->type = Type::kFloat;
        return;
      case ExprKind::kString:
        e->type = Type::kString;
        return;
      case ExprKind::kVariable:
        variable(*e, parent, allow_array);
        return;
      case ExprKind::kIndex:
        index(*e);
        return;
      case ExprKind::kArrayInit:
        error(e->loc, "an array initializer '{...}' is only allowed in an array declaration");
        for (ExprPtr& o : e->operands) expr(o, kNoHint);
        e->type = Type::kError;
        return;
      case ExprKind::kUnary:
        unary(*e, hint);
        return;
      case ExprKind::kIncDec:
        incdec(*e);
        return;
      case ExprKind::kBinary:
        binary(*e, hint);
        return;
      case ExprKind::kTernary:
        ternary(*e, hint);
        return;
      case ExprKind::kAssign:
        assign(*e);
        if (e->array_size >= 0 && !allow_array) {
          error(e->loc, "an array assignment has no value: write it as a statement");
          e->type = Type::kError;
        }
        return;
      case ExprKind::kCall:
        call(*e, hint);
        return;
      case ExprKind::kTuple:
        tuple(e, hint);
        return;
      case ExprKind::kCast:
        cast(e);
        return;
      case ExprKind::kConstruct:
      case ExprKind::kConvert:
        return;  // only the checker makes these
    }
  }

  // Checks an expression that may name a whole array.
  void array_operand(ExprPtr& e, Type hint) {
    allow_array_ = true;
    expr(e, hint);
  }

  void variable(Expr& e, const Expr* parent, bool allow_array) {
    Symbol* s = lookup(e.text);
    if (!s) {
      bool dot = parent && parent->kind == ExprKind::kBinary && parent->binary_op == BinaryOp::kDot;
      if (function_names_.count(e.text) || find_builtin(e.text)) {
        error(e.loc, quoted(e.text) + " is a function, not a variable");
      } else {
        error(e.loc, unknown_variable(e.text, dot ? parent : nullptr));
      }
      e.type = Type::kError;
      return;
    }
    e.symbol = s;
    e.type = s->type;
    e.array_size = s->array_size;
    record_read(s);
    if (s->array_size >= 0 && !allow_array) {
      error(e.loc, quoted(s->name) + " is an array (" + array_tname(s->type, s->array_size) +
                       "): use one element, " + s->name + "[i]");
      e.type = Type::kError;
    }
  }

  // a[i]: a read of one element.
  void index(Expr& e) {
    e.type = Type::kError;
    if (e.operands[0]->kind != ExprKind::kVariable) {
      error(e.loc, "only an array variable can be indexed");
      for (ExprPtr& o : e.operands) expr(o, kNoHint);
      return;
    }
    array_operand(e.operands[0], kNoHint);
    Symbol* s = e.operands[0]->symbol;
    if (!s || e.operands[0]->type == Type::kError) return;
    check_index(e, *s);
  }

  // The index of a[i] (a float; a constant one within the bounds). Sets the
  // element type on success.
  bool check_index(Expr& e, const Symbol& s) {
    if (s.array_size < 0) {
      error(e.loc, quoted(s.name) + " is not an array (it is " + tname(s.type) + ")");
      expr(e.operands[1], Type::kFloat);
      return false;
    }
    ExprPtr& ix = e.operands[1];
    expr(ix, Type::kFloat);
    if (ix->type == Type::kError || !coerce(ix, Type::kFloat, "an array index")) return false;
    if (s.array_size > 0) {
      if (std::optional<ConstValue> c = fold_constant(*ix)) {
        double i = std::floor(c->v[0]);
        if (i < 0 || i >= s.array_size) {
          error(start_loc(*ix), "array index " + number_text(c->v[0]) + " is out of bounds for " +
                                    quoted(s.name) + " (" + std::to_string(s.array_size) +
                                    (s.array_size == 1 ? " element, 0 to " : " elements, 0 to ") +
                                    std::to_string(s.array_size - 1) + ")");
          return false;
        }
      }
    }
    e.type = s.type;
    return true;
  }

  void unary(Expr& e, Type hint) {
    ExprPtr& a = e.operands[0];
    if (e.unary_op == UnaryOp::kNeg) {
      expr(a, hint);
      if (a->type == Type::kError) return;
      if (a->type == Type::kBool) coerce(a, Type::kFloat, "negation");
      if (a->type == Type::kFloat || is_triple(a->type)) {
        e.type = a->type;
        return;
      }
      error(e.loc, "invalid operand to unary '-' (" + tname(a->type) + ")");
      return;
    }
    expr(a, kNoHint);
    if (a->type == Type::kError) return;
    if (!is_scalar(a->type)) {
      error(e.loc,
            "invalid operand to '!' (" + tname(a->type) + "): it needs a float or a comparison");
      return;
    }
    e.type = Type::kBool;
  }

  // Resolves the target of an assignment, ++ or an output argument: a
  // variable that may be written. Returns its symbol or nullptr (reported).
  // `checked`: the target was already checked as an expression (an output
  // argument), so an element's index is not checked again.
  Symbol* lvalue(Expr& target, std::string_view what, bool also_read, bool checked = false) {
    if (target.kind == ExprKind::kIndex && target.operands[0]->kind == ExprKind::kVariable) {
      Symbol* s = lvalue(*target.operands[0], what, true, checked);
      if (!s) {
        if (!checked) expr(target.operands[1], Type::kFloat);
        return nullptr;
      }
      if (checked) return target.type == Type::kError ? nullptr : s;
      return check_index(target, *s) ? s : nullptr;
    }
    if (target.kind != ExprKind::kVariable) {
      error(start_loc(target), std::string(what) + " needs a variable on the left");
      expr_no_hint(target);
      return nullptr;
    }
    Symbol* s = lookup(target.text);
    if (!s) {
      error(target.loc, unknown_variable(target.text, nullptr));
      return nullptr;
    }
    target.symbol = s;
    target.type = s->type;
    target.array_size = s->array_size;
    if (also_read) record_read(s);
    if (!s->writable) {
      switch (s->kind) {
        case SymbolKind::kConstant:
          error(target.loc, "cannot assign to constant " + quoted(s->name));
          break;
        case SymbolKind::kFuncParam:
          error(target.loc, "cannot assign to parameter " + quoted(s->name) + " of function " +
                                quoted(s->function ? s->function->name : "") +
                                ": declare it 'output'");
          break;
        default:
          error(target.loc, "cannot assign to read-only global " + quoted(s->name) + " in " +
                                std::string(shader_kind_name(kind_)) + " shaders");
          break;
      }
      return nullptr;
    }
    record_write(s);
    return s;
  }

  void expr_no_hint(Expr& e) {
    // Check a subtree for its own errors when it cannot be used (bad lvalue).
    for (ExprPtr& o : e.operands) expr(o, kNoHint);
  }

  void incdec(Expr& e) {
    Expr& target = *e.operands[0];
    Symbol* s = lvalue(target, std::string("'") + std::string(op_spelling(e.unary_op)) + "'", true);
    if (!s) return;
    if (target.kind == ExprKind::kVariable && s->array_size >= 0) {
      error(e.loc, "'" + std::string(op_spelling(e.unary_op)) + "' needs a float variable, " +
                       quoted(s->name) + " is an array (" + array_tname(s->type, s->array_size) +
                       ")");
      return;
    }
    if (s->type != Type::kFloat) {
      error(e.loc, "'" + std::string(op_spelling(e.unary_op)) + "' needs a float variable, " +
                       quoted(s->name) + " is " + tname(s->type));
      return;
    }
    e.type = Type::kFloat;
  }

  void binary(Expr& e, Type hint) {
    BinaryOp op = e.binary_op;
    // A triple context flows into + and - (so `P + (0, 0, 1)` and
    // `color c = a + noise(P)` pick triples), but not into * and /, where
    // scaling by a float is the common case.
    Type operand_hint = (op == BinaryOp::kAdd || op == BinaryOp::kSub) ? hint : kNoHint;
    expr(e.operands[0], operand_hint, &e);
    expr(e.operands[1], operand_hint, &e);
    Type ta = e.operands[0]->type, tb = e.operands[1]->type;
    if (ta == Type::kError || tb == Type::kError) return;
    switch (op) {
      case BinaryOp::kAdd:
      case BinaryOp::kSub:
      case BinaryOp::kMul:
      case BinaryOp::kDiv:
        return same_type_operands(e, ta, tb, false);
      case BinaryOp::kEq:
      case BinaryOp::kNe:
        return same_type_operands(e, ta, tb, true);
      case BinaryOp::kMod:
        return float_operands(e, ta, tb, "; '%' needs floats", Type::kFloat);
      case BinaryOp::kDot:
        return dot_product(e, ta, tb);
      case BinaryOp::kCross:
        return cross_product(e, ta, tb);
      case BinaryOp::kLt:
      case BinaryOp::kLe:
      case BinaryOp::kGt:
      case BinaryOp::kGe:
        return float_operands(e, ta, tb, "; comparisons need floats", Type::kBool);
      case BinaryOp::kAnd:
      case BinaryOp::kOr:
        return logical(e, ta, tb);
    }
  }

  void invalid_operands(const Expr& e, Type ta, Type tb, const std::string& why) {
    error(e.loc, "invalid operands to binary '" + std::string(op_spelling(e.binary_op)) + "' (" +
                     tname(ta) + " and " + tname(tb) + ")" + why);
  }

  // + - * / and == !=: both operands converted to their common type
  // (strings compare, but do not add).
  void same_type_operands(Expr& e, Type ta, Type tb, bool equality) {
    Type common = unify(ta, tb);
    if (common == Type::kString && equality) {
      e.type = Type::kBool;
      return;
    }
    if (common == Type::kError || common == Type::kString || common == Type::kVoid) {
      invalid_operands(e, ta, tb,
                       ta == Type::kColor || tb == Type::kColor
                           ? "; colors do not mix with points, vectors or normals"
                           : "");
      return;
    }
    coerce(e.operands[0], common, "an operand");
    coerce(e.operands[1], common, "an operand");
    e.type = equality ? Type::kBool : common;
  }

  void dot_product(Expr& e, Type ta, Type tb) {
    if (!is_triple(ta) || !is_triple(tb) || (is_spatial(ta) != is_spatial(tb))) {
      return invalid_operands(e, ta, tb,
                              "; '.' is the dot product of two points, vectors, normals or colors");
    }
    e.type = Type::kFloat;
  }

  void cross_product(Expr& e, Type ta, Type tb) {
    if (!is_spatial(ta) || !is_spatial(tb)) {
      return invalid_operands(e, ta, tb,
                              "; '^' is the cross product of two points, vectors or normals");
    }
    e.type = Type::kVector;
  }

  // && and ||: floats or comparisons, left as they are.
  void logical(Expr& e, Type ta, Type tb) {
    if (!is_scalar(ta) || !is_scalar(tb)) {
      return invalid_operands(
          e, ta, tb,
          "; '" + std::string(op_spelling(e.binary_op)) + "' needs floats or comparisons");
    }
    e.type = Type::kBool;
  }

  // % and the comparisons: floats (or comparisons, converted) on both sides.
  void float_operands(Expr& e, Type ta, Type tb, const char* why, Type result) {
    if (!is_scalar(ta) || !is_scalar(tb)) return invalid_operands(e, ta, tb, why);
    coerce(e.operands[0], Type::kFloat, "an operand");
    coerce(e.operands[1], Type::kFloat, "an operand");
    e.type = result;
  }

  bool condition(ExprPtr& c, std::string_view what) {
    if (c->kind == ExprKind::kAssign && c->assign_op == AssignOp::kAssign) {
      warning(c->loc, "assignment used as a condition; did you mean '=='?");
    }
    expr(c, kNoHint);
    if (c->type == Type::kError) return false;
    if (!is_scalar(c->type)) {
      error(start_loc(*c),
            std::string(what) + " must be a float or a comparison, not " + tname(c->type));
      return false;
    }
    return true;
  }

  void ternary(Expr& e, Type hint) {
    condition(e.operands[0], "the condition of '?:'");
    ExprPtr& a = e.operands[1];
    ExprPtr& b = e.operands[2];
    expr(a, hint);
    expr(b, hint);
    if (a->type == Type::kError || b->type == Type::kError) return;
    Type common =
        a->type == Type::kBool && b->type == Type::kBool ? Type::kBool : unify(a->type, b->type);
    if (common == Type::kError) {
      error(e.loc, "the branches of '?:' have incompatible types " + tname(a->type) + " and " +
                       tname(b->type));
      return;
    }
    coerce(a, common, "a branch of '?:'");
    coerce(b, common, "a branch of '?:'");
    e.type = common;
  }

  void assign(Expr& e) {
    bool compound = e.assign_op != AssignOp::kAssign;
    Symbol* s = lvalue(*e.operands[0], "assignment", compound);
    ExprPtr& value = e.operands[1];
    if (s && e.operands[0]->kind == ExprKind::kVariable && s->array_size >= 0) {
      return assign_array(e, *s);
    }
    expr(value, s ? s->type : kNoHint);
    if (!s || value->type == Type::kError) return;
    Type t = s->type;
    if (!compound) {
      if (coerce(value, t, "assignment")) e.type = t;
      return;
    }
    // x op= y is x = x op y, and x op y must keep x's type.
    std::string spelled(op_spelling(e.assign_op));
    Type common = unify(t, value->type);
    if (t == Type::kString || common != t) {
      error(e.loc, "invalid operands to '" + spelled + "' (" + tname(t) + " and " +
                       tname(value->type) + ")");
      return;
    }
    coerce(value, t, "assignment");
    e.type = t;
  }

  // a = b for two arrays of one element type and length (a copy).
  void assign_array(Expr& e, const Symbol& s) {
    ExprPtr& value = e.operands[1];
    array_operand(value, s.type);
    if (value->type == Type::kError) return;
    if (e.assign_op != AssignOp::kAssign) {
      error(e.loc, "'" + std::string(op_spelling(e.assign_op)) + "' cannot apply to the array " +
                       quoted(s.name) + ": assign its elements");
      return;
    }
    if (!same_array(*value, s.type, s.array_size)) {
      error(start_loc(*value), "cannot assign " + array_tname(value->type, value->array_size) +
                                   " to the array " + quoted(s.name) + " (" +
                                   array_tname(s.type, s.array_size) + ")");
      return;
    }
    e.type = s.type;
    e.array_size = s.array_size;
  }

  // Whether `v` is an array of type `t` whose length can be `length` (a 0
  // on either side, a function's `name[]`, is checked when it is inlined).
  static bool same_array(const Expr& v, Type t, int length) {
    return v.array_size >= 0 && v.type == t &&
           (v.array_size == length || v.array_size == 0 || length == 0);
  }

  // The length of an array declared `name[size]` or `name[]`: the size must
  // be a constant integer; without one the initializer's count, or 0 (any
  // length) where `unsized_ok` (function parameters). 0 after an error too.
  int array_length(ExprPtr& size, const Expr* init, const std::string& name, SourceLoc loc,
                   bool unsized_ok) {
    if (!size) {
      if (init && init->kind == ExprKind::kArrayInit) {
        if (!init->operands.empty()) return static_cast<int>(init->operands.size());
        error(init->loc, "the array " + quoted(name) + " cannot be empty");
        return 0;
      }
      if (!unsized_ok) {
        error(loc, "the array " + quoted(name) + " needs a length: " + name + "[n], or " + name +
                       "[] = {...}");
      }
      return 0;
    }
    expr(size, Type::kFloat);
    if (size->type == Type::kError) return 0;
    std::optional<ConstValue> c =
        is_scalar(size->type) ? fold_constant(*size) : std::optional<ConstValue>();
    if (!c || c->v[0] != std::floor(c->v[0]) || c->v[0] < 1 || c->v[0] > kMaxArrayLength) {
      error(start_loc(*size), "the length of the array " + quoted(name) +
                                  " must be a constant whole number from 1 to " +
                                  std::to_string(kMaxArrayLength));
      return 0;
    }
    return static_cast<int>(c->v[0]);
  }

  // The initializer of an array of `length` elements of `t`: `{...}` or
  // another array.
  void array_initializer(ExprPtr& init, Type t, int length, const std::string& name) {
    if (init->kind == ExprKind::kArrayInit) {
      for (ExprPtr& el : init->operands) {
        expr(el, t);
        coerce(el, t, "an element of the initializer of " + quoted(name));
      }
      init->type = t;
      init->array_size = static_cast<int>(init->operands.size());
      if (length > 0 && init->array_size != length) {
        error(init->loc, "the initializer of " + quoted(name) + " has " +
                             std::to_string(init->array_size) + " elements; the array has " +
                             std::to_string(length));
      }
      return;
    }
    array_operand(init, t);
    if (init->type == Type::kError) return;
    if (!same_array(*init, t, length)) {
      error(start_loc(*init), "cannot initialize the array " + quoted(name) + " (" +
                                  array_tname(t, length) + ") with " +
                                  array_tname(init->type, init->array_size) +
                                  ": use {...} or an array of that type");
    }
  }

  // The array lengths of a function's parameters, before calls are checked.
  void resolve_param_arrays(FunctionDecl& fn) {
    for (ParamDecl& p : fn.params) {
      if (p.is_array) p.array_length = array_length(p.array_size, nullptr, p.name, p.loc, true);
    }
  }

  // --- calls --------------------------------------------------------------------

  // Resolves a call to its cheapest candidate, then checks each argument by
  // the class of the parameter it binds to.
  void call(Expr& e, Type hint) {
    for (ExprPtr& arg : e.operands) array_operand(arg, kNoHint);
    e.type = Type::kError;
    std::vector<Candidate> candidates = candidates_for(e.text);
    if (candidates.empty()) return unknown_function(e);
    for (const ExprPtr& arg : e.operands) {
      if (arg->type == Type::kError) return;  // already reported
    }
    bool any_count = false;
    const Candidate* best = best_candidate(candidates, e, hint, any_count);
    if (!best) return no_matching_candidate(e, candidates, any_count);
    const Candidate c = *best;
    bind_callee(e, c);
    for (std::size_t i = 0; i < e.operands.size(); ++i) check_argument(e, c, i);
    e.type = c.result();
  }

  // The user functions named `name`, then the built-in's overloads.
  std::vector<Candidate> candidates_for(const std::string& name) const {
    std::vector<Candidate> candidates;
    for (auto it = local_functions_.rbegin(); it != local_functions_.rend(); ++it) {
      if ((*it)->name == name) candidates.push_back(Candidate{*it, nullptr, -1});
    }
    if (!candidates.empty()) {
      // Nested functions hide global ones of the same name.
    } else if (auto it = functions_.find(name); it != functions_.end()) {
      for (FunctionDecl* f : it->second) candidates.push_back(Candidate{f, nullptr, -1});
    }
    if (const Builtin* b = find_builtin(name)) {
      for (std::size_t i = 0; i < b->overloads.size(); ++i) {
        candidates.push_back(Candidate{nullptr, b, static_cast<int>(i)});
      }
    }
    return candidates;
  }

  void unknown_function(const Expr& e) {
    static const std::set<std::string, std::less<>> kTextureFunctions = {"environment", "shadow",
                                                                         "bump", "textureinfo"};
    if (lookup(e.text)) {
      error(e.loc, quoted(e.text) + " is a variable, not a function");
    } else if (kTextureFunctions.count(e.text)) {
      error(e.loc, e.text + "() is not supported: only texture() lookups are available");
    } else {
      error(e.loc, "call to unknown function " + quoted(e.text));
    }
  }

  // The summed conversion cost of passing e's arguments to `c`, or -1 when
  // one cannot be passed (an output argument must match exactly).
  static int call_cost(const Candidate& c, const Expr& e) {
    int cost = 0;
    for (std::size_t i = 0; i < e.operands.size() && cost >= 0; ++i) {
      Type from = e.operands[i]->type, to = c.param_type(i);
      int want = c.param_array(i), have = e.operands[i]->array_size;
      if (want >= 0 || have >= 0) {
        // Arrays pass by reference: the element type must match exactly.
        if (want < 0 || !same_array(*e.operands[i], to, want)) cost = -1;
        continue;
      }
      if (c.param_class(i) == ParamClass::kOptions) {
        cost = options_cost(c, e, i) ? cost : -1;
        continue;
      }
      int k = c.param_class(i) == ParamClass::kOutput ? (from == to ? 0 : -1)
                                                      : conversion_cost(from, to);
      cost = k < 0 ? -1 : cost + k;
    }
    return cost;
  }

  // texture()'s "name", value pairs: a string name, then a float or a
  // string, never a name without its value.
  static bool options_cost(const Candidate& c, const Expr& e, std::size_t i) {
    std::size_t first = c.builtin->overloads[c.overload].params.size() - 1;
    Type from = e.operands[i]->type;
    if ((i - first) % 2 == 0) return from == Type::kString && i + 1 < e.operands.size();
    return from == Type::kString || conversion_cost(from, Type::kFloat) >= 0;
  }

  // Lowest cost wins; among equals, the one returning the context's type,
  // then the first (user functions come before built-ins). `any_count` says
  // whether any candidate took this many arguments.
  static const Candidate* best_candidate(const std::vector<Candidate>& candidates, const Expr& e,
                                         Type hint, bool& any_count) {
    const Candidate* best = nullptr;
    int best_cost = 0;
    for (const Candidate& c : candidates) {
      if (!c.accepts_count(e.operands.size())) continue;
      any_count = true;
      int cost = call_cost(c, e);
      if (cost < 0) continue;
      bool better = !best || cost < best_cost ||
                    (cost == best_cost && c.result() == hint && best->result() != hint);
      if (better) {
        best = &c;
        best_cost = cost;
      }
    }
    return best;
  }

  void no_matching_candidate(const Expr& e, const std::vector<Candidate>& candidates,
                             bool any_count) {
    std::string args;
    for (std::size_t i = 0; i < e.operands.size(); ++i) {
      const Expr& a = *e.operands[i];
      args += (i ? ", " : "") + std::string(type_name(a.type));
      if (a.array_size >= 0) args += "[" + (a.array_size ? std::to_string(a.array_size) : "") + "]";
    }
    std::string msg = any_count
                          ? "no matching overload for call to " + quoted(e.text + "(" + args + ")")
                          : "wrong number of arguments to " + quoted(e.text) + ": got " +
                                std::to_string(e.operands.size());
    msg += "; candidates: ";
    std::size_t shown = 0;
    for (const Candidate& c : candidates) {
      if (shown == kCandidatesShown) {
        msg += ", and " + std::to_string(candidates.size() - shown) + " more";
        break;
      }
      msg += (shown++ ? ", " : "") + c.signature();
    }
    error(e.loc, msg);
  }

  // Records what the call resolved to: the built-in and overload, or the
  // user function (an edge of the call graph).
  void bind_callee(Expr& e, const Candidate& c) {
    if (c.builtin) {
      e.builtin = c.builtin->id;
      e.overload = c.overload;
      if ((c.builtin->flags & kSurfaceOnly) && kind_ != ShaderKind::kSurface) {
        error(e.loc, quoted(e.text) + " can only be used in surface shaders");
      }
    } else {
      e.function = c.function;
      calls_->push_back(FunctionDecl::CallSite{c.function, e.loc});
    }
  }

  void check_argument(Expr& e, const Candidate& c, std::size_t i) {
    ExprPtr& arg = e.operands[i];
    switch (c.param_class(i)) {
      case ParamClass::kOutput:
        if (arg->kind != ExprKind::kVariable &&
            !(arg->kind == ExprKind::kIndex && arg->operands[0]->kind == ExprKind::kVariable)) {
          error(start_loc(*arg), "argument " + std::to_string(i + 1) + " of " + quoted(e.text) +
                                     " is an output and needs a variable");
        } else {
          lvalue(*arg, "an output argument", true, true);
        }
        break;
      case ParamClass::kArray:
        break;  // matched exactly by call_cost
      case ParamClass::kSpace:
        if (arg->kind == ExprKind::kString) check_space(arg->text, Type::kPoint, arg->loc);
        coerce(arg, Type::kString, "argument");
        break;
      case ParamClass::kBasis:
        if (arg->kind == ExprKind::kString) check_basis(arg->text, arg->loc);
        break;
      case ParamClass::kValue:
        coerce(arg, c.param_type(i), "argument " + std::to_string(i + 1) + " of " + quoted(e.text));
        break;
      case ParamClass::kOptions:
        check_option(e, c, i);
        break;
    }
  }

  // One argument of texture()'s option tail: names are literals texture()
  // knows; a value has the type its name takes.
  void check_option(Expr& e, const Candidate& c, std::size_t i) {
    std::size_t first = c.builtin->overloads[c.overload].params.size() - 1;
    ExprPtr& arg = e.operands[i];
    if ((i - first) % 2 == 0) {
      auto names = texture_options();
      if (arg->kind != ExprKind::kString) {
        error(start_loc(*arg), "a texture option name must be a string literal");
      } else if (std::find(names.begin(), names.end(), arg->text) == names.end()) {
        error(arg->loc,
              "unknown texture option " + quoted(arg->text) + "; expected one of " + join(names));
      }
      return;
    }
    const Expr& name = *e.operands[i - 1];
    if (name.kind != ExprKind::kString) return;
    if (texture_option_is_string(name.text)) {
      coerce(arg, Type::kString, "the texture option " + quoted(name.text));
    } else {
      coerce(arg, Type::kFloat, "the texture option " + quoted(name.text));
    }
  }

  void check_basis(const std::string& basis, SourceLoc loc) {
    auto bases = spline_bases();
    if (std::find(bases.begin(), bases.end(), basis) != bases.end()) return;
    error(loc, "unknown spline basis " + quoted(basis) + "; expected " + join(bases));
  }

  void check_space(const std::string& space, Type type, SourceLoc loc) {
    auto spaces = type == Type::kColor ? color_spaces() : coordinate_spaces();
    if (std::find(spaces.begin(), spaces.end(), space) != spaces.end()) return;
    error(loc, std::string("unknown ") + (type == Type::kColor ? "color" : "coordinate") +
                   " space " + quoted(space) + "; expected one of " + join(spaces));
  }

  // --- tuples and casts -------------------------------------------------------------

  // Checks the components of a tuple `e` and turns it into kConstruct(type).
  void construct(Expr& e, Type type) {
    if (e.operands.size() != 3) {
      for (ExprPtr& o : e.operands) expr(o, kNoHint);
      error(e.loc, "a tuple needs exactly 3 components, not " + std::to_string(e.operands.size()));
      return;
    }
    bool ok = true;
    for (ExprPtr& o : e.operands) {
      expr(o, kNoHint);
      if (o->type == Type::kError) {
        ok = false;
      } else if (!is_scalar(o->type)) {
        error(start_loc(*o), "tuple components must be floats, not " + tname(o->type));
        ok = false;
      } else {
        coerce(o, Type::kFloat, "a tuple");
      }
    }
    e.kind = ExprKind::kConstruct;
    e.target = type;
    e.type = ok ? type : Type::kError;
  }

  void tuple(ExprPtr& e, Type hint) {
    if (!is_triple(hint)) {
      for (ExprPtr& o : e->operands) expr(o, kNoHint);
      error(e->loc,
            "a tuple (x, y, z) needs a type here: write point(x, y, z), vector(...), "
            "normal(...) or color(...)");
      e->type = Type::kError;
      return;
    }
    construct(*e, hint);
  }

  void cast(ExprPtr& e) {
    Type target = e->target;
    if (e->has_space) {
      if (!is_triple(target)) {
        error(e->loc,
              "a space name is only allowed when constructing a point, vector, normal or "
              "color");
        e->has_space = false;
      } else {
        check_space(e->space, target, e->loc);
      }
    }
    ExprPtr& operand = e->operands[0];
    if (operand->kind == ExprKind::kTuple) {
      if (!is_triple(target)) {
        for (ExprPtr& o : operand->operands) expr(o, kNoHint);
        error(e->loc, "cannot make a " + tname(target) + " from a tuple");
        e->type = Type::kError;
        return;
      }
      ExprPtr t = std::move(operand);
      t->loc = e->loc;
      t->space = e->has_space ? e->space : "";
      construct(*t, target);
      e = std::move(t);
      return;
    }
    expr(operand, target);
    Type from = operand->type;
    if (from == Type::kError) {
      e->type = Type::kError;
      return;
    }
    if (is_triple(target) && is_scalar(from) && e->has_space) {
      coerce(operand, Type::kFloat, "a cast");
      e->kind = ExprKind::kConstruct;
      e->type = target;
      return;
    }
    // point "object" (P): a triple given in that space.
    if (is_triple(target) && is_triple(from) && e->has_space &&
        conversion_cost(from, target) >= 0) {
      if (from != target) wrap_convert(operand, target);
      e->kind = ExprKind::kConstruct;
      e->type = target;
      return;
    }
    if (e->has_space) {
      error(e->loc, "a space name needs (x, y, z), a float or a triple, not " + tname(from));
      e->type = Type::kError;
      return;
    }
    // An explicit cast also takes a color to a point, vector or normal and
    // back, component by component (`vector(Cs)`), as RenderMan compilers do;
    // only the implicit conversions keep colors and spatial triples apart.
    const bool triple_cast = is_triple(from) && is_triple(target);
    if (from == Type::kVoid || (conversion_cost(from, target) < 0 && !triple_cast)) {
      error(e->loc, "cannot cast " + tname(from) + " to " + tname(target));
      e->type = Type::kError;
      return;
    }
    ExprPtr inner = std::move(operand);
    if (inner->type != target) {
      wrap_convert(inner, target);
      inner->explicit_cast = true;
    }
    e = std::move(inner);
  }

  // --- statements -----------------------------------------------------------------

  void stmt(Stmt& s) {
    switch (s.kind) {
      case StmtKind::kBlock:
        scopes_.emplace_back();
        for (StmtPtr& st : s.stmts) stmt(*st);
        scopes_.pop_back();
        return;
      case StmtKind::kDecl:
        return decl(s);
      case StmtKind::kExpr:
        return expression_statement(s);
      case StmtKind::kIf:
        condition(s.expr, "the condition of 'if'");
        scoped(*s.then_stmt);
        if (s.else_stmt) scoped(*s.else_stmt);
        return;
      case StmtKind::kWhile:
        condition(s.expr, "the condition of 'while'");
        return loop_body(*s.body);
      case StmtKind::kFor:
        return for_statement(s);
      case StmtKind::kBreak:
      case StmtKind::kContinue:
        return jump(s);
      case StmtKind::kReturn:
        return ret(s);
      case StmtKind::kIlluminance:
        return illuminance(s);
      case StmtKind::kIlluminate:
      case StmtKind::kSolar:
        return light_statement(s);
      case StmtKind::kEmpty:
        return;
      case StmtKind::kFunction:
        return nested_function(*s.function);
    }
  }

  // A function defined in a block: visible from here to the end of the
  // enclosing top-level function (or shader), preferred there over global
  // functions of the same name. Its body sees its own scopes, the globals,
  // and, through `extern`, the variables visible where it is defined.
  void nested_function(FunctionDecl& fn) {
    resolve_param_arrays(fn);
    for (const FunctionDecl* other : local_functions_) {
      if (other->name == fn.name && param_types(*other) == param_types(fn)) {
        error(fn.loc, "redefinition of function " + quoted(fn.name + "(" + param_types(fn) + ")") +
                          " (previous definition at " + where(sources_, other->loc) + ")");
        return;
      }
    }
    local_functions_.push_back(&fn);
    const FunctionDecl* saved_function = function_;
    GlobalSet* saved_reads = reads_;
    GlobalSet* saved_writes = writes_;
    std::vector<FunctionDecl::CallSite>* saved_calls = calls_;
    int saved_loops = loop_depth_, saved_illuminance = illuminance_depth_;
    std::vector<Scope> saved_scopes;
    saved_scopes.swap(scopes_);
    std::size_t enclosing_size = enclosing_.size();
    enclosing_.insert(enclosing_.end(), saved_scopes.begin(), saved_scopes.end());
    loop_depth_ = 0;
    illuminance_depth_ = 0;
    check_function(fn);
    enclosing_.resize(enclosing_size);
    scopes_.swap(saved_scopes);
    function_ = saved_function;
    reads_ = saved_reads;
    writes_ = saved_writes;
    calls_ = saved_calls;
    loop_depth_ = saved_loops;
    illuminance_depth_ = saved_illuminance;
  }

  // An expression whose value is dropped should do something.
  void expression_statement(Stmt& s) {
    if (s.expr->kind == ExprKind::kAssign) allow_array_ = true;  // a = b of two arrays
    expr(s.expr, kNoHint);
    ExprKind k = s.expr->kind;
    if (k != ExprKind::kAssign && k != ExprKind::kIncDec && k != ExprKind::kCall &&
        s.expr->type != Type::kError) {
      warning(start_loc(*s.expr), "expression result unused");
    }
  }

  // The init declaration's scope holds the whole loop.
  void for_statement(Stmt& s) {
    scopes_.emplace_back();
    if (s.init) stmt(*s.init);
    if (s.expr) condition(s.expr, "the condition of 'for'");
    if (s.step) expr(s.step, kNoHint);
    loop_body(*s.body);
    scopes_.pop_back();
  }

  // break and continue: inside a loop, and not across an illuminance block.
  void jump(const Stmt& s) {
    if (loop_depth_ != 0) return;
    std::string word = s.kind == StmtKind::kBreak ? "'break'" : "'continue'";
    error(s.loc, illuminance_depth_ > 0 ? word + " cannot leave an illuminance block"
                                        : word + " outside of a loop");
  }

  void scoped(Stmt& s) {
    scopes_.emplace_back();
    stmt(s);
    scopes_.pop_back();
  }

  void loop_body(Stmt& body) {
    ++loop_depth_;
    scoped(body);
    --loop_depth_;
  }

  void decl(Stmt& s) {
    for (Declarator& d : s.declarators) {
      if (s.is_extern) {
        // In a nested function, extern names a variable of the enclosing code.
        Symbol* outer = nullptr;
        for (auto it = enclosing_.rbegin(); it != enclosing_.rend() && !outer; ++it) {
          if (auto found = it->find(d.name); found != it->end()) outer = found->second;
        }
        if (outer && outer->kind != SymbolKind::kGlobal) {
          if ((outer->array_size >= 0) != d.is_array) {
            error(d.loc, "extern " + quoted(d.name) + " is declared " +
                             (d.is_array ? "an array" : "not an array") +
                             " but the enclosing variable is " +
                             array_tname(outer->type, outer->array_size));
          } else if (outer->type != s.decl_type) {
            error(d.loc, "extern " + quoted(d.name) + " is declared " + tname(s.decl_type) +
                             " but the enclosing variable is " + tname(outer->type));
          }
          if (d.init) error(start_loc(*d.init), "an extern declaration cannot have an initializer");
          d.symbol = outer;
          scopes_.back()[d.name] = outer;
          continue;
        }
        Symbol* g = nullptr;
        if (auto it = globals_.find(d.name); it != globals_.end()) g = it->second;
        if (!g || g->kind != SymbolKind::kGlobal || d.is_array) {
          error(d.loc, "extern " + quoted(d.name) + " does not name a global of " +
                           std::string(shader_kind_name(kind_)) + " shaders" +
                           (g && d.is_array ? " (globals are not arrays)" : ""));
        } else if (g->type != s.decl_type && !(is_spatial(g->type) && is_spatial(s.decl_type))) {
          error(d.loc, "extern " + quoted(d.name) + " is declared " + tname(s.decl_type) +
                           " but the global is " + tname(g->type));
        }
        if (d.init) error(start_loc(*d.init), "an extern declaration cannot have an initializer");
        d.symbol = g;
        continue;
      }
      int length = -1;
      if (d.is_array) length = array_length(d.array_size, d.init.get(), d.name, d.loc, false);
      if (d.init && d.is_array) {
        array_initializer(d.init, s.decl_type, length, d.name);
      } else if (d.init && d.init->kind == ExprKind::kArrayInit) {
        error(d.init->loc, "an array initializer '{...}' needs an array: " + quoted(d.name) +
                               " is not one (declare it " + d.name + "[n])");
        for (ExprPtr& o : d.init->operands) expr(o, kNoHint);
      } else if (d.init) {
        expr(d.init, s.decl_type);
        coerce(d.init, s.decl_type, "initialization of " + quoted(d.name));
      }
      d.symbol = declare(d.name, d.loc, SymbolKind::kLocal, s.decl_type);
      d.symbol->detail = s.detail;
      d.symbol->array_size = length;
    }
  }

  void ret(Stmt& s) {
    if (!function_) {
      if (s.expr) {
        expr(s.expr, kNoHint);
        error(s.loc, "a shader cannot return a value");
      }
      return;
    }
    Type rt = function_->return_type;
    if (rt == Type::kVoid) {
      if (s.expr) {
        expr(s.expr, kNoHint);
        error(s.loc, "void function " + quoted(function_->name) + " cannot return a value");
      }
      return;
    }
    if (!s.expr) {
      error(s.loc, "non-void function " + quoted(function_->name) + " must return a value");
      return;
    }
    expr(s.expr, rt);
    coerce(s.expr, rt, "return");
  }

  // Shared by illuminance/illuminate: (position [, axis, angle]).
  void position_axis_angle(Stmt& s, std::size_t first, bool position, std::string_view form) {
    std::size_t n = s.args.size() - first;
    std::size_t want_short = position ? 1 : 0;
    std::size_t want_long = want_short + 2;
    for (std::size_t i = first; i < s.args.size(); ++i) expr(s.args[i], kNoHint);
    if (n != want_short && n != want_long) {
      error(s.loc, std::string(form));
      return;
    }
    std::size_t i = first;
    if (position) {
      s.position = std::move(s.args[i++]);
      coerce(s.position, Type::kPoint, "the position argument");
    }
    if (n == want_long) {
      s.axis = std::move(s.args[i++]);
      coerce(s.axis, Type::kVector, "the axis argument");
      s.angle = std::move(s.args[i++]);
      coerce(s.angle, Type::kFloat, "the angle argument");
    }
    s.args.clear();
  }

  void illuminance(Stmt& s) {
    if (kind_ != ShaderKind::kSurface) {
      error(s.loc, "illuminance is only allowed in surface shaders");
    } else if (illuminance_depth_ > 0) {
      error(s.loc, "illuminance blocks cannot be nested");
    }
    std::size_t first = 0;
    if (!s.args.empty() && s.args[0]->kind == ExprKind::kString) {
      s.category = s.args[0]->text;
      first = 1;
    }
    position_axis_angle(s, first, true,
                        "illuminance expects ([category,] position) or ([category,] position, "
                        "axis, angle)");
    scopes_.emplace_back();
    for (GlobalId id : {GlobalId::kL, GlobalId::kCl}) {
      const GlobalInfo& g = global_info(id);
      Symbol* sym = program_.new_symbol();
      sym->kind = SymbolKind::kGlobal;
      sym->name = std::string(g.name);
      sym->type = g.type;
      sym->detail = g.detail;
      sym->writable = false;
      sym->global = id;
      scopes_.back()[sym->name] = sym;
      (id == GlobalId::kL ? s.light_L : s.light_Cl) = sym;
    }
    int saved_loops = loop_depth_;
    loop_depth_ = 0;
    ++illuminance_depth_;
    stmt(*s.body);
    --illuminance_depth_;
    loop_depth_ = saved_loops;
    scopes_.pop_back();
  }

  void light_statement(Stmt& s) {
    bool illuminate = s.kind == StmtKind::kIlluminate;
    const char* word = illuminate ? "illuminate" : "solar";
    if (kind_ != ShaderKind::kLight) {
      error(s.loc, std::string(word) + " is only allowed in light shaders");
    }
    position_axis_angle(s, 0, illuminate,
                        illuminate ? "illuminate expects (position) or (position, axis, angle)"
                                   : "solar expects () or (axis, angle)");
    scoped(*s.body);
  }

  static bool always_returns(const Stmt& s) {
    switch (s.kind) {
      case StmtKind::kReturn:
        return true;
      case StmtKind::kBlock:
        return std::any_of(s.stmts.begin(), s.stmts.end(),
                           [](const StmtPtr& st) { return always_returns(*st); });
      case StmtKind::kIf:
        return s.else_stmt && always_returns(*s.then_stmt) && always_returns(*s.else_stmt);
      default:
        return false;
    }
  }

  // --- functions and the shader -------------------------------------------------

  static std::string param_types(const FunctionDecl& f) {
    std::string s;
    for (std::size_t i = 0; i < f.params.size(); ++i) {
      s += (i ? ", " : "") + std::string(type_name(f.params[i].type));
      if (f.params[i].is_array) s += "[]";
    }
    return s;
  }

  void register_functions() {
    std::map<std::string, const FunctionDecl*> signatures;
    for (auto& fn : program_.functions) {
      function_names_.insert(fn->name);
      if (fn->nested) continue;  // registered where it is defined
      resolve_param_arrays(*fn);
      std::string key = fn->name + "(" + param_types(*fn) + ")";
      auto [it, inserted] = signatures.emplace(key, fn.get());
      if (!inserted) {
        error(fn->loc, "redefinition of function " + quoted(key) + " (previous definition at " +
                           where(sources_, it->second->loc) + ")");
        continue;
      }
      std::vector<FunctionDecl*>& same = functions_[fn->name];
      if (same.size() == kMaxOverloads) {
        error(fn->loc, "too many overloads of " + quoted(fn->name) + " (limit " +
                           std::to_string(kMaxOverloads) + ")");
        continue;
      }
      same.push_back(fn.get());
    }
  }

  void check_function(FunctionDecl& fn) {
    function_ = &fn;
    reads_ = &fn.reads;
    writes_ = &fn.writes;
    calls_ = &fn.calls;
    scopes_.emplace_back();
    for (std::size_t i = 0; i < fn.params.size(); ++i) {
      ParamDecl& p = fn.params[i];
      if (p.default_value) {
        error(start_loc(*p.default_value), "function parameters cannot have default values");
      }
      p.symbol = declare(p.name, p.loc, SymbolKind::kFuncParam, p.type);
      p.symbol->detail = p.detail;
      p.symbol->is_output = p.is_output;
      p.symbol->writable = p.is_output;
      p.symbol->index = static_cast<int>(i);
      p.symbol->array_size = p.array_length;
    }
    // Parameters and the outermost block share one scope, as in C.
    for (StmtPtr& st : fn.body->stmts) stmt(*st);
    scopes_.pop_back();
    if (fn.return_type != Type::kVoid && !always_returns(*fn.body)) {
      error(fn.body->end_loc, "control reaches the end of non-void function " + quoted(fn.name) +
                                  " without a return");
    }
    function_ = nullptr;
  }

  void check_shader(ShaderDecl& sh) {
    function_ = nullptr;
    reads_ = &sh.reads;
    writes_ = &sh.writes;
    calls_ = &sh.calls;
    scopes_.emplace_back();
    for (std::size_t i = 0; i < sh.params.size(); ++i) {
      ParamDecl& p = sh.params[i];
      if (p.is_array) {
        p.array_length = array_length(p.array_size, p.default_value.get(), p.name, p.loc, false);
      }
      if (!p.default_value) {
        error(p.loc, "shader parameter " + quoted(p.name) + " needs a default value");
      } else {
        // Defaults see the globals, not the other parameters.
        std::vector<Scope> saved;
        saved.swap(scopes_);
        if (p.is_array) {
          array_initializer(p.default_value, p.type, p.array_length, p.name);
        } else if (p.default_value->kind == ExprKind::kArrayInit) {
          error(p.default_value->loc,
                "an array initializer '{...}' needs an array: " + quoted(p.name) +
                    " is not one (declare it " + p.name + "[n])");
          p.default_value->type = Type::kError;
        } else {
          expr(p.default_value, p.type);
          coerce(p.default_value, p.type, "the default value of " + quoted(p.name));
        }
        scopes_.swap(saved);
      }
      p.symbol = declare(p.name, p.loc, SymbolKind::kParam, p.type);
      p.symbol->array_size = p.array_length;
      p.symbol->detail = p.detail;
      p.symbol->is_output = p.is_output;
      p.symbol->index = static_cast<int>(i);
    }
    for (StmtPtr& st : sh.body->stmts) stmt(*st);
    scopes_.pop_back();
  }

  // Every call that closes a cycle in the call graph is an error: functions
  // are inlined, so recursion has no meaning. A call f -> g closes a cycle
  // when f and g lie in one strongly connected component.
  void find_recursion() {
    const std::size_t n = program_.functions.size();
    std::unordered_map<const FunctionDecl*, std::size_t> id;
    for (std::size_t i = 0; i < n; ++i) id[program_.functions[i].get()] = i;
    CallGraph graph{program_, id};
    std::vector<std::size_t> comp = strongly_connected_components(graph);
    for (std::size_t f = 0; f < n && !diags_.saturated(); ++f) {
      const FunctionDecl& fn = *program_.functions[f];
      for (std::size_t k = 0; k < fn.calls.size(); ++k) {
        std::size_t g = graph.callee(f, k);
        if (comp[g] != comp[f]) continue;
        error(fn.calls[k].loc, "recursive call to " + quoted(program_.functions[g]->name) + " (" +
                                   call_chain(graph, comp, f, g) +
                                   "); functions are inlined and cannot recurse");
      }
    }
  }

  // The program's functions by index, and their calls as edges.
  struct CallGraph {
    const Program& program;
    std::unordered_map<const FunctionDecl*, std::size_t>& id;
    std::size_t size() const { return program.functions.size(); }
    std::size_t edges(std::size_t v) const { return program.functions[v]->calls.size(); }
    std::size_t callee(std::size_t v, std::size_t k) const {
      return id[program.functions[v]->calls[k].callee];
    }
  };
  static constexpr std::size_t kUnset = static_cast<std::size_t>(-1);

  // Each function's component (Tarjan's algorithm, iterative so that a long
  // call chain cannot exhaust the stack).
  static std::vector<std::size_t> strongly_connected_components(const CallGraph& graph) {
    const std::size_t n = graph.size();
    std::vector<std::size_t> index(n, kUnset), low(n, 0), comp(n, kUnset);
    std::vector<bool> on_stack(n, false);
    std::vector<std::size_t> stack;
    std::vector<std::pair<std::size_t, std::size_t>> work;  // (node, next edge)
    std::size_t counter = 0, components = 0;
    for (std::size_t root = 0; root < n; ++root) {
      if (index[root] != kUnset) continue;
      work.push_back({root, 0});
      while (!work.empty()) {
        auto& [v, k] = work.back();
        if (k == 0 && index[v] == kUnset) {
          index[v] = low[v] = counter++;
          stack.push_back(v);
          on_stack[v] = true;
        }
        if (k < graph.edges(v)) {
          std::size_t w = graph.callee(v, k++);
          if (index[w] == kUnset) {
            work.push_back({w, 0});
          } else if (on_stack[w]) {
            low[v] = std::min(low[v], index[w]);
          }
          continue;
        }
        std::size_t done = v;
        work.pop_back();
        if (!work.empty()) low[work.back().first] = std::min(low[work.back().first], low[done]);
        if (low[done] == index[done]) {
          std::size_t w;
          do {
            w = stack.back();
            stack.pop_back();
            on_stack[w] = false;
            comp[w] = components;
          } while (w != done);
          ++components;
        }
      }
    }
    return comp;
  }

  // "f -> g -> ... -> f": the chain g -> ... -> f by breadth-first search
  // inside their component.
  std::string call_chain(const CallGraph& graph, const std::vector<std::size_t>& comp,
                         std::size_t f, std::size_t g) const {
    const std::size_t n = graph.size();
    std::vector<std::size_t> parent(n, kUnset);
    std::vector<std::size_t> queue{g};
    parent[g] = g;
    for (std::size_t q = 0; q < queue.size() && parent[f] == kUnset; ++q) {
      std::size_t v = queue[q];
      for (std::size_t e = 0; e < graph.edges(v); ++e) {
        std::size_t w = graph.callee(v, e);
        if (parent[w] == kUnset && comp[w] == comp[f]) {
          parent[w] = v;
          queue.push_back(w);
        }
      }
    }
    std::vector<std::size_t> path;
    for (std::size_t v = f; v != g && parent[v] != kUnset; v = parent[v]) path.push_back(v);
    std::string chain = program_.functions[f]->name + " -> " + program_.functions[g]->name;
    for (auto it = path.rbegin(); it != path.rend(); ++it) {
      chain += " -> " + program_.functions[*it]->name;
    }
    return chain;
  }

  Program& program_;
  const SourceManager& sources_;
  std::uint32_t main_file_;
  Diagnostics& diags_;
  ShaderKind kind_ = ShaderKind::kDisplacement;

  Scope globals_;
  std::vector<Scope> scopes_;
  std::map<std::string, std::vector<FunctionDecl*>, std::less<>> functions_;
  /// Nested functions defined so far in the top-level function being checked.
  std::vector<FunctionDecl*> local_functions_;
  /// While checking a nested function: the scopes where it was defined.
  std::vector<Scope> enclosing_;
  std::set<std::string, std::less<>> function_names_;

  const FunctionDecl* function_ = nullptr;  // null while checking the shader
  GlobalSet* reads_ = nullptr;
  GlobalSet* writes_ = nullptr;
  std::vector<FunctionDecl::CallSite>* calls_ = nullptr;
  int loop_depth_ = 0;
  bool allow_array_ = false;  ///< the next expr() may name a whole array
  int illuminance_depth_ = 0;
};

}  // namespace

SourceLoc start_loc(const Expr& e) {
  const Expr* p = &e;
  while (true) {
    switch (p->kind) {
      case ExprKind::kBinary:
      case ExprKind::kTernary:
      case ExprKind::kAssign:
        p = p->operands[0].get();
        continue;
      case ExprKind::kIncDec:
        if (p->unary_op == UnaryOp::kPostInc || p->unary_op == UnaryOp::kPostDec) {
          p = p->operands[0].get();
          continue;
        }
        return p->loc;
      case ExprKind::kConvert:
        p = p->operands[0].get();
        continue;
      default:
        return p->loc;
    }
  }
}

bool check(Program& program, const SourceManager& sources, std::uint32_t main_file,
           Diagnostics& diags) {
  return Checker(program, sources, main_file, diags).run();
}

}  // namespace relief::lang
