// Tape building (folding, CSE, structured regions), dead-code elimination
// and flattening.
#include "shaders/tape/tape.h"

#include <algorithm>
#include <cstring>
#include <functional>
#include <set>
#include <sstream>

#include "shaders/tape/compute.h"

namespace relief::tape {

int arity(Op op) {
  static constexpr int kArity[] = {
#define RELIEF_OP_ARITY(name, n) n,
      RELIEF_OPCODES(RELIEF_OP_ARITY)
#undef RELIEF_OP_ARITY
  };
  return kArity[static_cast<int>(op)];
}

std::string_view op_name(Op op) {
  static constexpr std::string_view kNames[] = {
#define RELIEF_OP_NAME(name, n) std::string_view(#name).substr(1),
      RELIEF_OPCODES(RELIEF_OP_NAME)
#undef RELIEF_OP_NAME
  };
  return kNames[static_cast<int>(op)];
}

Reg Tape::find_input(std::string_view name) const {
  for (std::size_t i = 0; i < input_names.size(); ++i)
    if (input_names[i] == name) return input_reg(i);
  return kNoReg;
}

const std::vector<Reg>* Tape::find_output(std::string_view name) const {
  for (const auto& o : outputs)
    if (o.first == name) return &o.second;
  return nullptr;
}

std::string Tape::dump() const {
  std::ostringstream os;
  os << constants.size() << " constants, " << input_names.size() << " inputs, " << code.size()
     << " instructions\n";
  for (std::size_t i = 0; i < code.size(); ++i) {
    const Instr& in = code[i];
    os << i << ": r" << in.dst << " = " << op_name(in.op);
    for (Reg r : {in.a, in.b, in.c})
      if (r != kNoReg) os << " r" << r;
    if (in.op == Op::kIf || in.op == Op::kLoop) os << " [" << in.imm << "]";
    os << "\n";
  }
  return os.str();
}

// ---- builder ----

struct Builder::Node {
  Instr ins;
  std::vector<Node> r1, r2;      ///< if: then, else; loop: condition, body
  std::vector<Instr> pre, post;  ///< loop: carries, nexts; if: (none), phis
};

namespace {
struct Key {
  Op op;
  Reg a, b, c;
  std::uint32_t imm;
  bool operator==(const Key& o) const {
    return op == o.op && a == o.a && b == o.b && c == o.c && imm == o.imm;
  }
};
struct KeyHash {
  std::size_t operator()(const Key& k) const {
    std::size_t h = static_cast<std::size_t>(k.op);
    for (std::uint64_t v :
         {std::uint64_t(k.a), std::uint64_t(k.b), std::uint64_t(k.c), std::uint64_t(k.imm)})
      h = h * 0x9E3779B97F4A7C15ull + v;
    return h;
  }
};
enum class Kind : std::uint8_t { kConst, kInput, kComputed };
}  // namespace

struct Builder::Impl {
  std::vector<Kind> kind;            // per virtual register
  std::vector<std::uint32_t> index;  // constant or input index
  std::vector<Instr> def;            // per virtual register: its computing instruction
  std::vector<Constant> constants;
  std::vector<std::string> inputs;
  std::vector<double> immediates;
  std::vector<texture::Slot> textures;
  std::vector<IndexCheck> index_checks;
  std::vector<Node> root;
  std::vector<std::vector<Node>*> region{&root};
  std::vector<Node*> open;  // open if/loop nodes
  std::vector<std::unordered_map<Key, Reg, KeyHash>> cse{1};
  std::unordered_map<std::uint64_t, Reg> const_by_bits;
  std::vector<std::pair<std::string, std::vector<Reg>>> outputs;

