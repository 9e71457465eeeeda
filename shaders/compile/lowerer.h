// The lowering's private header, shared by the files that lower the checked
// AST to a tape: compile.cpp (the driver, statements and expressions),
// lower_builtins.cpp (built-in calls), lower_noise.cpp (the noise family) and
// lower_lighting.cpp (light loops and the lighting built-ins). Not part of the
// compiler's API (that is compile.h).
//
// The emission order is part of the output: the builder numbers registers,
// constants and inputs as they are first asked for, so moving a call to op(),
// k() or input() changes the tape even where the result is the same value.
#pragma once

#include <algorithm>
#include <deque>
#include <map>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "shaders/compile/compile.h"
#include "shaders/lang/ast.h"
#include "shaders/lang/frontend.h"
#include "shaders/lang/globals.h"

namespace relief::shading::detail {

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

/// A lowered value: one register (float, bool) or three (triples); strings
/// carry their text. A whole array is its elements' registers one after
/// another (element i of a triple array at r[3i .. 3i+2]); a string array
/// is `texts`.
struct Value {
  std::vector<Reg> r;
  std::string text;
  std::vector<std::string> texts;
  Reg operator[](std::size_t i) const { return r.size() == 1 ? r[0] : r[i]; }
};

/// A lowering error at a source position; compile_shader reports it.
struct LowerError {
  lang::SourceLoc loc;
  std::string message;
};

/// Lowers one checked program into a tape::Builder: user functions inlined,
/// parameters folded, triples scalarized, and break/continue/return turned
/// into flags so that every region is structured.
class Lowerer {
 public:
  Lowerer(const lang::CheckedProgram& prog, const CompileOptions& opt) : prog_(prog), opt_(opt) {}

  void run();
  tape::Builder& builder() { return b_; }
  bool uses_derivatives() const { return derivs_; }

  /// Lowers a built-in call whose operands are already lowered (`a`).
  using BuiltinLowering = Value (Lowerer::*)(const Expr& e, const std::vector<Value>& a);

 private:
  /// Variables in a fixed order: the program's symbols by id, then the
  /// lowering's own (flags, globals) in the order they were made. branch()
  /// and loop() walk the environment to emit phis and loop carries; an order
  /// by address (an unordered_map over pointers) made the tape depend on the
  /// heap, so two workers could compile one shader into two tapes.
  struct BySymbolId {
    bool operator()(const Symbol* a, const Symbol* b) const { return a->id < b->id; }
  };
  using Env = std::map<const Symbol*, Value, BySymbolId>;
  /// Ids of the lowering's own symbols start here, past any program's.
  static constexpr std::uint32_t kFirstSyntheticId = 1u << 31;
  Symbol* new_synthetic() {
    synthetic_.emplace_back();
    Symbol* s = &synthetic_.back();
    s->id = kFirstSyntheticId + static_cast<std::uint32_t>(synthetic_.size() - 1);
    return s;
  }

