// Lowering of the checked AST to the tape (see compile.h).
#include "shaders/compile/compile.h"

#include <deque>
#include <functional>
#include <unordered_map>

#include "shaders/lang/ast.h"
#include "shaders/lang/frontend.h"
#include "shaders/lang/globals.h"

namespace relief::shading {

using lang::BinaryOp;
using lang::BuiltinId;
using lang::Expr;
using lang::ExprKind;
using lang::GlobalId;
using lang::Stmt;
using lang::StmtKind;
using lang::Symbol;
using lang::SymbolKind;
using lang::Type;
using tape::Op;
using tape::Reg;

std::string component_name(std::string_view base, int component) {
  static const char* kSuffix[] = {".x", ".y", ".z"};
  return std::string(base) + kSuffix[component];
}

namespace {

/// A lowered value: one register (float, bool) or three (triples); strings
/// carry their text.
struct Value {
  std::vector<Reg> r;
  std::string text;
  Reg operator[](std::size_t i) const { return r.size() == 1 ? r[0] : r[i]; }
};

struct LowerError {
  lang::SourceLoc loc;
  std::string message;
};

class Lowerer {
 public:
  Lowerer(const lang::CheckedProgram& prog, const CompileOptions& opt) : prog_(prog), opt_(opt) {}

  void run();
  tape::Builder& builder() { return b_; }
  bool uses_derivatives() const { return derivs_; }

 private:
  using Env = std::unordered_map<const Symbol*, Value>;

  // ---- emission helpers ----
  Reg k(double v) { return b_.constant(v); }
  Reg op(Op o, Reg a, Reg x = tape::kNoReg, Reg y = tape::kNoReg, std::uint32_t imm = 0) {
    if (++emitted_ > opt_.max_instructions) {
      throw LowerError{loc_, "shader too large after inlining (more than " +
                                 std::to_string(opt_.max_instructions) + " instructions)"};
    }
    return b_.emit(o, a, x, y, imm);
  }
  Value scalar(Reg r) { return Value{{r}, {}}; }
  Value triple(Reg x, Reg y, Reg z) { return Value{{x, y, z}, {}}; }
  Value map1(Op o, const Value& a) {
    Value v;
    for (Reg r : a.r) v.r.push_back(op(o, r));
    return v;
  }
  Value map2(Op o, const Value& a, const Value& c) {
    std::size_t n = std::max(a.r.size(), c.r.size());
    Value v;
    for (std::size_t i = 0; i < n; ++i) v.r.push_back(op(o, a[i], c[i]));
    return v;
  }
  Value map3(Op o, const Value& a, const Value& c, const Value& d) {
    std::size_t n = std::max({a.r.size(), c.r.size(), d.r.size()});
    Value v;
    for (std::size_t i = 0; i < n; ++i) v.r.push_back(op(o, a[i], c[i], d[i]));
    return v;
  }
  Reg dot(const Value& a, const Value& c) {
    return op(Op::kAdd, op(Op::kAdd, op(Op::kMul, a[0], c[0]), op(Op::kMul, a[1], c[1])),
              op(Op::kMul, a[2], c[2]));
  }
  Reg length_sq(const Value& a) {
    return op(Op::kAdd, op(Op::kAdd, op(Op::kSqr, a[0]), op(Op::kSqr, a[1])), op(Op::kSqr, a[2]));
  }
  Value cross(const Value& a, const Value& c) {
    return triple(op(Op::kSub, op(Op::kMul, a[1], c[2]), op(Op::kMul, a[2], c[1])),
                  op(Op::kSub, op(Op::kMul, a[2], c[0]), op(Op::kMul, a[0], c[2])),
                  op(Op::kSub, op(Op::kMul, a[0], c[1]), op(Op::kMul, a[1], c[0])));
  }
  Value scale(const Value& a, Reg s) {
    Value v;
    for (Reg r : a.r) v.r.push_back(op(Op::kMul, r, s));
    return v;
  }
  Value normalize(const Value& a) { return scale(a, op(Op::kInverseSqrt, length_sq(a))); }
  Value broadcast(Reg r) { return triple(r, r, r); }

  // ---- spaces ----
  Matrix4 to_space(const std::string& name) const {
    if (name.empty() || name == "current" || name == "world") return identity4();
    auto it = opt_.to_space.find(name);
    return it == opt_.to_space.end() ? identity4() : it->second;
  }
  /// p' = M p for a point (w = 1), vector (w = 0) or normal (inverse transpose).
  Value apply_matrix(const Matrix4& m, const Value& p, Type t) {
    Matrix4 a = m;
    if (t == Type::kNormal) {
      Matrix4 inv = inverse4(m);
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) a[i * 4 + j] = inv[j * 4 + i];
    }
    bool identity = a == identity4();
    if (identity) return p;
    Value out;
    for (int i = 0; i < 3; ++i) {
      Reg acc = op(Op::kMul, p[0], k(a[i * 4 + 0]));
      acc = op(Op::kAdd, acc, op(Op::kMul, p[1], k(a[i * 4 + 1])));
      acc = op(Op::kAdd, acc, op(Op::kMul, p[2], k(a[i * 4 + 2])));
      if (t == Type::kPoint) acc = op(Op::kAdd, acc, k(a[i * 4 + 3]));
      out.r.push_back(acc);
    }
    return out;
  }
  Value transform(const std::string& from, const std::string& to, const Value& p, Type t) {
    // from-space -> current -> to-space
    Value cur = apply_matrix(inverse4(to_space(from)), p, t);
    return apply_matrix(to_space(to), cur, t);
  }