  Reg new_reg(Kind k, std::uint32_t idx) {
    kind.push_back(k);
    index.push_back(idx);
    def.push_back(Instr{Op::kPhi, kNoReg, kNoReg, kNoReg, kNoReg, 0});
    return static_cast<Reg>(kind.size() - 1);
  }
  Reg add_constant(const Constant& c) {
    std::uint64_t bits;
    std::memcpy(&bits, &c.d, sizeof bits);
    // A constant is reused only when all its flavours agree.
    bool exact = c.iv.lo == c.d && c.iv.hi == c.d && double(c.f) == c.d;
    if (exact) {
      auto it = const_by_bits.find(bits);
      if (it != const_by_bits.end()) return it->second;
    }
    constants.push_back(c);
    Reg r = new_reg(Kind::kConst, static_cast<std::uint32_t>(constants.size() - 1));
    if (exact) const_by_bits[bits] = r;
    return r;
  }
  const Constant* constant_of(Reg r) const {
    if (r == kNoReg || r >= kind.size() || kind[r] != Kind::kConst) return nullptr;
    return &constants[index[r]];
  }
};

Builder::Builder() : impl_(std::make_unique<Impl>()) {}
Builder::~Builder() = default;

Reg Builder::constant(double v) {
  Constant c;
  c.d = v;
  c.f = static_cast<float>(v);
  c.iv = Interval(v);
  if (double(c.f) != v) {
    // The float flavour differs; the range flavour must hold both.
    c.iv = Interval(std::min(v, double(c.f)), std::max(v, double(c.f)));
  }
  return impl_->add_constant(c);
}

Reg Builder::input(const std::string& name) {
  impl_->inputs.push_back(name);
  return impl_->new_reg(Kind::kInput, static_cast<std::uint32_t>(impl_->inputs.size() - 1));
}

std::uint32_t Builder::immediate(double v) {
  impl_->immediates.push_back(v);
  return static_cast<std::uint32_t>(impl_->immediates.size() - 1);
}

std::uint32_t Builder::texture(texture::Slot slot) {
  impl_->textures.push_back(std::move(slot));
  return static_cast<std::uint32_t>(impl_->textures.size() - 1);
}

std::uint32_t Builder::index_check(IndexCheck check) {
  impl_->index_checks.push_back(std::move(check));
  return static_cast<std::uint32_t>(impl_->index_checks.size() - 1);
}

bool Builder::is_constant(Reg r) const { return impl_->constant_of(r) != nullptr; }
double Builder::constant_value(Reg r) const {
  const Constant* c = impl_->constant_of(r);
  return c ? c->d : 0.0;
}

Builder::Definition Builder::definition(Reg r) const {
  const Impl& m = *impl_;
  Definition d;
  if (r == kNoReg || r >= m.kind.size()) return d;
  switch (m.kind[r]) {
    case Kind::kConst:
      d.kind = Definition::Kind::kConstant;
      break;
    case Kind::kInput:
      d.kind = Definition::Kind::kInput;
      d.input = m.inputs[m.index[r]];
      break;
    case Kind::kComputed:
      d.ins = m.def[r];
      // Phis and loop variables keep the placeholder: their value depends
      // on control flow.
      d.kind = d.ins.op == Op::kPhi ? Definition::Kind::kOpaque : Definition::Kind::kComputed;
      break;
  }
  return d;
}

Reg Builder::emit(Op op, Reg a, Reg b, Reg c, std::uint32_t imm) {
  Impl& m = *impl_;
  // x*x is the square: the same value at every point, which a range domain
  // bounds from below by 0 (a product of two values cannot know they are
  // one). The point and Dual results are those of the product.
  if (op == Op::kMul && a == b) return emit(Op::kSqr, a, kNoReg, kNoReg, imm);
  int n = arity(op);
  const Constant* ca = n > 0 ? m.constant_of(a) : nullptr;
  const Constant* cb = n > 1 ? m.constant_of(b) : nullptr;
  const Constant* cc = n > 2 ? m.constant_of(c) : nullptr;
  bool foldable = op != Op::kDu && op != Op::kDv && op != Op::kTexture && op != Op::kCheckIndex &&
                  (n < 1 || ca) && (n < 2 || cb) && (n < 3 || cc);
  if (foldable) {
    const double* per = m.immediates.empty() ? nullptr : m.immediates.data() + imm;
    Constant zero;
    const Constant& x = ca ? *ca : zero;
    const Constant& y = cb ? *cb : zero;
    const Constant& z = cc ? *cc : zero;
    Constant r;
    r.d = compute<double>(op, x.d, y.d, z.d, per);
    r.f = compute<float>(op, x.f, y.f, z.f, per);
    r.iv = compute<Interval>(op, x.iv, y.iv, z.iv, per);
    // The enclosure must hold both point flavours.
    if (!std::isnan(r.d)) r.iv = Interval::hull(r.iv, Interval(r.d));
    if (!std::isnan(r.f)) r.iv = Interval::hull(r.iv, Interval(double(r.f)));
    if (!std::isnan(r.d) && !std::isnan(r.f)) return m.add_constant(r);
  }
  // Identities: x+0, x-0, x*1, x/1 are x; x*0 is 0 (for real x; a float x
  // of inf or NaN would give NaN, which the scene cannot rely on).
  auto is_k = [&](const Constant* k, double v) {
    return k && k->d == v && k->iv.lo == v && k->iv.hi == v;
  };
  if (n == 2) {
    if ((op == Op::kAdd && is_k(cb, 0.0)) || (op == Op::kSub && is_k(cb, 0.0)) ||
        (op == Op::kMul && is_k(cb, 1.0)) || (op == Op::kDiv && is_k(cb, 1.0))) {
      return a;
    }
    if ((op == Op::kAdd && is_k(ca, 0.0)) || (op == Op::kMul && is_k(ca, 1.0))) return b;
    if (op == Op::kMul && (is_k(ca, 0.0) || is_k(cb, 0.0))) return constant(0.0);
  }
  if (op == Op::kCopy) return a;
  // Commutative operands in a canonical order, so CSE sees a+b == b+a.
  if ((op == Op::kAdd || op == Op::kMul || op == Op::kMin || op == Op::kMax || op == Op::kEq ||
       op == Op::kNe || op == Op::kAnd || op == Op::kOr) &&
      b < a) {
    std::swap(a, b);
  }
  Key key{op, a, n > 1 ? b : kNoReg, n > 2 ? c : kNoReg, imm};
  for (auto it = m.cse.rbegin(); it != m.cse.rend(); ++it) {
    auto f = it->find(key);
    if (f != it->end()) return f->second;
  }
  Reg dst = m.new_reg(Kind::kComputed, 0);
  Node node;
  node.ins = Instr{op, dst, a, key.b, key.c, imm};
  m.def[dst] = node.ins;
  m.region.back()->push_back(std::move(node));
  m.cse.back()[key] = dst;
  return dst;
}

void Builder::begin_if(Reg cond) {
  Impl& m = *impl_;
  Node node;
  node.ins = Instr{Op::kIf, kNoReg, cond, kNoReg, kNoReg, 0};
  m.region.back()->push_back(std::move(node));
  Node* n = &m.region.back()->back();
  m.open.push_back(n);
  m.region.push_back(&n->r1);
  m.cse.emplace_back();
}

void Builder::begin_else() {
  Impl& m = *impl_;
  m.region.back() = &m.open.back()->r2;
  m.cse.back().clear();
}

std::vector<Reg> Builder::end_if(const std::vector<std::pair<Reg, Reg>>& merges) {
  Impl& m = *impl_;
  Node* n = m.open.back();
  m.open.pop_back();
  m.region.pop_back();
  m.cse.pop_back();
  std::vector<Reg> out;
  for (const auto& [t, e] : merges) {
    if (t == e) {
      out.push_back(t);
      continue;
    }
    Reg dst = m.new_reg(Kind::kComputed, 0);
    n->post.push_back(Instr{Op::kPhi, dst, t, e, kNoReg, 0});
    out.push_back(dst);
  }
  return out;
}

std::vector<Reg> Builder::begin_loop(const std::vector<Reg>& init) {
  Impl& m = *impl_;
  Node node;
  node.ins = Instr{Op::kLoop, kNoReg, kNoReg, kNoReg, kNoReg, 0};
  m.region.back()->push_back(std::move(node));
  Node* n = &m.region.back()->back();
  std::vector<Reg> vars;
  for (Reg r : init) {
    Reg v = m.new_reg(Kind::kComputed, 0);
    n->pre.push_back(Instr{Op::kCarry, v, r, kNoReg, kNoReg, 0});
    vars.push_back(v);
  }
  m.open.push_back(n);
  m.region.push_back(&n->r1);
  m.cse.emplace_back();
  return vars;
}

void Builder::loop_condition(Reg cond) {
  Impl& m = *impl_;
  m.open.back()->ins.a = cond;
  m.region.back() = &m.open.back()->r2;
  // The body may reuse the condition's values: they are computed every
  // iteration before it.
}

void Builder::end_loop(const std::vector<Reg>& next) {
  Impl& m = *impl_;
  Node* n = m.open.back();
  m.open.pop_back();
  m.region.pop_back();
  m.cse.pop_back();
  for (std::size_t i = 0; i < next.size() && i < n->pre.size(); ++i) {
    n->post.push_back(Instr{Op::kNext, n->pre[i].dst, next[i], kNoReg, kNoReg, 0});
  }
}

void Builder::set_output(const std::string& name, std::vector<Reg> regs) {
  for (auto& o : impl_->outputs) {
    if (o.first == name) {
      o.second = std::move(regs);
      return;
    }
  }
  impl_->outputs.emplace_back(name, std::move(regs));
}

namespace {

using Node = Builder::Node;

void reads_of(const Instr& in, std::set<Reg>& s) {
  int n = in.op == Op::kPhi ? 2 : arity(in.op);
  if (n > 0 && in.a != kNoReg) s.insert(in.a);
  if (n > 1 && in.b != kNoReg) s.insert(in.b);
  if (n > 2 && in.c != kNoReg) s.insert(in.c);
}

/// Backward liveness over a region; removes dead nodes when `prune`.
void dce(std::vector<Node>& region, std::set<Reg>& live, bool prune);

void dce_node(Node& n, std::set<Reg>& live, bool prune, bool& keep) {
  keep = true;
  if (n.ins.op == Op::kIf) {
    std::vector<Instr> phis;
    for (const Instr& p : n.post)
      if (live.count(p.dst)) phis.push_back(p);
    if (phis.empty()) {
      keep = false;
      return;
    }
    std::set<Reg> s1 = live, s2 = live;
    for (const Instr& p : phis) {
      s1.insert(p.a);
      s2.insert(p.b);
    }
    if (prune) n.post = phis;
    dce(n.r1, s1, prune);
    dce(n.r2, s2, prune);
    live.insert(s1.begin(), s1.end());
    live.insert(s2.begin(), s2.end());
    live.insert(n.ins.a);
    return;
  }
  if (n.ins.op == Op::kLoop) {
    // Live loop variables: used after the loop, or by a live computation in
    // the loop; a fixed point.
    std::set<Reg> vars;
    for (const Instr& c : n.pre)
      if (live.count(c.dst)) vars.insert(c.dst);
    if (vars.empty()) {
      keep = false;
      return;
    }
    std::set<Reg> inner;
    for (;;) {
      inner = live;
      inner.insert(n.ins.a);
      for (const Instr& x : n.post)
        if (vars.count(x.dst)) inner.insert(x.a);
      std::vector<Node> body = n.r2, cond = n.r1;
      dce(body, inner, false);
      dce(cond, inner, false);
      std::size_t before = vars.size();
      for (const Instr& c : n.pre)
        if (inner.count(c.dst)) vars.insert(c.dst);
      if (vars.size() == before) break;
    }
    if (prune) {
      std::vector<Instr> pre, post;
      for (const Instr& c : n.pre)
        if (vars.count(c.dst)) pre.push_back(c);
      for (const Instr& x : n.post)
        if (vars.count(x.dst)) post.push_back(x);
      n.pre = pre;
      n.post = post;
      std::set<Reg> s = inner;
      dce(n.r2, s, true);
      dce(n.r1, s, true);
    }
    live.insert(inner.begin(), inner.end());
    for (const Instr& c : n.pre) live.insert(c.a);
    return;
  }
  if (!live.count(n.ins.dst)) {
    keep = false;
    return;
  }
  reads_of(n.ins, live);
}

void dce(std::vector<Node>& region, std::set<Reg>& live, bool prune) {
  std::vector<bool> keep(region.size(), true);
  for (std::size_t i = region.size(); i-- > 0;) {
    bool k;
    dce_node(region[i], live, prune, k);
    keep[i] = k;
  }
  if (prune) {
    std::vector<Node> out;
    for (std::size_t i = 0; i < region.size(); ++i)
      if (keep[i]) out.push_back(std::move(region[i]));
    region = std::move(out);
  }
}

void flatten(const std::vector<Node>& region, std::vector<Instr>& code, int depth, int carries,
             int& max_depth, int& max_carries) {
  for (const Node& n : region) {
    if (n.ins.op == Op::kIf) {
      std::size_t h = code.size();
      code.push_back(n.ins);
      flatten(n.r1, code, depth, carries, max_depth, max_carries);
      std::size_t t = code.size();
      flatten(n.r2, code, depth, carries, max_depth, max_carries);
      std::size_t e = code.size();
      for (const Instr& p : n.post) code.push_back(p);
      code[h].imm = static_cast<std::uint32_t>(t - h - 1);
      code[h].b = static_cast<Reg>(e - t);
      code[h].c = static_cast<Reg>(n.post.size());
    } else if (n.ins.op == Op::kLoop) {
      std::size_t h = code.size();
      code.push_back(n.ins);
      for (const Instr& c : n.pre) code.push_back(c);
      int nc = carries + static_cast<int>(n.pre.size());
      max_depth = std::max(max_depth, depth + 1);
      max_carries = std::max(max_carries, nc);
      std::size_t c0 = code.size();
      flatten(n.r1, code, depth + 1, nc, max_depth, max_carries);
      std::size_t b0 = code.size();
      flatten(n.r2, code, depth + 1, nc, max_depth, max_carries);
      std::size_t b1 = code.size();
      for (const Instr& x : n.post) code.push_back(x);
      code[h].imm = static_cast<std::uint32_t>(b0 - c0);
      code[h].b = static_cast<Reg>(b1 - b0);
      code[h].c = static_cast<Reg>(n.pre.size());
    } else {
      code.push_back(n.ins);
    }
  }
}

/// Renumbers virtual registers: constants, then inputs, then computed
/// registers in order of first definition.
Tape renumber(const std::vector<Instr>& code, const std::vector<Kind>& kind,
              const std::vector<std::uint32_t>& index, const std::vector<Constant>& constants,
              const std::vector<std::string>& inputs, const std::vector<double>& immediates,
              const std::vector<std::pair<std::string, std::vector<Reg>>>& outputs) {
  Tape t;
  t.input_names = inputs;
  t.immediates = immediates;
  std::vector<Reg> map(kind.size(), kNoReg);
  // Constants actually referenced, in first-use order.
  auto use_const = [&](Reg r) {
    if (r == kNoReg || r >= kind.size() || kind[r] != Kind::kConst || map[r] != kNoReg) return;
    map[r] = static_cast<Reg>(t.constants.size());
    t.constants.push_back(constants[index[r]]);
  };
  for (const Instr& in : code) {
    int n = (in.op == Op::kPhi) ? 2 : (is_control(in.op) ? 1 : arity(in.op));
    if (n > 0) use_const(in.a);
    if (n > 1) use_const(in.b);
    if (n > 2) use_const(in.c);
  }
  for (const auto& o : outputs)
    for (Reg r : o.second) use_const(r);
  Reg next = static_cast<Reg>(t.constants.size());
  for (std::size_t r = 0; r < kind.size(); ++r)
    if (kind[r] == Kind::kInput) map[r] = next + index[r];
  next += static_cast<Reg>(inputs.size());
  for (const Instr& in : code) {
    if (in.dst != kNoReg && map[in.dst] == kNoReg) map[in.dst] = next++;
  }
  auto m = [&](Reg r) { return r == kNoReg ? kNoReg : map[r]; };
  for (Instr in : code) {
    int n = (in.op == Op::kPhi) ? 2 : (is_control(in.op) ? 1 : arity(in.op));
    in.dst = m(in.dst);
    if (in.op == Op::kIf || in.op == Op::kLoop) {
      in.a = m(in.a);
    } else {
      // Operands an opcode does not read point at register 0, so the
      // evaluator can load all three without a test.
      in.a = n > 0 ? m(in.a) : 0;
      in.b = n > 1 ? m(in.b) : 0;
      in.c = n > 2 ? m(in.c) : 0;
    }
    t.code.push_back(in);
  }
  for (const auto& o : outputs) {
    std::vector<Reg> regs;
    for (Reg r : o.second) regs.push_back(m(r));
    t.outputs.emplace_back(o.first, regs);
  }
  t.num_regs = std::max<Reg>(next, 1);
  return t;
}

}  // namespace

namespace {
/// Loop variables whose next value is themselves are loop-invariant: their
/// uses read the initial value instead, and the carry goes.
void drop_invariant_carries(std::vector<Node>& region, std::unordered_map<Reg, Reg>& subst) {
  auto fix = [&](Reg& r) {
    for (auto it = subst.find(r); it != subst.end(); it = subst.find(r)) r = it->second;
  };
  for (Node& n : region) {
    fix(n.ins.a);
    if (n.ins.op != Op::kIf && n.ins.op != Op::kLoop) {
      fix(n.ins.b);
      fix(n.ins.c);
    }
    for (Instr& p : n.pre) fix(p.a);
    if (n.ins.op == Op::kLoop) {
      std::vector<Instr> pre, post;
      for (std::size_t i = 0; i < n.pre.size(); ++i) {
        if (i < n.post.size() && n.post[i].a == n.pre[i].dst) {
          subst[n.pre[i].dst] = n.pre[i].a;
        } else {
          pre.push_back(n.pre[i]);
          if (i < n.post.size()) post.push_back(n.post[i]);
        }
      }
      n.pre = pre;
      n.post = post;
      fix(n.ins.a);
    }
    drop_invariant_carries(n.r1, subst);
    drop_invariant_carries(n.r2, subst);
    for (Instr& p : n.post) {
      fix(p.a);
      if (p.op == Op::kPhi) fix(p.b);
    }
  }
}
}  // namespace

Tape Builder::finish(const std::vector<std::string>& live_outputs) {
  Impl& m = *impl_;
  std::vector<Node> root = m.root;
  std::unordered_map<Reg, Reg> subst;
  drop_invariant_carries(root, subst);
  std::vector<std::pair<std::string, std::vector<Reg>>> outputs = m.outputs;
  for (auto& o : outputs)
    for (Reg& r : o.second)
      for (auto it = subst.find(r); it != subst.end(); it = subst.find(r)) r = it->second;
  std::set<Reg> live;
  std::vector<std::pair<std::string, std::vector<Reg>>> outs;
  for (const auto& o : outputs) {
    bool wanted = live_outputs.empty() || std::find(live_outputs.begin(), live_outputs.end(),
                                                    o.first) != live_outputs.end();
    if (!wanted) continue;
    outs.push_back(o);
    live.insert(o.second.begin(), o.second.end());
  }
  dce(root, live, true);
  std::vector<Instr> code;
  int depth = 0, carries = 0;
  flatten(root, code, 0, 0, depth, carries);
  Tape t = renumber(code, m.kind, m.index, m.constants, m.inputs, m.immediates, outs);
  t.textures = m.textures;
  t.index_checks = m.index_checks;
  t.max_loop_depth = depth;
  t.max_carries = carries;
  return t;
}

}  // namespace relief::tape