  // ---- emission helpers ----
  Reg k(double v) { return b_.constant(v); }
  Reg op(Op o, Reg a, Reg x = tape::kNoReg, Reg y = tape::kNoReg, std::uint32_t imm = 0) {
    if (++emitted_ > opt_.max_instructions) {
      throw LowerError{loc_, "shader too large after inlining (more than " +
                                 std::to_string(opt_.max_instructions) + " instructions)"};
    }
    return b_.emit(o, a, x, y, imm);
  }
  Value scalar(Reg r) { return Value{{r}, {}, {}}; }
  Value triple(Reg x, Reg y, Reg z) { return Value{{x, y, z}, {}, {}}; }
  /// Zero of a float (1 register) or a triple (3).
  Value zero_of(Type t) {
    Value zero;
    int n = lang::is_triple(t) ? 3 : 1;
    for (int i = 0; i < n; ++i) zero.r.push_back(k(0.0));
    return zero;
  }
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
    Symbol* s = new_synthetic();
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
  /// if (cond) then_fn() else else_fn(), merging every variable the two
  /// sides leave different; a constant condition lowers one side only.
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
      // Strings are known at compile time only: the tape has no registers
      // for them, so one cannot take a value decided at run time.
      if (vt.text != ve.text || vt.texts != ve.texts) throw varying_string(s);
      for (std::size_t i = 0; i < v0.r.size(); ++i) {
        pairs.emplace_back(vt[i], ve[i]);
        where.emplace_back(s, i);
      }
    }
    std::vector<Reg> merged = b_.end_if(pairs);
    env_ = before;
    for (std::size_t i = 0; i < merged.size(); ++i)
      env_[where[i].first].r[where[i].second] = merged[i];
    // A string both sides set alike keeps its new value.
    for (auto& [s, v] : env_) {
      v.text = env_t.at(s).text;
      v.texts = env_t.at(s).texts;
    }
  }
  /// The error for a string variable given a value under a condition, or in
  /// a loop, decided at run time.
  LowerError varying_string(const Symbol* s) const {
    return LowerError{loc_, "the string '" + s->name +
                                "' is given a value under a condition (or in a loop) decided at "
                                "run time: strings are known at compile time only"};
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
    for (const auto& [s, v] : at_top)
      if (env_.at(s).text != v.text || env_.at(s).texts != v.texts) throw varying_string(s);
    std::vector<Reg> next;
    for (const auto& [s, i] : where) next.push_back(env_.at(s).r[i]);
    b_.end_loop(next);
    env_ = at_top;  // the loop variables hold the exit state
    for (auto it = env_.begin(); it != env_.end();) {
      it = before.count(it->first) ? std::next(it) : env_.erase(it);
    }
  }

  // ---- arrays (compile.cpp) ----
  /// Registers per element: 3 for a triple, 1 for a float, 0 for a string.
  static std::size_t width_of(Type t) {
    return lang::is_triple(t) ? 3 : (t == Type::kString ? 0 : 1);
  }
  static std::size_t elements_of(const Value& v, Type t) {
    std::size_t w = width_of(t);
    return w ? v.r.size() / w : v.texts.size();
  }
  /// An element a[i]: its array, and the index (a compile-time position, or
  /// a checked index register).
  struct ElementRef {
    const Symbol* array = nullptr;
    bool constant = true;
    std::size_t at = 0;      ///< the element, when constant
    Reg index = 0;           ///< the checked index, when not
    Reg raw = 0;             ///< the index as computed
    std::uint32_t site = 0;  ///< its slot in Tape::index_checks
    std::size_t count = 0;
  };
  ElementRef element_ref(const Expr& e);
  Value element(const ElementRef& ref);
  void set_element(const ElementRef& ref, const Value& v);
  /// The element of `base` (of `w` registers each) picked by `index`,
  /// component c, among [lo, hi): a tree of selects.
  Reg pick(const Value& base, Reg index, std::size_t w, std::size_t c, std::size_t lo,
           std::size_t hi);
  /// A whole array: `{...}` or an array variable.
  Value array_value(const Expr& e, Type element_type);
  Value arraylength(const Expr& e, const std::vector<Value>& a);
  std::string where(lang::SourceLoc loc) const {
    return prog_.sources.name(loc.file) + ":" + std::to_string(loc.line) + ":" +
           std::to_string(loc.column);
  }

  // ---- the shader (compile.cpp) ----
  void bind_program_globals();
  Value parameter_value(const lang::ParamInfo& p);
  void bind_parameters();
  void set_outputs(const lang::ShaderDecl& sh);

  // ---- statements (compile.cpp) ----
  bool may_exit(const Stmt& s, bool in_loop) const;
  void stmts(const std::vector<lang::StmtPtr>& list, std::size_t from);
  void stmt(const Stmt& s);
  void declaration(const Stmt& s);
  void if_stmt(const Stmt& s);
  void loop_stmt(const Stmt& s);
  void unrolled_loop(const Stmt& s, Symbol* broken, Symbol* continued,
                     const std::vector<const Symbol*>& stop);
  void loop_iteration(const Stmt& s, Symbol* broken, Symbol* continued);
  bool condition_known(const Stmt& s, const std::vector<const Symbol*>& stop);
  void return_stmt(const Stmt& s);

  // ---- expressions (compile.cpp) ----
  Value expr(const Expr& e);
  Value variable(const Expr& e);
  Value unary(const Expr& e);
  Value incdec(const Expr& e);
  Value binary(const Expr& e);
  Value ternary(const Expr& e);
  Value assignment(const Expr& e);
  Value construct(const Expr& e);
  Value convert(const Expr& e);
  Value call_user(const Expr& e);
  void assign(const Expr& target, Value v);

  // ---- built-in calls (lower_builtins.cpp) ----
  Value call(const Expr& e);
  /// The function for a built-in that is not one opcode, or nullptr.
  static BuiltinLowering special_lowering(BuiltinId id);
  std::vector<Value> lower_args(const Expr& e);
  Value one_to_one(Op o, const std::vector<Value>& a);
  Value log_call(const Expr& e, const std::vector<Value>& a);
  Value atan_call(const Expr& e, const std::vector<Value>& a);
  Value min_max(const Expr& e, const std::vector<Value>& a);
  Value filterstep(const Expr& e, const std::vector<Value>& a);
  Value spline(const Expr& e, const std::vector<Value>& a);
  Value catmull_rom(const std::vector<Value>& knots, std::size_t segment, Reg x);
  Value cubic_segment(const std::vector<Value>& knots, std::size_t first, const double (&m)[4][4],
                      double scale, Reg x);
  Value component(const Expr& e, const std::vector<Value>& a);
  Value set_component(const Expr& e, const std::vector<Value>& a);
  Value dot_call(const Expr& e, const std::vector<Value>& a);
  Value cross_call(const Expr& e, const std::vector<Value>& a);
  Value length_call(const Expr& e, const std::vector<Value>& a);
  Value normalize_call(const Expr& e, const std::vector<Value>& a);
  Value distance(const Expr& e, const std::vector<Value>& a);
  Value faceforward(const Expr& e, const std::vector<Value>& a);
  Value reflect(const Expr& e, const std::vector<Value>& a);
  Value refract(const Expr& e, const std::vector<Value>& a);
  Value ptlined(const Expr& e, const std::vector<Value>& a);
  Value rotate(const Expr& e, const std::vector<Value>& a);
  Value hue_sectors(Reg i, Reg hi, Reg lo, Reg rising, Reg falling);
  Value hsv_to_rgb(const Value& c);
  Value hsl_to_rgb(const Value& c);
  Value rgb_to_hsv(const Value& c, bool hsl);
  Value transform_call(const Expr& e, const std::vector<Value>& a);
  Value du_dv(const Expr& e, const std::vector<Value>& a);
  Value deriv(const Expr& e, const std::vector<Value>& a);
  // ---- symbolic derivatives (lower_derivative.cpp) ----
  struct DerivativeRules;
  Reg derivative(Reg x, int axis);
  Reg derivative(Reg x, int axis, std::unordered_map<Reg, Reg>& memo, int depth);
  Value calculatenormal(const Expr& e, const std::vector<Value>& a);
  Value area(const Expr& e, const std::vector<Value>& a);

  // ---- textures (lower_texture.cpp) ----
  Value texture_call(const Expr& e, const std::vector<Value>& a);
  Value textureinfo(const Expr& e, const std::vector<Value>& a);
  Value attribute(const Expr& e, const std::vector<Value>& a);

  // ---- noise (lower_noise.cpp) ----
  Value noise_call(const Expr& e, const std::vector<Value>& a);
  Value random_call(const Expr& e, const std::vector<Value>& a);
  Value ctransform(const Expr& e, const std::vector<Value>& a);
  std::uint32_t noise_periods(const Expr& e, const std::vector<Value>& a, std::size_t from);
  Reg noise_at(BuiltinId id, const std::vector<Reg>& position, std::uint32_t periods);
  Reg noise4_at(BuiltinId id, const std::vector<Reg>& position, std::uint32_t periods,
                double period_w);

  // ---- lighting (lower_lighting.cpp) ----
  void light_inputs(int light, Value& L, Value& Cl);
  void illuminance(const Stmt& s);
  void illuminate_or_solar(const Stmt& s);
  Value lighting(const Expr& e, const std::vector<Value>& a);
  Reg light_weight(BuiltinId id, const Value& nl, const Value& n, const std::vector<Value>& a);

  Reg input(const std::string& base, int c) { return input1(component_name(base, c)); }
  Reg input1(const std::string& name) {
    auto it = inputs_.find(name);
    if (it != inputs_.end()) return it->second;
    Reg r = b_.input(name);
    inputs_[name] = r;
    return r;
  }
  /// Whether v is the shader's input `base` (a triple) unchanged.
  bool is_global_input(const Value& v, const std::string& base) const {
    if (v.r.size() != 3) return false;
    for (int c = 0; c < 3; ++c) {
      auto it = inputs_.find(component_name(base, c));
      if (it == inputs_.end() || it->second != v.r[c]) return false;
    }
    return true;
  }
  /// The input value of a global, by its name in the language.
  Value global_input(const lang::GlobalInfo& g) {
    std::string name(g.name);
    if (g.id == GlobalId::kTime) return scalar(k(opt_.time));
    if (g.id == GlobalId::kDu || g.id == GlobalId::kDv) return scalar(k(kFilterWidth));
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
      Symbol* sym = new_synthetic();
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
  int random_calls_ = 0;  ///< random() call sites lowered so far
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
  lang::SourceLoc loc_;
  std::size_t emitted_ = 0;
  bool derivs_ = false;
};

}  // namespace relief::shading::detail