  // ---- variables and control flow ----
  Value read(const Symbol* s, lang::SourceLoc loc) {
    auto it = env_.find(s);
    if (it == env_.end()) throw LowerError{loc, "'" + s->name + "' is used before it is set"};
    return it->second;
  }
  void write(const Symbol* s, Value v) { env_[s] = std::move(v); }
  Symbol* flag(const std::string& name) {
    synthetic_.emplace_back();
    Symbol* s = &synthetic_.back();
    s->name = name;
    s->type = Type::kFloat;
    return s;
  }
  /// The condition that no exit flag of the enclosing frames is set.
  Reg alive() {
    Reg a = k(1.0);
    for (const Symbol* f : exits_) a = op(Op::kAnd, a, op(Op::kNot, read(f, loc_)[0]));
    return a;
  }
  template <class Then, class Else>
  void branch(Reg cond, Then then_fn, Else else_fn) {
    if (b_.is_constant(cond)) {
      if (b_.constant_value(cond) != 0.0) {
        then_fn();
      } else {
        else_fn();
      }
      return;
    }
    Env before = env_;
    b_.begin_if(cond);
    then_fn();
    Env env_t = env_;
    env_ = before;
    b_.begin_else();
    else_fn();
    Env env_e = env_;
    std::vector<std::pair<Reg, Reg>> pairs;
    std::vector<std::pair<const Symbol*, std::size_t>> where;
    for (const auto& [s, v0] : before) {
      const Value& vt = env_t.at(s);
      const Value& ve = env_e.at(s);
      for (std::size_t i = 0; i < v0.r.size(); ++i) {
        pairs.emplace_back(vt[i], ve[i]);
        where.emplace_back(s, i);
      }
    }
    std::vector<Reg> merged = b_.end_if(pairs);
    env_ = before;
    for (std::size_t i = 0; i < merged.size(); ++i)
      env_[where[i].first].r[where[i].second] = merged[i];
  }
  /// `stop` holds flags that end the loop when set: its break flag, and the
  /// return flags of the enclosing function or shader.
  template <class Cond, class Body>
  void loop(Cond cond_fn, Body body_fn, const std::vector<const Symbol*>& stop) {
    std::vector<std::pair<const Symbol*, std::size_t>> where;
    std::vector<Reg> init;
    for (const auto& [s, v] : env_) {
      for (std::size_t i = 0; i < v.r.size(); ++i) {
        where.emplace_back(s, i);
        init.push_back(v.r[i]);
      }
    }
    std::vector<Reg> vars = b_.begin_loop(init);
    Env before = env_;
    for (std::size_t i = 0; i < vars.size(); ++i) env_[where[i].first].r[where[i].second] = vars[i];
    Reg c = cond_fn();
    for (const Symbol* f : stop) c = op(Op::kAnd, c, op(Op::kNot, read(f, loc_)[0]));
    b_.loop_condition(c);
    Env at_top = env_;
    body_fn();
    std::vector<Reg> next;
    for (const auto& [s, i] : where) next.push_back(env_.at(s).r[i]);
    b_.end_loop(next);
    env_ = at_top;  // the loop variables hold the exit state
    for (auto it = env_.begin(); it != env_.end();) {
      it = before.count(it->first) ? std::next(it) : env_.erase(it);
    }
  }

  bool may_exit(const Stmt& s, bool in_loop) const;
  void stmts(const std::vector<lang::StmtPtr>& list, std::size_t from);
  void stmt(const Stmt& s);
  Value expr(const Expr& e);
  Value call(const Expr& e);
  Value call_user(const Expr& e);
  Value noise_call(const Expr& e, BuiltinId id);
  Value lighting(BuiltinId id, const std::vector<Value>& a);
  void assign(const Expr& target, Value v);

