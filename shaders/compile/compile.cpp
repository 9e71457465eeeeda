// Lowering of the checked AST to the tape (see compile.h): the driver (globals,
// parameters, the body, the outputs), statements and expressions. Built-in
// calls lower in lower_builtins.cpp, lower_noise.cpp and lower_lighting.cpp;
// the Lowerer they share is in lowerer.h.
#include "shaders/compile/compile.h"

#include <cmath>
#include <cstdio>
#include <optional>

#include "shaders/compile/lowerer.h"
#include "shaders/lang/checker.h"

namespace relief::shading {

std::string component_name(std::string_view base, int component) {
  static const char* kSuffix[] = {".x", ".y", ".z"};
  return std::string(base) + kSuffix[component];
}

namespace detail {

// ---- the shader ----

void Lowerer::run() {
  const lang::ShaderDecl& sh = prog_.shader();
  bind_program_globals();
  bind_parameters();
  Symbol* ret = flag("return");
  shader_returned_ = ret;
  write(ret, scalar(k(0.0)));
  exits_ = {ret};
  stmt(*sh.body);
  set_outputs(sh);
}

/// Globals the program names: bound to inputs (those of a surface's
/// illuminance blocks per light, when the block runs).
void Lowerer::bind_program_globals() {
  for (const auto& sym : prog_.program->symbols) {
    if (sym->kind != SymbolKind::kGlobal || sym->global == GlobalId::kCount) continue;
    if (global_syms_.count(sym->global)) {
      write(sym.get(), read(global_syms_[sym->global], loc_));
      continue;
    }
    for (const lang::GlobalInfo& g : lang::all_globals()) {
      if (g.id != sym->global) continue;
      if (g.illuminance_only && prog_.info.kind == lang::ShaderKind::kSurface) break;  // per light
      global_syms_[g.id] = sym.get();
      write(sym.get(), global_input(g));
    }
  }
}

/// A parameter's value: the scene's, else the folded default, else the
/// default expression (which may read globals).
Value Lowerer::parameter_value(const lang::ParamInfo& p) {
  auto it = opt_.params.find(p.name);
  Value v;
  if (p.array_size >= 0) {
    // An array: the scene's numbers (every element's, one after another),
    // else the folded default elements, else the default lowered.
    const std::size_t w = width_of(p.type), n = static_cast<std::size_t>(p.array_size);
    const std::string type =
        std::string(lang::type_name(p.type)) + "[" + std::to_string(p.array_size) + "]";
    if (it != opt_.params.end()) {
      if (w == 0) {
        throw LowerError{p.decl->loc, "parameter '" + p.name + "' is a " + type +
                                          ": a string array cannot be set, only its default used"};
      }
      if (it->second.v.size() != n * w) {
        throw LowerError{p.decl->loc, "parameter '" + p.name + "' is a " + type + ": give " +
                                          std::to_string(n * w) + " numbers" +
                                          (w == 3 ? " (" + std::to_string(n) + " triples)" : "") +
                                          ", not " + std::to_string(it->second.v.size())};
      }
      for (double x : it->second.v) v.r.push_back(k(x));
    } else if (p.default_elements) {
      for (const lang::ConstValue& c : *p.default_elements) {
        if (w == 0) v.texts.push_back(c.text);
        for (std::size_t i = 0; i < w; ++i) v.r.push_back(k(c.v[i]));
      }
    } else {
      v = array_value(*p.decl->default_value, p.type);
    }
    return v;
  }
  if (it != opt_.params.end()) {
    v.text = it->second.text;
    for (double x : it->second.v) v.r.push_back(k(x));
    if (lang::is_triple(p.type) && v.r.size() == 1) v = broadcast(v.r[0]);
    if (lang::is_triple(p.type) && v.r.size() != 3 && p.type != Type::kString) {
      throw LowerError{p.decl->loc, "parameter '" + p.name + "' needs 3 values"};
    }
  } else if (p.default_value) {
    v.text = p.default_value->text;
    int n = lang::is_triple(p.type) ? 3 : (p.type == Type::kString ? 0 : 1);
    for (int i = 0; i < n; ++i) v.r.push_back(k(p.default_value->v[i]));
  } else {
    v = expr(*p.decl->default_value);
  }
  return v;
}

void Lowerer::bind_parameters() {
  for (const lang::ParamInfo& p : prog_.info.params) write(p.symbol, parameter_value(p));
}

/// The outputs of the shader's kind: P and N, Ci and Oi, or Cl.
void Lowerer::set_outputs(const lang::ShaderDecl& sh) {
  switch (sh.kind) {
    case lang::ShaderKind::kDisplacement:
      b_.set_output("P", read(global(GlobalId::kP), sh.loc).r);
      b_.set_output("N", read(global(GlobalId::kN), sh.loc).r);
      break;
    case lang::ShaderKind::kSurface:
      b_.set_output("Ci", read(global(GlobalId::kCi), sh.loc).r);
      b_.set_output("Oi", read(global(GlobalId::kOi), sh.loc).r);
      break;
    default:
      if (global_syms_.count(GlobalId::kCl))
        b_.set_output("Cl", read(global_syms_[GlobalId::kCl], sh.loc).r);
      break;
  }
}

// ---- statements ----

bool Lowerer::may_exit(const Stmt& s, bool in_loop) const {
  switch (s.kind) {
    case StmtKind::kBreak:
    case StmtKind::kContinue:
      return !in_loop;
    case StmtKind::kReturn:
      return true;
    case StmtKind::kBlock:
      for (const auto& c : s.stmts)
        if (may_exit(*c, in_loop)) return true;
      return false;
    case StmtKind::kIf:
      return (s.then_stmt && may_exit(*s.then_stmt, in_loop)) ||
             (s.else_stmt && may_exit(*s.else_stmt, in_loop));
    case StmtKind::kWhile:
    case StmtKind::kFor:
      return s.body && may_exit(*s.body, true);
    case StmtKind::kIlluminance:
    case StmtKind::kIlluminate:
    case StmtKind::kSolar:
      return s.body && may_exit(*s.body, in_loop);
    default:
      return false;
  }
}

void Lowerer::stmts(const std::vector<lang::StmtPtr>& list, std::size_t from) {
  for (std::size_t i = from; i < list.size(); ++i) {
    stmt(*list[i]);
    if (i + 1 < list.size() && may_exit(*list[i], false) && !exits_.empty()) {
      // The rest runs only where no break/continue/return happened.
      Reg a = alive();
      branch(
          a, [&] { stmts(list, i + 1); }, [] {});
      return;
    }
  }
}

void Lowerer::stmt(const Stmt& s) {
  loc_ = s.loc;
  switch (s.kind) {
    case StmtKind::kBlock:
      stmts(s.stmts, 0);
      break;
    case StmtKind::kEmpty:
    case StmtKind::kFunction:  // inlined where it is called
      break;
    case StmtKind::kExpr:
      expr(*s.expr);
      break;
    case StmtKind::kDecl:
      declaration(s);
      break;
    case StmtKind::kIf:
      if_stmt(s);
      break;
    case StmtKind::kWhile:
    case StmtKind::kFor:
      loop_stmt(s);
      break;
    case StmtKind::kBreak:
      if (loops_.empty()) throw LowerError{s.loc, "break outside a loop"};
      write(loops_.back().broken, scalar(k(1.0)));
      break;
    case StmtKind::kContinue:
      if (loops_.empty()) throw LowerError{s.loc, "continue outside a loop"};
      write(loops_.back().continued, scalar(k(1.0)));
      break;
    case StmtKind::kReturn:
      return_stmt(s);
      break;
    case StmtKind::kIlluminance:
      illuminance(s);
      break;
    case StmtKind::kIlluminate:
    case StmtKind::kSolar:
      illuminate_or_solar(s);
      break;
  }
}

void Lowerer::declaration(const Stmt& s) {
  for (const auto& d : s.declarators) {
    if (s.is_extern) continue;
    if (d.symbol->array_size >= 0) {
      Value v;
      if (d.init) {
        v = array_value(*d.init, s.decl_type);
      } else {
        // Elements start at 0 (strings empty), as the scalars do.
        for (int i = 0; i < d.symbol->array_size; ++i) {
          if (s.decl_type == Type::kString) v.texts.emplace_back();
          for (std::size_t c = 0; c < width_of(s.decl_type); ++c) v.r.push_back(k(0.0));
        }
      }
      write(d.symbol, std::move(v));
    } else if (d.init) {
      write(d.symbol, expr(*d.init));
    } else {
      write(d.symbol, zero_of(s.decl_type));
    }
  }
}

void Lowerer::if_stmt(const Stmt& s) {
  Reg c = expr(*s.expr)[0];
  branch(
      c, [&] { stmt(*s.then_stmt); },
      [&] {
        if (s.else_stmt) stmt(*s.else_stmt);
      });
}

namespace {
/// Whether `e` gives a string a value or reads a string array's element:
/// strings are known at compile time only, so a loop that does must run
/// at compile time (unrolled_loop).
bool uses_strings(const lang::Expr* e) {
  if (!e) return false;
  if (e->kind == ExprKind::kAssign && e->type == Type::kString) return true;
  if (e->kind == ExprKind::kIndex && e->operands[0]->type == Type::kString) return true;
  if (e->kind == ExprKind::kTernary && e->type == Type::kString) return true;
  if (e->kind == ExprKind::kCall) {
    // A string output argument (attribute("user:tag", s), a function's
    // output string parameter). A function's own string locals are new at
    // every call and need no unrolling.
    for (std::size_t i = 0; i < e->operands.size(); ++i) {
      if (e->operands[i]->type != Type::kString) continue;
      if (e->function) {
        if (i < e->function->params.size() && e->function->params[i].is_output) return true;
      } else if (e->builtin != lang::BuiltinId::kCount && e->overload >= 0) {
        const auto& params = lang::builtin(e->builtin).overloads[std::size_t(e->overload)].params;
        if (i < params.size() && params[i].cls == lang::ParamClass::kOutput) return true;
      }
    }
  }
  for (const lang::ExprPtr& o : e->operands)
    if (uses_strings(o.get())) return true;
  return false;
}
bool uses_strings(const Stmt* s) {
  if (!s) return false;
  for (const lang::StmtPtr& t : s->stmts)
    if (uses_strings(t.get())) return true;
  for (const lang::Declarator& d : s->declarators)
    if (uses_strings(d.init.get()) || (s->decl_type == Type::kString && d.init)) return true;
  return uses_strings(s->expr.get()) || uses_strings(s->step.get()) ||
         uses_strings(s->then_stmt.get()) || uses_strings(s->else_stmt.get()) ||
         uses_strings(s->init.get()) || uses_strings(s->body.get());
}
/// The most iterations unrolled_loop runs (the tape's size limit still holds).
constexpr std::size_t kMaxUnrolledIterations = 4096;
}  // namespace

/// Whether the loop's first test (its condition, with the break and return
/// flags) is known at compile time; the test's writes are undone. A loop over
/// strings whose first test is not known stays a tape loop, as before: it
/// compiles when its strings do not change from one iteration to the next.
bool Lowerer::condition_known(const Stmt& s, const std::vector<const Symbol*>& stop) {
  const Env before = env_;
  Reg c = s.expr ? expr(*s.expr)[0] : k(1.0);
  for (const Symbol* f : stop) c = op(Op::kAnd, c, op(Op::kNot, read(f, loc_)[0]));
  env_ = before;
  return b_.is_constant(c);
}

/// A loop over strings runs at compile time: while its condition (with the
/// break and return flags) is a constant, each iteration's body is lowered
/// in turn, so that a counter indexes a string array with a known value.
void Lowerer::unrolled_loop(const Stmt& s, Symbol* broken, Symbol* continued,
                            const std::vector<const Symbol*>& stop) {
  const Env before = env_;
  // The body's locals end with the loop, as loop() ends them.
  auto end_locals = [&] {
    for (auto it = env_.begin(); it != env_.end();)
      it = before.count(it->first) ? std::next(it) : env_.erase(it);
  };
  for (std::size_t iteration = 0;; ++iteration) {
    loc_ = s.loc;
    Reg c = s.expr ? expr(*s.expr)[0] : k(1.0);
    for (const Symbol* f : stop) c = op(Op::kAnd, c, op(Op::kNot, read(f, loc_)[0]));
    if (!b_.is_constant(c)) {
      throw LowerError{s.loc,
                       "this loop gives a string a value, so it runs at compile time, but whether "
                       "it goes on is not known then (a condition on varying values)"};
    }
    if (b_.constant_value(c) == 0.0) return end_locals();
    if (iteration == kMaxUnrolledIterations) {
      throw LowerError{s.loc,
                       "this loop gives a string a value, so it runs at compile time, and "
                       "it did not end within " +
                           std::to_string(kMaxUnrolledIterations) + " iterations"};
    }
    loop_iteration(s, broken, continued);
  }
}

/// One pass of a loop's body and, unless it broke out, its step.
void Lowerer::loop_iteration(const Stmt& s, Symbol* broken, Symbol* continued) {
  write(continued, scalar(k(0.0)));
  exits_.push_back(broken);
  exits_.push_back(continued);
  stmt(*s.body);
  exits_.pop_back();
  exits_.pop_back();
  if (s.kind == StmtKind::kFor && s.step) {
    Reg go = op(Op::kNot, read(broken, s.loc)[0]);
    branch(
        go, [&] { expr(*s.step); }, [] {});
  }
}

/// while and for: break and continue become flags, the loop runs while its
/// condition holds and neither its break flag nor an enclosing return is set.
void Lowerer::loop_stmt(const Stmt& s) {
  if (s.kind == StmtKind::kFor && s.init) stmt(*s.init);
  Symbol* broken = flag("break");
  Symbol* continued = flag("continue");
  write(broken, scalar(k(0.0)));
  write(continued, scalar(k(0.0)));
  loops_.push_back({broken, continued});
  std::vector<const Symbol*> stop = exits_;
  stop.push_back(broken);
  if ((uses_strings(s.body.get()) || uses_strings(s.expr.get()) || uses_strings(s.step.get())) &&
      condition_known(s, stop)) {
    unrolled_loop(s, broken, continued, stop);
  } else {
    loop([&] { return s.expr ? expr(*s.expr)[0] : k(1.0); },
         [&] { loop_iteration(s, broken, continued); }, stop);
  }
  loops_.pop_back();
  env_.erase(broken);
  env_.erase(continued);
}

void Lowerer::return_stmt(const Stmt& s) {
  if (!fns_.empty()) {
    if (s.expr && fns_.back().result) write(fns_.back().result, expr(*s.expr));
    write(fns_.back().returned, scalar(k(1.0)));
  } else {
    write(shader_returned_, scalar(k(1.0)));
  }
}

// ---- expressions ----

// ---- arrays ----

Lowerer::ElementRef Lowerer::element_ref(const Expr& e) {
  const Expr& base = *e.operands[0];
  const Expr& ix = *e.operands[1];
  ElementRef ref;
  ref.array = base.symbol;
  ref.count = elements_of(read(base.symbol, base.loc), base.type);
  Reg i = expr(ix)[0];
  loc_ = e.loc;
  if (b_.is_constant(i)) {
    double x = b_.constant_value(i), f = std::floor(x);
    if (!(f >= 0 && f < static_cast<double>(ref.count))) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", x);
      throw LowerError{lang::start_loc(ix),
                       "array index " + std::string(buf) + " is out of bounds for '" +
                           base.symbol->name + "' (" + std::to_string(ref.count) +
                           (ref.count == 1 ? " element, 0 to " : " elements, 0 to ") +
                           std::to_string(ref.count - 1) + ")"};
    }
    ref.at = static_cast<std::size_t>(f);
    return ref;
  }
  if (width_of(base.type) == 0) {
    throw LowerError{lang::start_loc(ix), "an element of the string array '" + base.symbol->name +
                                              "' needs an index known at compile time"};
  }
  ref.constant = false;
  tape::IndexCheck check;
  check.length = static_cast<std::uint32_t>(ref.count);
  check.where = "'" + base.symbol->name + "' at " + where(lang::start_loc(ix));
  ref.site = b_.index_check(check);
  ref.raw = i;
  ref.index = op(Op::kCheckIndex, i, i, tape::kNoReg, ref.site);
  return ref;
}

Reg Lowerer::pick(const Value& base, Reg index, std::size_t w, std::size_t c, std::size_t lo,
                  std::size_t hi) {
  if (hi - lo == 1) return base.r[lo * w + c];
  std::size_t mid = lo + (hi - lo) / 2;
  Reg left = pick(base, index, w, c, lo, mid);
  Reg right = pick(base, index, w, c, mid, hi);
  if (left == right) return left;  // element() keeps the check alive
  // index < mid exactly when floor(index) < mid. Under ranges a decided
  // test drops the half no candidate lies in; an undecided one takes the
  // hull of both, so the result is the hull of the candidates, clamped to
  // the array (an index below 0 or past the end stops a point evaluation at
  // its kCheckIndex).
  return op(Op::kSelect, op(Op::kLt, index, k(static_cast<double>(mid))), left, right);
}

Value Lowerer::element(const ElementRef& ref) {
  Value base = read(ref.array, loc_);
  const std::size_t w = width_of(ref.array->type);
  Value v;
  if (ref.constant) {
    if (w == 0) return Value{{}, base.texts[ref.at], {}};
    v.r.assign(base.r.begin() + static_cast<std::ptrdiff_t>(ref.at * w),
               base.r.begin() + static_cast<std::ptrdiff_t>((ref.at + 1) * w));
    return v;
  }
  for (std::size_t c = 0; c < w; ++c) {
    Reg r = pick(base, ref.index, w, c, 0, ref.count);
    // One element (or equal ones) needs no comparison of the index; the
    // value then passes through the check, which still stops a point
    // evaluation at an index out of bounds.
    if (std::find(base.r.begin(), base.r.end(), r) != base.r.end()) {
      r = op(Op::kCheckIndex, ref.raw, r, tape::kNoReg, ref.site);
    }
    v.r.push_back(r);
  }
  return v;
}

void Lowerer::set_element(const ElementRef& ref, const Value& v) {
  Value base = read(ref.array, loc_);
  const std::size_t w = width_of(ref.array->type);
  if (ref.constant) {
    if (w == 0) {
      base.texts[ref.at] = v.text;
    } else {
      for (std::size_t c = 0; c < w; ++c) base.r[ref.at * w + c] = v[c];
    }
    write(ref.array, std::move(base));
    return;
  }
  // Every element the index may name becomes the new value where the index
  // names it: exact in a point domain, the hull of old and new under ranges.
  // The first and last elements take the indices below and past the array,
  // as reads do (those stop a point evaluation).
  for (std::size_t i = 0; i < ref.count; ++i) {
    Reg in = k(1.0);
    if (i > 0) in = op(Op::kLe, k(static_cast<double>(i)), ref.index);
    if (i + 1 < ref.count) {
      Reg below = op(Op::kLt, ref.index, k(static_cast<double>(i + 1)));
      in = i > 0 ? op(Op::kAnd, in, below) : below;
    }
    for (std::size_t c = 0; c < w; ++c) {
      Reg& r = base.r[i * w + c];
      // A one-element array needs no test: the value passes the check.
      r = b_.is_constant(in) ? op(Op::kCheckIndex, ref.raw, v[c], tape::kNoReg, ref.site)
                             : op(Op::kSelect, in, v[c], r);
    }
  }
  write(ref.array, std::move(base));
}

Value Lowerer::array_value(const Expr& e, Type element_type) {
  if (e.kind != ExprKind::kArrayInit) return expr(e);
  Value v;
  for (const auto& el : e.operands) {
    Value x = expr(*el);
    if (element_type == Type::kString) {
      v.texts.push_back(x.text);
      continue;
    }
    for (std::size_t c = 0; c < width_of(element_type); ++c) v.r.push_back(x[c]);
  }
  return v;
}

// ---- expressions ----

void Lowerer::assign(const Expr& target, Value v) {
  if (target.kind == ExprKind::kIndex) {
    set_element(element_ref(target), v);
    return;
  }
  if (target.kind != ExprKind::kVariable || !target.symbol) {
    throw LowerError{target.loc, "assignment to something that is not a variable"};
  }
  if (target.symbol->array_size >= 0) {
    std::size_t have = elements_of(v, target.type);
    std::size_t want = elements_of(read(target.symbol, target.loc), target.type);
    if (have != want) {
      throw LowerError{target.loc, "cannot assign an array of " + std::to_string(have) +
                                       " elements to '" + target.symbol->name + "' (" +
                                       std::to_string(want) + " elements)"};
    }
  }
  write(target.symbol, std::move(v));
}

Value Lowerer::expr(const Expr& e) {
  loc_ = e.loc;
  switch (e.kind) {
    case ExprKind::kNumber:
      return scalar(k(e.number));
    case ExprKind::kString:
      return Value{{}, e.text, {}};
    case ExprKind::kVariable:
      return variable(e);
    case ExprKind::kUnary:
      return unary(e);
    case ExprKind::kIncDec:
      return incdec(e);
    case ExprKind::kBinary:
      return binary(e);
    case ExprKind::kTernary:
      return ternary(e);
    case ExprKind::kAssign:
      return assignment(e);
    case ExprKind::kCall:
      return e.function ? call_user(e) : call(e);
    case ExprKind::kConstruct:
      return construct(e);
    case ExprKind::kConvert:
      return convert(e);
    case ExprKind::kIndex:
      return element(element_ref(e));
    case ExprKind::kArrayInit:
      return array_value(e, e.type);
    default:
      break;
  }
  throw LowerError{e.loc, "expression kind not supported by the lowering"};
}

Value Lowerer::variable(const Expr& e) {
  const Symbol* s = e.symbol;
  if (s->kind == SymbolKind::kConstant) return scalar(k(s->constant));
  return read(s, e.loc);
}

Value Lowerer::unary(const Expr& e) {
  Value a = expr(*e.operands[0]);
  if (e.unary_op == lang::UnaryOp::kNot) return scalar(op(Op::kNot, a[0]));
  return map1(Op::kNeg, a);
}

Value Lowerer::incdec(const Expr& e) {
  const Expr& t = *e.operands[0];
  if (t.kind == ExprKind::kIndex) {
    // The index is evaluated once (a[i++]++ moves i by one).
    ElementRef ref = element_ref(t);
    Value old = element(ref);
    bool inc = e.unary_op == lang::UnaryOp::kPreInc || e.unary_op == lang::UnaryOp::kPostInc;
    Value nv = scalar(op(inc ? Op::kAdd : Op::kSub, old[0], k(1.0)));
    set_element(ref, nv);
    bool pre = e.unary_op == lang::UnaryOp::kPreInc || e.unary_op == lang::UnaryOp::kPreDec;
    return pre ? nv : old;
  }
  Value old = expr(t);
  bool inc = e.unary_op == lang::UnaryOp::kPreInc || e.unary_op == lang::UnaryOp::kPostInc;
  Value nv = scalar(op(inc ? Op::kAdd : Op::kSub, old[0], k(1.0)));
  assign(t, nv);
  bool pre = e.unary_op == lang::UnaryOp::kPreInc || e.unary_op == lang::UnaryOp::kPreDec;
  return pre ? nv : old;
}

Value Lowerer::binary(const Expr& e) {
  Value a = expr(*e.operands[0]);
  Value c = expr(*e.operands[1]);
  switch (e.binary_op) {
    case BinaryOp::kAdd:
      return map2(Op::kAdd, a, c);
    case BinaryOp::kSub:
      return map2(Op::kSub, a, c);
    case BinaryOp::kMul:
      return map2(Op::kMul, a, c);
    case BinaryOp::kDiv:
      return map2(Op::kDiv, a, c);
    case BinaryOp::kMod:
      return map2(Op::kMod, a, c);
    case BinaryOp::kDot:
      return scalar(dot(a, c));
    case BinaryOp::kCross:
      return cross(a, c);
    case BinaryOp::kEq:
    case BinaryOp::kNe: {
      // Strings are constants (literals and uniform parameters, folded):
      // their comparison is one too (`if (mapname != "")`).
      if (e.operands[0]->type == Type::kString || e.operands[1]->type == Type::kString) {
        bool same = a.text == c.text;
        return scalar(k(e.binary_op == BinaryOp::kEq ? same : !same));
      }
      // Triples are equal when every component is.
      Reg all = op(Op::kEq, a[0], c[0]);
      for (std::size_t i = 1; i < std::max(a.r.size(), c.r.size()); ++i)
        all = op(Op::kAnd, all, op(Op::kEq, a[i], c[i]));
      return scalar(e.binary_op == BinaryOp::kEq ? all : op(Op::kNot, all));
    }
    // The tape has < and <= only: a > b is b < a.
    case BinaryOp::kLt:
      return scalar(op(Op::kLt, a[0], c[0]));
    case BinaryOp::kLe:
      return scalar(op(Op::kLe, a[0], c[0]));
    case BinaryOp::kGt:
      return scalar(op(Op::kLt, c[0], a[0]));
    case BinaryOp::kGe:
      return scalar(op(Op::kLe, c[0], a[0]));
    case BinaryOp::kAnd:
      return scalar(op(Op::kAnd, a[0], c[0]));
    case BinaryOp::kOr:
      return scalar(op(Op::kOr, a[0], c[0]));
  }
  throw LowerError{e.loc, "expression kind not supported by the lowering"};
}

/// Both branches run under a branch on the condition, each writing the
/// result into a temporary that the merge then holds.
Value Lowerer::ternary(const Expr& e) {
  Reg cond = expr(*e.operands[0])[0];
  Symbol* tmp = flag("?:");
  write(tmp, zero_of(e.type));
  branch(
      cond, [&] { write(tmp, expr(*e.operands[1])); }, [&] { write(tmp, expr(*e.operands[2])); });
  Value v = read(tmp, e.loc);
  env_.erase(tmp);
  return v;
}

/// The opcode of a compound assignment: x -= y is x = x - y, and so on.
Op compound_opcode(lang::AssignOp assign_op) {
  switch (lang::compound_op(assign_op)) {
    case BinaryOp::kSub:
      return Op::kSub;
    case BinaryOp::kMul:
      return Op::kMul;
    case BinaryOp::kDiv:
      return Op::kDiv;
    default:
      return Op::kAdd;
  }
}

Value Lowerer::assignment(const Expr& e) {
  const Expr& t = *e.operands[0];
  if (t.kind == ExprKind::kIndex) {
    // a[i] = x and a[i] op= x: the index is evaluated once.
    ElementRef ref = element_ref(t);
    Value v = expr(*e.operands[1]);
    if (e.assign_op != lang::AssignOp::kAssign) {
      v = map2(compound_opcode(e.assign_op), element(ref), v);
    }
    set_element(ref, v);
    return v;
  }
  Value v = expr(*e.operands[1]);
  if (e.assign_op != lang::AssignOp::kAssign) {
    Value old = expr(t);
    v = map2(compound_opcode(e.assign_op), old, v);
  }
  assign(t, v);
  return v;
}

/// point "space" (x, y, z) and friends: the components, then the transform
/// from the named space to current.
Value Lowerer::construct(const Expr& e) {
  Value v;
  if (e.operands.size() == 1) {
    // point "space" (f) broadcasts a float; point "space" (Q) takes a triple.
    Value a = expr(*e.operands[0]);
    v = a.r.size() == 3 ? a : broadcast(a[0]);
  } else {
    for (const auto& o : e.operands) v.r.push_back(expr(*o)[0]);
  }
  if (!e.space.empty() && e.target != Type::kColor) v = transform(e.space, "current", v, e.target);
  // color "hsv" (h, s, v) and color "hsl" (h, s, l): converted to rgb.
  if (e.target == Type::kColor && e.space == "hsv") return hsv_to_rgb(v);
  if (e.target == Type::kColor && e.space == "hsl") return hsl_to_rgb(v);
  if (e.target == Type::kColor && !e.space.empty() && e.space != "rgb") {
    throw LowerError{e.loc,
                     "colour space '" + e.space + "' is not supported yet (only rgb, hsv and hsl)"};
  }
  return v;
}

Value Lowerer::convert(const Expr& e) {
  Value a = expr(*e.operands[0]);
  if (lang::is_triple(e.target) && a.r.size() == 1) return broadcast(a[0]);
  return a;
}

/// A user function, inlined: arguments by value, bound to the parameters;
/// output parameters write back to the argument variables.
Value Lowerer::call_user(const Expr& e) {
  const lang::FunctionDecl& f = *e.function;
  std::vector<Value> args;
  // An output argument a[i] is read and written back at one index.
  std::vector<std::optional<ElementRef>> refs(e.operands.size());
  for (std::size_t i = 0; i < e.operands.size(); ++i) {
    const Expr& a = *e.operands[i];
    if (i < f.params.size() && f.params[i].is_output && a.kind == ExprKind::kIndex) {
      refs[i] = element_ref(a);
      args.push_back(element(*refs[i]));
    } else {
      args.push_back(expr(a));
    }
  }
  for (std::size_t i = 0; i < f.params.size() && i < args.size(); ++i) {
    const lang::ParamDecl& p = f.params[i];
    if (p.array_length > 0 && elements_of(args[i], p.type) != std::size_t(p.array_length)) {
      throw LowerError{e.operands[i]->loc, "argument " + std::to_string(i + 1) + " of '" + f.name +
                                               "' has " +
                                               std::to_string(elements_of(args[i], p.type)) +
                                               " elements; the parameter '" + p.name + "' has " +
                                               std::to_string(p.array_length)};
    }
    write(p.symbol, args[i]);
  }
  Symbol* returned = flag("return");
  Symbol* result = f.return_type == Type::kVoid ? nullptr : flag("result");
  write(returned, scalar(k(0.0)));
  if (result) write(result, zero_of(f.return_type));
  fns_.push_back({returned, result});
  std::vector<const Symbol*> outer_exits = exits_;
  exits_ = {returned};
  std::vector<LoopFrame> outer_loops = loops_;
  loops_.clear();
  stmt(*f.body);
  loops_ = outer_loops;
  exits_ = outer_exits;
  fns_.pop_back();
  for (std::size_t i = 0; i < f.params.size() && i < e.operands.size(); ++i) {
    if (f.params[i].is_output && refs[i]) {
      set_element(*refs[i], read(f.params[i].symbol, e.loc));
    } else if (f.params[i].is_output && e.operands[i]->kind == ExprKind::kVariable) {
      assign(*e.operands[i], read(f.params[i].symbol, e.loc));
    }
  }
  Value r = result ? read(result, e.loc) : Value{};
  env_.erase(returned);
  if (result) env_.erase(result);
  // The function's locals and parameters leave scope.
  for (auto it = env_.begin(); it != env_.end();) {
    const Symbol* s = it->first;
    bool local =
        (s->kind == SymbolKind::kFuncParam || s->kind == SymbolKind::kLocal) && s->function == &f;
    it = local ? env_.erase(it) : std::next(it);
  }
  return r;
}

}  // namespace detail

std::optional<CompiledShader> compile_shader(std::string_view file_name, std::string_view source,
                                             const lang::VirtualFiles& includes,
                                             lang::Diagnostics& diags,
                                             const CompileOptions& options) {
  std::optional<lang::CheckedProgram> prog =
      lang::compile_frontend(file_name, source, includes, diags);
  if (!prog) return std::nullopt;
  detail::Lowerer low(*prog, options);
  try {
    low.run();
  } catch (const detail::LowerError& err) {
    diags.error(prog->sources, err.loc, err.message);
    return std::nullopt;
  }
  CompiledShader out;
  out.kind = prog->info.kind;
  out.name = prog->info.name;
  tape::Builder& b = low.builder();
  out.full = b.finish();
  out.bound = b.finish({"P"});
  out.hit = b.finish({"P", "N"});
  out.shade = b.finish({"Ci", "Oi"});
  out.uses_derivatives = low.uses_derivatives();
  return out;
}

}  // namespace relief::shading