  Reg input(const std::string& base, int c) { return input1(lang_components(base, c)); }
  static std::string lang_components(const std::string& base, int c) {
    return component_name(base, c);
  }
  Reg input1(const std::string& name) {
    auto it = inputs_.find(name);
    if (it != inputs_.end()) return it->second;
    Reg r = b_.input(name);
    inputs_[name] = r;
    return r;
  }
  /// The input value of a global, by its name in the language.
  Value global_input(const lang::GlobalInfo& g) {
    std::string name(g.name);
    if (!lang::is_triple(g.type)) return scalar(input1(name));
    if (g.id == GlobalId::kCi) return broadcast(k(0.0));
    if (prog_.info.kind == lang::ShaderKind::kLight &&
        (g.id == GlobalId::kCl || g.id == GlobalId::kL)) {
      return broadcast(k(0.0));  // set by illuminate/solar and the shader
    }
    return triple(input(name, 0), input(name, 1), input(name, 2));
  }
  /// The program's own symbol for a global, or nullptr when it names none.
  const Symbol* program_global(GlobalId id) const {
    for (const auto& sym : prog_.program->symbols)
      if (sym->kind == SymbolKind::kGlobal && sym->global == id) return sym.get();
    return nullptr;
  }
  const Symbol* global(GlobalId id) {
    auto it = global_syms_.find(id);
    if (it != global_syms_.end()) return it->second;
    for (const lang::GlobalInfo& g : lang::all_globals()) {
      if (g.id != id) continue;
      synthetic_.emplace_back();
      Symbol* sym = &synthetic_.back();
      sym->kind = SymbolKind::kGlobal;
      sym->name = std::string(g.name);
      sym->type = g.type;
      sym->global = id;
      global_syms_[id] = sym;
      write(sym, global_input(g));
      return sym;
    }
    throw LowerError{loc_, "unknown global"};
  }

  const lang::CheckedProgram& prog_;
  const CompileOptions& opt_;
  std::unordered_map<std::string, Reg> inputs_;
  std::unordered_map<GlobalId, const Symbol*> global_syms_;
  const Symbol* shader_returned_ = nullptr;
  tape::Builder b_;
  Env env_;
  std::deque<Symbol> synthetic_;
  std::vector<const Symbol*> exits_;  ///< active exit flags (break/continue/return)
  struct LoopFrame {
    const Symbol* broken;
    const Symbol* continued;
  };
  std::vector<LoopFrame> loops_;
  struct FnFrame {
    const Symbol* returned;
    const Symbol* result;
  };
  std::vector<FnFrame> fns_;
  std::unordered_map<const Symbol*, const Symbol*> globals_;  // global symbol -> itself
  lang::SourceLoc loc_;
  std::size_t emitted_ = 0;
  bool derivs_ = false;
  std::vector<const Symbol*> light_L_, light_Cl_;
  int light_index_ = -1;
};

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
      break;
    case StmtKind::kExpr:
      expr(*s.expr);
      break;
    case StmtKind::kDecl:
      for (const auto& d : s.declarators) {
        if (s.is_extern) continue;
        if (d.init) {
          write(d.symbol, expr(*d.init));
        } else {
          Value zero;
          int n = lang::is_triple(s.decl_type) ? 3 : 1;
          for (int i = 0; i < n; ++i) zero.r.push_back(k(0.0));
          write(d.symbol, zero);
        }
      }
      break;
    case StmtKind::kIf: {
      Reg c = expr(*s.expr)[0];
      branch(
          c, [&] { stmt(*s.then_stmt); },
          [&] {
            if (s.else_stmt) stmt(*s.else_stmt);
          });
      break;
    }
    case StmtKind::kWhile:
    case StmtKind::kFor: {
      if (s.kind == StmtKind::kFor && s.init) stmt(*s.init);
      Symbol* broken = flag("break");
      Symbol* continued = flag("continue");
      write(broken, scalar(k(0.0)));
      write(continued, scalar(k(0.0)));
      loops_.push_back({broken, continued});
      std::vector<const Symbol*> stop = exits_;
      stop.push_back(broken);
      loop([&] { return s.expr ? expr(*s.expr)[0] : k(1.0); },
           [&] {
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
           },
           stop);
      loops_.pop_back();
      env_.erase(broken);
      env_.erase(continued);
      break;
    }
    case StmtKind::kBreak:
      if (loops_.empty()) throw LowerError{s.loc, "break outside a loop"};
      write(loops_.back().broken, scalar(k(1.0)));
      break;
    case StmtKind::kContinue:
      if (loops_.empty()) throw LowerError{s.loc, "continue outside a loop"};
      write(loops_.back().continued, scalar(k(1.0)));
      break;
    case StmtKind::kReturn:
      if (!fns_.empty()) {
        if (s.expr && fns_.back().result) write(fns_.back().result, expr(*s.expr));
        write(fns_.back().returned, scalar(k(1.0)));
      } else {
        write(shader_returned_, scalar(k(1.0)));
      }
      break;
    case StmtKind::kIlluminance: {
      // Unrolled over the scene's lights: L (from P to the light) and Cl.
      for (int i = 0; i < opt_.lights; ++i) {
        Value L, Cl;
        for (int c = 0; c < 3; ++c) {
          L.r.push_back(input("L" + std::to_string(i), c));
          Cl.r.push_back(input("Cl" + std::to_string(i), c));
        }
        write(s.light_L, L);
        write(s.light_Cl, Cl);
        Reg cond = k(1.0);
        if (s.axis && s.angle) {
          Value axis = expr(*s.axis);
          Reg ang = expr(*s.angle)[0];
          Reg cosang = op(Op::kCos, ang);
          Reg d = dot(normalize(L), normalize(axis));
          cond = op(Op::kLe, cosang, d);
        }
        branch(
            cond, [&] { stmt(*s.body); }, [] {});
        env_.erase(s.light_L);
        env_.erase(s.light_Cl);
      }
      break;
    }
    case StmtKind::kIlluminate:
    case StmtKind::kSolar: {
      // L runs from the light to the surface point: Ps - from for illuminate,
      // the axis for solar.
      Value L;
      if (s.kind == StmtKind::kIlluminate) {
        L = map2(Op::kSub, read(global(GlobalId::kPs), s.loc), expr(*s.position));
      } else {
        L = s.axis ? expr(*s.axis) : triple(k(0.0), k(0.0), k(1.0));
      }
      if (const Symbol* ls = program_global(GlobalId::kL)) write(ls, L);
      if (s.body) stmt(*s.body);
      break;
    }
  }
}

// ---- expressions ----

void Lowerer::assign(const Expr& target, Value v) {
  if (target.kind != ExprKind::kVariable || !target.symbol) {
    throw LowerError{target.loc, "assignment to something that is not a variable"};
  }
  write(target.symbol, std::move(v));
}

Value Lowerer::expr(const Expr& e) {
  loc_ = e.loc;
  switch (e.kind) {
    case ExprKind::kNumber:
      return scalar(k(e.number));
    case ExprKind::kString:
      return Value{{}, e.text};
    case ExprKind::kVariable: {
      const Symbol* s = e.symbol;
      if (s->kind == SymbolKind::kConstant) return scalar(k(s->constant));
      return read(s, e.loc);
    }
    case ExprKind::kUnary: {
      Value a = expr(*e.operands[0]);
      if (e.unary_op == lang::UnaryOp::kNot) return scalar(op(Op::kNot, a[0]));
      return map1(Op::kNeg, a);
    }
    case ExprKind::kIncDec: {
      const Expr& t = *e.operands[0];
      Value old = expr(t);
      bool inc = e.unary_op == lang::UnaryOp::kPreInc || e.unary_op == lang::UnaryOp::kPostInc;
      Value nv = scalar(op(inc ? Op::kAdd : Op::kSub, old[0], k(1.0)));
      assign(t, nv);
      bool pre = e.unary_op == lang::UnaryOp::kPreInc || e.unary_op == lang::UnaryOp::kPreDec;
      return pre ? nv : old;
    }
    case ExprKind::kBinary: {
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
          Reg all = op(Op::kEq, a[0], c[0]);
          for (std::size_t i = 1; i < std::max(a.r.size(), c.r.size()); ++i)
            all = op(Op::kAnd, all, op(Op::kEq, a[i], c[i]));
          return scalar(e.binary_op == BinaryOp::kEq ? all : op(Op::kNot, all));
        }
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
      break;
    }
    case ExprKind::kTernary: {
      Reg cond = expr(*e.operands[0])[0];
      Symbol* tmp = flag("?:");
      int n = lang::is_triple(e.type) ? 3 : 1;
      Value zero;
      for (int i = 0; i < n; ++i) zero.r.push_back(k(0.0));
      write(tmp, zero);
      branch(
          cond, [&] { write(tmp, expr(*e.operands[1])); },
          [&] { write(tmp, expr(*e.operands[2])); });
      Value v = read(tmp, e.loc);
      env_.erase(tmp);
      return v;
    }
    case ExprKind::kAssign: {
      const Expr& t = *e.operands[0];
      Value v = expr(*e.operands[1]);
      if (e.assign_op != lang::AssignOp::kAssign) {
        Value old = expr(t);
        Op o = Op::kAdd;
        switch (lang::compound_op(e.assign_op)) {
          case BinaryOp::kSub:
            o = Op::kSub;
            break;
          case BinaryOp::kMul:
            o = Op::kMul;
            break;
          case BinaryOp::kDiv:
            o = Op::kDiv;
            break;
          default:
            break;
        }
        v = map2(o, old, v);
      }
      assign(t, v);
      return v;
    }
    case ExprKind::kCall:
      return e.function ? call_user(e) : call(e);
    case ExprKind::kConstruct: {
      Value v;
      if (e.operands.size() == 1) {
        v = broadcast(expr(*e.operands[0])[0]);
      } else {
        for (const auto& o : e.operands) v.r.push_back(expr(*o)[0]);
      }
      if (!e.space.empty() && e.target != Type::kColor)
        v = transform(e.space, "current", v, e.target);
      if (e.target == Type::kColor && !e.space.empty() && e.space != "rgb") {
        throw LowerError{e.loc, "colour space '" + e.space + "' is not supported yet (only rgb)"};
      }
      return v;
    }
    case ExprKind::kConvert: {
      Value a = expr(*e.operands[0]);
      if (lang::is_triple(e.target) && a.r.size() == 1) return broadcast(a[0]);
      return a;
    }
    default:
      break;
  }
  throw LowerError{e.loc, "expression kind not supported by the lowering"};
}

Value Lowerer::call_user(const Expr& e) {
  const lang::FunctionDecl& f = *e.function;
  // Arguments by value, then bound to the parameters; output parameters
  // write back to the argument variables.
  std::vector<Value> args;
  for (const auto& a : e.operands) args.push_back(expr(*a));
  for (std::size_t i = 0; i < f.params.size() && i < args.size(); ++i)
    write(f.params[i].symbol, args[i]);
  Symbol* returned = flag("return");
  Symbol* result = f.return_type == Type::kVoid ? nullptr : flag("result");
  write(returned, scalar(k(0.0)));
  if (result) {
    Value zero;
    int n = lang::is_triple(f.return_type) ? 3 : 1;
    for (int i = 0; i < n; ++i) zero.r.push_back(k(0.0));
    write(result, zero);
  }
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
    if (f.params[i].is_output && e.operands[i]->kind == ExprKind::kVariable) {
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

Value Lowerer::noise_call(const Expr& e, BuiltinId id) {
  std::vector<Value> a;
  for (const auto& o : e.operands) a.push_back(expr(*o));
  bool periodic = id == BuiltinId::kPnoise;
  std::size_t npos = periodic ? a.size() / 2 : a.size();
  // Position: the scalar coordinates of the (float | point | point, float) arguments.
  std::vector<Reg> p;
  for (std::size_t i = 0; i < npos; ++i)
    for (Reg r : a[i].r) p.push_back(r);
  if (p.size() > 3) throw LowerError{e.loc, "4-D noise is not supported yet"};
  std::uint32_t imm = 0;
  if (periodic) {
    std::vector<double> per;
    for (std::size_t i = npos; i < a.size(); ++i)
      for (Reg r : a[i].r) {
        if (!b_.is_constant(r)) throw LowerError{e.loc, "pnoise periods must be constants"};
        per.push_back(b_.constant_value(r));
      }
    imm = b_.immediate(per.empty() ? 1.0 : per[0]);
    for (std::size_t i = 1; i < per.size(); ++i) b_.immediate(per[i]);
  }
  auto one = [&](const std::vector<Reg>& q) {
    static const Op kOps[4][3] = {{Op::kNoise1, Op::kNoise2, Op::kNoise3},
                                  {Op::kSnoise1, Op::kSnoise2, Op::kSnoise3},
                                  {Op::kPnoise1, Op::kPnoise2, Op::kPnoise3},
                                  {Op::kCellnoise1, Op::kCellnoise2, Op::kCellnoise3}};
    int row = id == BuiltinId::kNoise ? 0 : id == BuiltinId::kSnoise ? 1 : periodic ? 2 : 3;
    std::size_t d = q.size();
    return op(kOps[row][d - 1], q[0], d > 1 ? q[1] : tape::kNoReg, d > 2 ? q[2] : tape::kNoReg,
              imm);
  };
  if (!lang::is_triple(e.type)) return scalar(one(p));
  // Triple-valued noise: three decorrelated channels from offset positions.
  static const double kOffset[3][3] = {{0, 0, 0}, {31.416, 47.853, 12.793}, {101.7, 73.1, 59.3}};
  Value v;
  for (int c = 0; c < 3; ++c) {
    std::vector<Reg> q = p;
    for (std::size_t j = 0; j < q.size(); ++j) q[j] = op(Op::kAdd, q[j], k(kOffset[c][j]));
    v.r.push_back(one(q));
  }
  return v;
}

Value Lowerer::lighting(BuiltinId id, const std::vector<Value>& a) {
  Value sum = broadcast(k(0.0));
  if (id == BuiltinId::kAmbient) {
    return triple(input("ambient", 0), input("ambient", 1), input("ambient", 2));
  }
  for (int i = 0; i < opt_.lights; ++i) {
    Value L, Cl;
    for (int c = 0; c < 3; ++c) {
      L.r.push_back(input("L" + std::to_string(i), c));
      Cl.r.push_back(input("Cl" + std::to_string(i), c));
    }
    Value nl = normalize(L);
    Value n = normalize(a[0]);
    Reg w;
    if (id == BuiltinId::kDiffuse) {
      w = op(Op::kMax, k(0.0), dot(nl, n));
    } else if (id == BuiltinId::kSpecular) {
      // Blinn: (N.H)^(1/roughness), H = normalize(L + V).
      Value h = normalize(map2(Op::kAdd, nl, normalize(a[1])));
      Reg nh = op(Op::kMax, k(0.0), dot(n, h));
      w = op(Op::kPow, nh, op(Op::kDiv, k(1.0), a[2][0]));
    } else {
      // Phong: (R.V)^size, R = reflect(-L, N).
      Value ml = map1(Op::kNeg, nl);
      Reg d = dot(ml, n);
      Value r = map2(Op::kSub, ml, scale(n, op(Op::kAdd, d, d)));
      Reg rv = op(Op::kMax, k(0.0), dot(r, normalize(a[1])));
      w = op(Op::kPow, rv, a[2][0]);
    }
    // Lights behind the surface do not contribute.
    Reg front = op(Op::kLt, k(0.0), dot(nl, n));
    w = op(Op::kSelect, front, w, k(0.0));
    sum = map2(Op::kAdd, sum, scale(Cl, w));
  }
  return sum;
}

Value Lowerer::call(const Expr& e) {
  const lang::Builtin& bi = lang::builtin(e.builtin);
  std::vector<Value> a;
  auto args = [&] {
    for (const auto& o : e.operands) a.push_back(expr(*o));
  };
  auto unary = [&](Op o) {
    args();
    return map1(o, a[0]);
  };
  switch (e.builtin) {
    case BuiltinId::kSqrt:
      return unary(Op::kSqrt);
    case BuiltinId::kInverseSqrt:
      return unary(Op::kInverseSqrt);
    case BuiltinId::kExp:
      return unary(Op::kExp);
    case BuiltinId::kSin:
      return unary(Op::kSin);
    case BuiltinId::kCos:
      return unary(Op::kCos);
    case BuiltinId::kTan:
      return unary(Op::kTan);
    case BuiltinId::kAsin:
      return unary(Op::kAsin);
    case BuiltinId::kAcos:
      return unary(Op::kAcos);
    case BuiltinId::kRadians:
      return unary(Op::kRadians);
    case BuiltinId::kDegrees:
      return unary(Op::kDegrees);
    case BuiltinId::kAbs:
      return unary(Op::kAbs);
    case BuiltinId::kSign:
      return unary(Op::kSign);
    case BuiltinId::kFloor:
      return unary(Op::kFloor);
    case BuiltinId::kCeil:
      return unary(Op::kCeil);
    case BuiltinId::kRound:
      return unary(Op::kRound);
    case BuiltinId::kLog:
      args();
      if (a.size() == 2) return scalar(op(Op::kDiv, op(Op::kLog, a[0][0]), op(Op::kLog, a[1][0])));
      return map1(Op::kLog, a[0]);
    case BuiltinId::kAtan:
      args();
      if (a.size() == 2) return scalar(op(Op::kAtan2, a[0][0], a[1][0]));
      return map1(Op::kAtan, a[0]);
    case BuiltinId::kPow:
      args();
      return map2(Op::kPow, a[0], a[1]);
    case BuiltinId::kMod:
      args();
      return map2(Op::kMod, a[0], a[1]);
    case BuiltinId::kStep:
      args();
      return map2(Op::kStep, a[0], a[1]);
    case BuiltinId::kMin:
    case BuiltinId::kMax: {
      args();
      Value r = a[0];
      for (std::size_t i = 1; i < a.size(); ++i)
        r = map2(e.builtin == BuiltinId::kMin ? Op::kMin : Op::kMax, r, a[i]);
      return r;
    }
    case BuiltinId::kSmoothstep:
      args();
      return map3(Op::kSmoothstep, a[0], a[1], a[2]);
    case BuiltinId::kClamp:
      args();
      return map3(Op::kClamp, a[0], a[1], a[2]);
    case BuiltinId::kMix:
      args();
      return map3(Op::kMix, a[0], a[1], a[2]);
    case BuiltinId::kFilterstep: {
      args();
      // Box-filtered step over the filter width (given, or from derivatives).
      Reg w;
      if (a.size() > 2) {
        w = a[2][0];
      } else {
        derivs_ = true;
        Reg du = read(global(GlobalId::kDu), e.loc)[0], dv = read(global(GlobalId::kDv), e.loc)[0];
        w = op(Op::kAdd, op(Op::kAbs, op(Op::kMul, op(Op::kDu, a[1][0]), du)),
               op(Op::kAbs, op(Op::kMul, op(Op::kDv, a[1][0]), dv)));
      }
      Reg t = op(Op::kAdd, op(Op::kDiv, op(Op::kSub, a[1][0], a[0][0]), w), k(0.5));
      return scalar(op(Op::kClamp, t, k(0.0), k(1.0)));
    }
    case BuiltinId::kSpline: {
      args();
      std::size_t first = a[0].r.empty() ? 1 : 0;  // a string basis comes first
      std::string basis = first ? a[0].text : "catmull-rom";
      Reg t = op(Op::kClamp, a[first][0], k(0.0), k(1.0));
      std::vector<Value> kn(a.begin() + first + 1, a.end());
      bool linear = basis == "linear";
      std::size_t nseg = linear ? kn.size() - 1 : (kn.size() >= 4 ? kn.size() - 3 : 1);
      if (!linear && kn.size() < 4) throw LowerError{e.loc, "catmull-rom spline needs 4 knots"};
      Reg ts = op(Op::kMul, t, k(double(nseg)));
      Value r;
      for (std::size_t sidx = 0; sidx < nseg; ++sidx) {
        Reg x = op(Op::kSub, ts, k(double(sidx)));  // local parameter in [0,1]
        Value seg;
        if (linear) {
          seg = map3(Op::kMix, kn[sidx], kn[sidx + 1], scalar(x));
        } else {
          // Catmull-Rom: 0.5 * (2p1 + (-p0+p2)x + (2p0-5p1+4p2-p3)x^2 + (-p0+3p1-3p2+p3)x^3)
          const Value &p0 = kn[sidx], &p1 = kn[sidx + 1], &p2 = kn[sidx + 2], &p3 = kn[sidx + 3];
          Reg x2 = op(Op::kSqr, x), x3 = op(Op::kMul, x2, x);
          for (std::size_t c = 0; c < p1.r.size(); ++c) {
            Reg c1 = op(Op::kSub, p2[c], p0[c]);
            Reg c2 =
                op(Op::kAdd, op(Op::kSub, op(Op::kMul, p0[c], k(2.0)), op(Op::kMul, p1[c], k(5.0))),
                   op(Op::kSub, op(Op::kMul, p2[c], k(4.0)), p3[c]));
            Reg c3 = op(Op::kAdd, op(Op::kSub, op(Op::kMul, p1[c], k(3.0)), p0[c]),
                        op(Op::kSub, p3[c], op(Op::kMul, p2[c], k(3.0))));
            Reg v = op(Op::kAdd, op(Op::kMul, p1[c], k(2.0)), op(Op::kMul, c1, x));
            v = op(Op::kAdd, v, op(Op::kAdd, op(Op::kMul, c2, x2), op(Op::kMul, c3, x3)));
            seg.r.push_back(op(Op::kMul, v, k(0.5)));
          }
        }
        if (sidx == 0) {
          r = seg;
        } else {
          Reg in = op(Op::kLe, k(double(sidx)), ts);
          Value sel;
          for (std::size_t c = 0; c < seg.r.size(); ++c)
            sel.r.push_back(op(Op::kSelect, in, seg[c], r[c]));
          r = sel;
        }
      }
      return r;
    }
    case BuiltinId::kXcomp:
      args();
      return scalar(a[0][0]);
    case BuiltinId::kYcomp:
      args();
      return scalar(a[0][1]);
    case BuiltinId::kZcomp:
      args();
      return scalar(a[0][2]);
    case BuiltinId::kComp: {
      args();
      Reg i = a[1][0];
      if (!b_.is_constant(i)) {
        return scalar(op(Op::kSelect, op(Op::kEq, i, k(0.0)), a[0][0],
                         op(Op::kSelect, op(Op::kEq, i, k(1.0)), a[0][1], a[0][2])));
      }
      int c = static_cast<int>(b_.constant_value(i));
      return scalar(a[0][std::clamp(c, 0, 2)]);
    }
    case BuiltinId::kSetxcomp:
    case BuiltinId::kSetycomp:
    case BuiltinId::kSetzcomp:
    case BuiltinId::kSetcomp: {
      args();
      Value v = a[0];
      v.r.resize(3, v.r.empty() ? k(0.0) : v.r[0]);
      if (e.builtin == BuiltinId::kSetcomp) {
        Reg i = a[1][0];
        if (!b_.is_constant(i)) throw LowerError{e.loc, "setcomp index must be a constant"};
        v.r[std::clamp(static_cast<int>(b_.constant_value(i)), 0, 2)] = a[2][0];
      } else {
        int c = e.builtin == BuiltinId::kSetxcomp ? 0 : e.builtin == BuiltinId::kSetycomp ? 1 : 2;
        v.r[c] = a[1][0];
      }
      assign(*e.operands[0], v);
      return Value{};
    }
    case BuiltinId::kDot:
      args();
      return scalar(dot(a[0], a[1]));
    case BuiltinId::kCross:
      args();
      return cross(a[0], a[1]);
    case BuiltinId::kLength:
      args();
      return scalar(op(Op::kSqrt, length_sq(a[0])));
    case BuiltinId::kNormalize:
      args();
      return normalize(a[0]);
    case BuiltinId::kDistance:
      args();
      return scalar(op(Op::kSqrt, length_sq(map2(Op::kSub, a[0], a[1]))));
    case BuiltinId::kFaceforward: {
      args();
      const Value& nref = a.size() > 2 ? a[2] : a[0];
      Reg front = op(Op::kLt, dot(a[1], nref), k(0.0));
      Value r;
      for (int c = 0; c < 3; ++c)
        r.r.push_back(op(Op::kSelect, front, a[0][c], op(Op::kNeg, a[0][c])));
      return r;
    }
    case BuiltinId::kReflect: {
      args();
      Reg d = dot(a[0], a[1]);
      return map2(Op::kSub, a[0], scale(a[1], op(Op::kAdd, d, d)));
    }
    case BuiltinId::kRefract: {
      args();
      // eta^2 (1 - (I.N)^2) past 1 is total internal reflection: 0.
      Reg in = dot(a[0], a[1]), eta = a[2][0];
      Reg kk = op(Op::kSub, k(1.0),
                  op(Op::kMul, op(Op::kSqr, eta), op(Op::kSub, k(1.0), op(Op::kSqr, in))));
      Reg ok = op(Op::kLe, k(0.0), kk);
      Reg f = op(Op::kAdd, op(Op::kMul, eta, in), op(Op::kSqrt, op(Op::kMax, kk, k(0.0))));
      Value r = map2(Op::kSub, scale(a[0], eta), scale(a[1], f));
      for (Reg& c : r.r) c = op(Op::kSelect, ok, c, k(0.0));
      return r;
    }
    case BuiltinId::kPtlined: {
      args();
      // Distance from point Q to the segment P0-P1.
      Value d = map2(Op::kSub, a[1], a[0]), w = map2(Op::kSub, a[2], a[0]);
      Reg t = op(Op::kClamp, op(Op::kDiv, dot(w, d), length_sq(d)), k(0.0), k(1.0));
      Value q = map2(Op::kSub, w, scale(d, t));
      return scalar(op(Op::kSqrt, length_sq(q)));
    }
    case BuiltinId::kTransform:
    case BuiltinId::kVtransform:
    case BuiltinId::kNtransform: {
      args();
      Type t = e.builtin == BuiltinId::kTransform    ? Type::kPoint
               : e.builtin == BuiltinId::kVtransform ? Type::kVector
                                                     : Type::kNormal;
      if (a.size() == 2) return transform("current", a[0].text, a[1], t);
      return transform(a[0].text, a[1].text, a[2], t);
    }
    case BuiltinId::kDu:
    case BuiltinId::kDv:
      args();
      derivs_ = true;
      return map1(e.builtin == BuiltinId::kDu ? Op::kDu : Op::kDv, a[0]);
    case BuiltinId::kDeriv: {
      args();
      derivs_ = true;
      // d num / d den along u and v, summed.
      Value r;
      for (std::size_t c = 0; c < a[0].r.size(); ++c) {
        Reg du = op(Op::kDiv, op(Op::kDu, a[0][c]), op(Op::kDu, a[1][0]));
        Reg dv = op(Op::kDiv, op(Op::kDv, a[0][c]), op(Op::kDv, a[1][0]));
        r.r.push_back(op(Op::kAdd, du, dv));
      }
      return r;
    }
    case BuiltinId::kCalculatenormal: {
      args();
      derivs_ = true;
      return cross(map1(Op::kDu, a[0]), map1(Op::kDv, a[0]));
    }
    case BuiltinId::kArea: {
      args();
      derivs_ = true;
      Reg du = read(global(GlobalId::kDu), e.loc)[0], dv = read(global(GlobalId::kDv), e.loc)[0];
      Value c = cross(scale(map1(Op::kDu, a[0]), du), scale(map1(Op::kDv, a[0]), dv));
      return scalar(op(Op::kSqrt, length_sq(c)));
    }
    case BuiltinId::kNoise:
    case BuiltinId::kSnoise:
    case BuiltinId::kPnoise:
    case BuiltinId::kCellnoise:
      return noise_call(e, e.builtin);
    case BuiltinId::kAmbient:
    case BuiltinId::kDiffuse:
    case BuiltinId::kSpecular:
    case BuiltinId::kPhong:
      args();
      return lighting(e.builtin, a);
    default:
      break;
  }
  throw LowerError{e.loc,
                   "built-in '" + std::string(bi.name) + "' is not supported by the lowering"};
}

void Lowerer::run() {
  const lang::ShaderDecl& sh = prog_.shader();
  // Globals the program names: bound to inputs.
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
  // Parameters: the scene's values, else the folded defaults, else the
  // default expression (which may read globals).
  for (const lang::ParamInfo& p : prog_.info.params) {
    auto it = opt_.params.find(p.name);
    Value v;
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
    write(p.symbol, v);
  }
  Symbol* ret = flag("return");
  shader_returned_ = ret;
  write(ret, scalar(k(0.0)));
  exits_ = {ret};
  stmt(*sh.body);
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

}  // namespace

std::optional<CompiledShader> compile_shader(std::string_view file_name, std::string_view source,
                                             const lang::VirtualFiles& includes,
                                             lang::Diagnostics& diags,
                                             const CompileOptions& options) {
  std::optional<lang::CheckedProgram> prog =
      lang::compile_frontend(file_name, source, includes, diags);
  if (!prog) return std::nullopt;
  Lowerer low(*prog, options);
  try {
    low.run();
  } catch (const LowerError& err) {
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
