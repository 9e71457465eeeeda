// Golden tapes: every shader the project ships (shaders/lib, scenes/, the
// fuzz seed corpus) and a shader that calls every built-in, compiled with
// and without lights and spaces, hash to the values recorded before the
// lowering was split into files. A refactoring of the compiler must keep
// every tape identical instruction for instruction (up to the order of phis
// and loop carries, which the heap decides: see CanonicalHash); a change that
// means to alter the tapes records new values (RELIEF_PRINT_TAPE_HASHES=1
// prints them).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "proto/scene.h"
#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"

namespace relief::shading {
namespace {

/// FNV-1a, 64 bit: stable across runs and platforms, unlike std::hash.
class Fnv {
 public:
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ c[i]) * kPrime;
  }
  template <class T>
  void pod(const T& v) {
    bytes(&v, sizeof v);
  }
  void text(const std::string& s) {
    pod(s.size());
    bytes(s.data(), s.size());
  }
  std::uint64_t value() const { return h_; }

 private:
  static constexpr std::uint64_t kPrime = 0x100000001b3ull;
  std::uint64_t h_ = 0xcbf29ce484222325ull;
};

std::uint64_t mix(std::initializer_list<std::uint64_t> parts) {
  Fnv h;
  for (std::uint64_t p : parts) h.pod(p);
  return h.value();
}

std::uint64_t bits(double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

/// A tape's structure, independent of the order of the phis after an if and
/// of the carried variables of a loop. The hashes were recorded when that
/// order followed an unordered_map over symbol addresses, so it changed with
/// the heap's layout (other register numbers, so other operand orders of the
/// commutative operations, with the same values); it is now fixed by symbol
/// id (TheTapeDoesNotDependOnTheHeap below), which reordered them. Every
/// register is named by a hash of how it is computed (value numbering);
/// everything else is hashed in order, each phi or carry group sorted.
class CanonicalHash {
 public:
  explicit CanonicalHash(const tape::Tape& t) : t_(t), val_(t.num_regs, 0) {}

  std::uint64_t run() {
    for (std::size_t i = 0; i < t_.constants.size(); ++i) {
      const tape::Constant& c = t_.constants[i];
      float f = c.f;
      std::uint32_t fb;
      std::memcpy(&fb, &f, sizeof fb);
      val_[i] = mix({1, bits(c.d), fb, bits(c.iv.lo), bits(c.iv.hi)});
    }
    for (std::size_t i = 0; i < t_.input_names.size(); ++i) {
      Fnv n;
      n.text(t_.input_names[i]);
      val_[t_.input_reg(i)] = mix({2, n.value()});
    }
    Fnv out;
    std::vector<std::uint64_t> consts(val_.begin(), val_.begin() + t_.constants.size());
    std::sort(consts.begin(), consts.end());
    for (std::uint64_t c : consts) out.pod(c);
    for (const std::string& n : t_.input_names) out.text(n);
    for (double d : t_.immediates) out.pod(d);
    for (const tape::IndexCheck& c : t_.index_checks) {
      out.pod(c.length);
      out.text(c.where);
    }
    region(0, t_.code.size(), out);
    for (const auto& [name, regs] : t_.outputs) {
      out.text(name);
      for (tape::Reg r : regs) out.pod(reg(r));
    }
    out.pod(t_.code.size());
    out.pod(t_.num_regs);
    out.pod(t_.max_loop_depth);
    out.pod(t_.max_carries);
    return out.value();
  }

 private:
  std::uint64_t reg(tape::Reg r) const { return r == tape::kNoReg ? 3 : val_[r]; }
  // The builder orders these operands by register number (tape.cpp), and so
  // by the heap too.
  static bool commutative(tape::Op op) {
    using tape::Op;
    return op == Op::kAdd || op == Op::kMul || op == Op::kMin || op == Op::kMax || op == Op::kEq ||
           op == Op::kNe || op == Op::kAnd || op == Op::kOr;
  }

  void region(std::size_t i, std::size_t end, Fnv& out) {
    while (i < end) {
      const tape::Instr& in = t_.code[i];
      if (in.op == tape::Op::kIf) {
        i = if_node(i, out);
      } else if (in.op == tape::Op::kLoop) {
        i = loop_node(i, out);
      } else {
        // Operands past the opcode's arity are not read (and hold any register).
        int n = tape::arity(in.op);
        std::uint64_t a = reg(in.a), b = n > 1 ? reg(in.b) : 0, c = n > 2 ? reg(in.c) : 0;
        if (commutative(in.op) && b < a) std::swap(a, b);
        val_[in.dst] = mix({4, std::uint64_t(in.op), a, b, c, in.imm});
        out.pod(val_[in.dst]);
        ++i;
      }
    }
  }

  static void sorted_into(std::vector<std::uint64_t> group, Fnv& out) {
    std::sort(group.begin(), group.end());
    for (std::uint64_t g : group) out.pod(g);
  }

  std::size_t if_node(std::size_t i, Fnv& out) {
    const tape::Instr& in = t_.code[i];
    std::size_t then_n = in.imm, else_n = in.b, phis = in.c;
    std::uint64_t header = mix({5, reg(in.a), then_n, else_n, phis, serial_++});
    out.pod(header);
    region(i + 1, i + 1 + then_n, out);
    region(i + 1 + then_n, i + 1 + then_n + else_n, out);
    std::vector<std::uint64_t> group;
    for (std::size_t k = 0; k < phis; ++k) {
      const tape::Instr& p = t_.code[i + 1 + then_n + else_n + k];
      val_[p.dst] = mix({6, reg(p.a), reg(p.b), header});
      group.push_back(val_[p.dst]);
    }
    sorted_into(group, out);
    return i + 1 + then_n + else_n + phis;
  }

  // The carried variables are named by their initial value, then (a second
  // round) by their initial and next values, which tells most of them apart.
  std::size_t loop_node(std::size_t i, Fnv& out) {
    const tape::Instr& in = t_.code[i];
    std::size_t cond_n = in.imm, body_n = in.b, vars = in.c;
    std::uint64_t header = mix({7, cond_n, body_n, vars, serial_++});
    std::size_t carries = i + 1, cond = carries + vars, body = cond + cond_n, nexts = body + body_n;
    for (std::size_t k = 0; k < vars; ++k)
      val_[t_.code[carries + k].dst] = mix({8, reg(t_.code[carries + k].a), header});
    std::uint64_t serial = serial_;
    Fnv scratch;
    region(cond, body, scratch);
    region(body, nexts, scratch);
    std::vector<std::uint64_t> next_round(vars);
    for (std::size_t k = 0; k < vars; ++k) next_round[k] = reg(t_.code[nexts + k].a);
    serial_ = serial;
    std::vector<std::uint64_t> group;
    for (std::size_t k = 0; k < vars; ++k) {
      tape::Reg dst = t_.code[carries + k].dst;
      val_[dst] = mix({9, reg(t_.code[carries + k].a), next_round[k], header});
      group.push_back(val_[dst]);
    }
    out.pod(header);
    sorted_into(group, out);
    region(cond, body, out);
    out.pod(reg(in.a));
    region(body, nexts, out);
    group.clear();
    for (std::size_t k = 0; k < vars; ++k)
      group.push_back(mix({10, reg(t_.code[nexts + k].dst), reg(t_.code[nexts + k].a)}));
    sorted_into(group, out);
    return nexts + vars;
  }

  const tape::Tape& t_;
  std::vector<std::uint64_t> val_;
  std::uint64_t serial_ = 0;
};

/// The hash of the compiled shader's four tapes, or of its diagnostics when
/// it does not compile (the lowering's messages are part of what must stay).
std::uint64_t compile_hash(const std::string& file, const std::string& source,
                           const CompileOptions& co) {
  lang::Diagnostics d;
  auto sh = compile_shader(file, source, lang::stock_library(), d, co);
  Fnv h;
  if (!sh) {
    h.text(d.to_string());
    return h.value();
  }
  h.pod(sh->kind);
  h.text(sh->name);
  h.pod(sh->uses_derivatives);
  for (const tape::Tape* t : {&sh->full, &sh->bound, &sh->hit, &sh->shade})
    h.pod(CanonicalHash(*t).run());
  return h.value();
}

Matrix4 some_space(double a) {
  Matrix4 m = identity4();
  m[0] = 2;
  m[1] = a;
  m[3] = 0.25;
  m[5] = 0.5;
  m[7] = -1;
  m[9] = 0.125;
  m[10] = 3;
  m[11] = 2;
  return m;
}

/// Two lights and a non-identity matrix for every named space.
CompileOptions rich_options() {
  CompileOptions co;
  co.lights = 2;
  co.to_space["object"] = some_space(0.5);
  co.to_space["shader"] = some_space(-0.75);
  co.to_space["camera"] = some_space(1.5);
  return co;
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every built-in and every statement and expression kind, in each form the
// lowering treats apart (1 and 2 argument log/atan, 2 and 3 argument
// filterstep, both spline bases, constant and varying comp, noise over 1-4
// dimensions with float and triple results, transforms between spaces).
const char* kEveryBuiltin = R"(
float helper(float x; output float y) { y = x * 2; if (x > 0.5) return x; return -x; }
void nothing(output point q) { q = q + 1; }
displacement everything(float amp = 0.1; point centre = point(0.5, 0.5, 0); string sp = "object")
{
  float a = sqrt(u) + inversesqrt(v + 1) + pow(u, 2.5) + exp(v) + log(u + 1) + log(u + 2, 3);
  a += sin(u) + cos(v) + tan(u * 0.5) + asin(u * 0.5) + acos(v * 0.5) + atan(u) + atan(u, v);
  a -= radians(u) + degrees(v) + abs(u - 0.5) + sign(v - 0.5) + floor(u * 4) + ceil(v * 4);
  a *= round(u * 3) + mod(u, 0.3) + step(0.5, v) + smoothstep(0.1, 0.9, u) + 1;
  a /= filterstep(0.5, u) + filterstep(0.5, v, 0.01) + clamp(u, 0.2, 0.8) + mix(u, v, 0.3) + 1;
  a += min(u, v) + max(u, v, 0.5) + min(u, v, 0.1, 0.2);
  a += spline(u, 0, 1, 0.5, 0.25, 1) + spline("linear", v, 0, 1, 0.5, 0.25);
  point q = spline("catmull-rom", u, point(0, 0, 0), point(1, 0, 0), point(1, 1, 0), point(0, 1, 1));
  q = min(q, point(0.5)) + max(q, point(0.1)) + clamp(q, point(0), point(1)) + mix(q, centre, 0.5);
  a += xcomp(q) + ycomp(q) + zcomp(q) + comp(q, 1) + comp(q, floor(u * 3));
  setxcomp(q, a);
  setycomp(q, u);
  setzcomp(q, v);
  setcomp(q, 1, 0.5);
  vector n = normalize(N);
  a += dot(n, vector(q)) + length(q) + distance(q, centre) + ptlined(centre, q, P);
  vector c = cross(n, vector(1, 0, 0)) + reflect(n, vector(0, 0, 1)) + refract(n, vector(0, 0, 1), 0.7);
  c += faceforward(n, vector(0, 1, 0)) + faceforward(n, vector(0, 1, 0), vector(1, 0, 0));
  point o = transform(sp, P) + transform("object", "shader", P) + transform("camera", P);
  vector w = vtransform("object", c) + vtransform("shader", "world", c);
  normal m = ntransform("object", N) + ntransform("object", "camera", N);
  a += Du(a) + Dv(a) + area(P) + xcomp(Deriv(q, u)) + xcomp(Du(q));
  normal cn = calculatenormal(P + n * a);
  a += noise(u) + noise(u, v) + noise(P) + snoise(u, v) + snoise(u) + snoise(P) + cellnoise(P);
  a += pnoise(u, 4) + pnoise(u, v, 2, 3) + pnoise(P, point(2, 2, 2)) + cellnoise(u, v);
  point np = noise(P) + snoise(P) + cellnoise(u) + point pnoise(u, 8);
  a += noise(P, u) + snoise(P, v) + cellnoise(P, u * 3) + pnoise(P, u, point(2, 2, 2), 3);
  np += point noise(P, v) + vector snoise(P, u) + point cellnoise(P, v) + point pnoise(P, u, point(3, 4, 5), 2);
  float y = 0;
  a += helper(a, y) + y;
  nothing(q);
  for (float i = 0; i < 4; i += 1) { if (i > u * 4) break; if (i == 1) continue; a += i; }
  float j = 0;
  while (j < 3) { j++; --a; a = a > 0 ? a : -a; }
  if (a != 0 && (u < 0.5 || v >= 0.5) && !(u <= 0.1) && v > 0.01) a = -a; else a = a * 0.5;
  P += amp * a * n + 0.001 * (o + w + m + cn + np + c + point "object" (1, 2, 3) + vector "world" (0.5));
  P = P + 0.0 * (point "shader" (u) + normal "object" (0, 0, 1) - q) + 0.0 * comp(color "rgb" (1, 0, 0), 1);
  N = calculatenormal(P);
  if (u > 2) return;
  P -= 0.0 * n;
}
)";

const char* kEveryLighting = R"(
surface lit(float Ka = 1, Kd = 0.5, Ks = 0.5, roughness = 0.1, size = 8)
{
  normal Nf = faceforward(normalize(N), I);
  vector V = -normalize(I);
  color c = ambient() + diffuse(Nf) + specular(Nf, V, roughness) + phong(Nf, V, size);
  illuminance(P, Nf, PI / 2) { c += Cl * (normalize(L) . Nf); }
  illuminance(P) { c += 0.5 * Cl; if (comp(Cl, 0) > 2) c *= 0.5; }
  for (float i = 0; i < 2; i += 1) { c += diffuse(Nf); if (comp(c, 0) > 3) break; }
  Oi = Os;
  Ci = Os * Cs * c;
}
)";

const char* kEveryLight = R"(
light lamp(float intensity = 1; color lightcolor = 1; point from = point(0, 0, 10))
{
  illuminate(from) { Cl = intensity * lightcolor / (L . L); }
  solar(vector(0, 0, -1), 0.1) { Cl += 0.5 * lightcolor; }
  solar() Cl += 0.25;
}
)";

/// Lowering errors: their messages are part of the contract.
const char* kLoweringErrors[] = {
    "displacement d() { P += pnoise(u, v, u, 2); }",
    "displacement d() { point q = P; setcomp(q, floor(u), 1); P = q; }",
    "displacement d() { P += 0.1 * noise(P * 3) * normalize(N); }",
    "surface s() { Ci = ctransform(\"xyz\", Cs); }",
    "displacement d(point c = 0) { P += c; }",
    "displacement d() { P += pnoise(P, u, point(2, 2, 2), v); }",
};

std::map<std::string, std::uint64_t> all_hashes() {
  std::map<std::string, std::uint64_t> out;
  const CompileOptions plain, rich = rich_options();
  auto both = [&](const std::string& name, const std::string& file, const std::string& src) {
    out[name] = compile_hash(file, src, plain);
    out[name + "+rich"] = compile_hash(file, src, rich);
  };
  for (const auto& [file, src] : lang::stock_shaders()) both("lib/" + file, file, src);
  both("every-builtin", "every.sl", kEveryBuiltin);
  both("every-lighting", "lit.sl", kEveryLighting);
  both("every-light", "lamp.sl", kEveryLight);
  for (std::size_t i = 0; i < std::size(kLoweringErrors); ++i)
    both("lowering-error-" + std::to_string(i), "err.sl", kLoweringErrors[i]);
  {
    CompileOptions given = rich;
    given.params["c"] = ParamValue{{1, 2}, ""};
    out["lowering-error-params"] = compile_hash("err.sl", kLoweringErrors[4], given);
    CompileOptions small;
    small.max_instructions = 5;
    out["lowering-error-budget"] = compile_hash("err.sl", kLoweringErrors[2], small);
  }
  const std::filesystem::path root = RELIEF_SOURCE_DIR;
  for (const auto& entry : std::filesystem::directory_iterator(root / "tests/fuzz/lang")) {
    both("fuzz/" + entry.path().filename().string(), entry.path().filename().string(),
         read_file(entry.path()));
  }
  // Every scene's shaders with the scene's parameters and lights.
  for (const char* dir : {"scenes", "scenes/stress"}) {
    for (const auto& entry : std::filesystem::directory_iterator(root / dir)) {
      if (entry.path().extension() != ".json") continue;
      std::vector<scene::Error> errors;
      auto s = scene::load_scene(entry.path().string(), errors);
      EXPECT_TRUE(s) << entry.path();
      if (!s) continue;
      int lights = 0;
      for (const scene::Light& l : s->lights) lights += l.type != "ambient";
      for (std::size_t i = 0; i < s->objects.size(); ++i) {
        const scene::Object& o = s->objects[i];
        CompileOptions co;
        co.lights = lights;
        Matrix4 to_object = inverse4(o.transform.matrix());
        co.to_space["object"] = to_object;
        co.to_space["shader"] = to_object;
        for (const auto* ref : {&o.displacement, &o.surface}) {
          if (ref->shader.empty()) continue;
          CompileOptions with = co;
          for (const auto& [k, v] : ref->params) with.params[k] = ParamValue{v.v, v.text};
          const scene::ShaderSource& src = s->shaders.at(ref->shader);
          std::string name = std::string(dir) + "/" + entry.path().filename().string() + "/" +
                             std::to_string(i) + "/" + ref->shader;
          out[name] = compile_hash(src.file, src.source, with);
        }
      }
    }
  }
  return out;
}

// Recorded from the compiler before the lowering was split (see the file
// comment).
const std::map<std::string, std::uint64_t> kGolden = {
    {"every-builtin", 0xf227cd5bfdacb460ull},
    {"every-builtin+rich", 0x418747c9334106adull},
    {"every-light", 0x4b349ef2e176a5c0ull},
    {"every-light+rich", 0x4b349ef2e176a5c0ull},
    {"every-lighting", 0xd422476a97fb3eccull},
    {"every-lighting+rich", 0x011e5af355ce17dcull},
    {"fuzz/arrays.sl", 0xcba14e75e97aba18ull},
    {"fuzz/arrays.sl+rich", 0xcba14e75e97aba18ull},
    {"fuzz/deep-parens.sl", 0x3c8e3dea7a46c212ull},
    {"fuzz/deep-parens.sl+rich", 0x3c8e3dea7a46c212ull},
    {"fuzz/include-cycle.sl", 0xa024c2fa96df6c82ull},
    {"fuzz/include-cycle.sl+rich", 0xa024c2fa96df6c82ull},
    {"fuzz/light.sl", 0x17ad4c2beeb3075eull},
    {"fuzz/light.sl+rich", 0x17ad4c2beeb3075eull},
    {"fuzz/mutual-recursion.sl", 0x6bbca01c7bc030a7ull},
    {"fuzz/mutual-recursion.sl+rich", 0x6bbca01c7bc030a7ull},
    {"fuzz/odd-bytes.sl", 0x7fa49d330d2c9ef2ull},
    {"fuzz/odd-bytes.sl+rich", 0x7fa49d330d2c9ef2ull},
    {"fuzz/preprocessor.sl", 0x10ca085cea50d1daull},
    {"fuzz/preprocessor.sl+rich", 0x10ca085cea50d1daull},
    {"fuzz/statements.sl", 0x08957049e110b186ull},
    {"fuzz/statements.sl+rich", 0x478a9760b003bc76ull},
    {"fuzz/stock-dented.sl", 0xf5954d0279b6cbd6ull},
    {"fuzz/stock-dented.sl+rich", 0xf3f550653d5c5a6full},
    {"fuzz/stock-matte.sl", 0x6385b4bde10931daull},
    {"fuzz/stock-matte.sl+rich", 0xbe01409694d19902ull},
    {"fuzz/stock-metal.sl", 0xfc99ee97f63850a0ull},
    {"fuzz/stock-metal.sl+rich", 0x7e583c8d8bafb380ull},
    {"fuzz/stock-nail.sl", 0x00b889e7fcb8fe1full},
    {"fuzz/stock-nail.sl+rich", 0x00b889e7fcb8fe1full},
    {"fuzz/stock-plastic.sl", 0xcada73110bab21dfull},
    {"fuzz/stock-plastic.sl+rich", 0xafab6e119311fd23ull},
    {"fuzz/stock-threads.sl", 0x5a8c85de4e1e9543ull},
    {"fuzz/stock-threads.sl+rich", 0x5a8c85de4e1e9543ull},
    {"fuzz/stock-ufo.sl", 0x3ec82abbe96c3656ull},
    {"fuzz/stock-ufo.sl+rich", 0x3ec82abbe96c3656ull},
    {"fuzz/stock-wave.sl", 0x6bca6d5f48602fe2ull},
    {"fuzz/stock-wave.sl+rich", 0x6bca6d5f48602fe2ull},
    {"fuzz/stock-wood.sl", 0x6311271e0576ab7full},
    {"fuzz/stock-wood.sl+rich", 0x6bf7c3ddde86ec7bull},
    {"fuzz/syntax-errors.sl", 0x9cc5f905938ad0c6ull},
    {"fuzz/syntax-errors.sl+rich", 0x9cc5f905938ad0c6ull},
    {"fuzz/type-errors.sl", 0x033f54dfe4d1a595ull},
    {"fuzz/type-errors.sl+rich", 0x033f54dfe4d1a595ull},
    {"lib/dented.sl", 0xf5954d0279b6cbd6ull},
    {"lib/dented.sl+rich", 0xf3f550653d5c5a6full},
    {"lib/hills.sl", 0x834d5de12923d04full},
    {"lib/hills.sl+rich", 0x834d5de12923d04full},
    {"lib/matte.sl", 0x6385b4bde10931daull},
    {"lib/matte.sl+rich", 0xbe01409694d19902ull},
    {"lib/metal.sl", 0xfc99ee97f63850a0ull},
    {"lib/metal.sl+rich", 0x7e583c8d8bafb380ull},
    {"lib/nail.sl", 0x00b889e7fcb8fe1full},
    {"lib/nail.sl+rich", 0x00b889e7fcb8fe1full},
    {"lib/plastic.sl", 0xcada73110bab21dfull},
    {"lib/plastic.sl+rich", 0xafab6e119311fd23ull},
    {"lib/threads.sl", 0x5a8c85de4e1e9543ull},
    {"lib/threads.sl+rich", 0x5a8c85de4e1e9543ull},
    {"lib/ufo.sl", 0x3ec82abbe96c3656ull},
    {"lib/ufo.sl+rich", 0x3ec82abbe96c3656ull},
    {"lib/wave.sl", 0x6bca6d5f48602fe2ull},
    {"lib/wave.sl+rich", 0x6bca6d5f48602fe2ull},
    {"lib/wood.sl", 0x6311271e0576ab7full},
    {"lib/wood.sl+rich", 0x6bf7c3ddde86ec7bull},
    {"lowering-error-0", 0xeced306253cf8671ull},
    {"lowering-error-0+rich", 0xeced306253cf8671ull},
    {"lowering-error-1", 0x00291d0e9c2a990eull},
    {"lowering-error-1+rich", 0x00291d0e9c2a990eull},
    {"lowering-error-2", 0xcf455df49eaa9e6full},
    {"lowering-error-2+rich", 0xcf455df49eaa9e6full},
    {"lowering-error-3", 0x5cdc81267be84434ull},
    {"lowering-error-3+rich", 0x5cdc81267be84434ull},
    {"lowering-error-4", 0x1361c4703d50310full},
    {"lowering-error-4+rich", 0x1361c4703d50310full},
    {"lowering-error-5", 0xe510de16306f3754ull},
    {"lowering-error-5+rich", 0xe510de16306f3754ull},
    {"lowering-error-budget", 0xed3fdb972c7400cdull},
    {"lowering-error-params", 0x7883a36270b1e198ull},
    {"scenes/mesh.json/0/matte", 0x41e860f3a282b5daull},
    {"scenes/mesh.json/1/dented", 0x539a3d5f46e9372cull},
    {"scenes/mesh.json/1/plastic", 0xd3fbbe89717db663ull},
    {"scenes/multi.json/0/matte", 0x41e860f3a282b5daull},
    {"scenes/multi.json/1/dented", 0xa9120b3e2cb31b79ull},
    {"scenes/multi.json/1/plastic", 0xd3fbbe89717db663ull},
    {"scenes/multi.json/2/plastic", 0xd3fbbe89717db663ull},
    {"scenes/multi.json/2/ufo", 0x3ec82abbe96c3656ull},
    {"scenes/multi.json/3/plastic", 0xd3fbbe89717db663ull},
    {"scenes/multi.json/3/threads", 0x9583cec6625a6b4aull},
    {"scenes/nail.json/0/metal", 0x9823f95a317ab5e8ull},
    {"scenes/nail.json/0/nail", 0x00b889e7fcb8fe1full},
    {"scenes/smooth.json/0/hills", 0x834d5de12923d04full},
    {"scenes/smooth.json/0/plastic", 0x42abe51f5d39bfebull},
    {"scenes/spikes.json/0/matte", 0x41e860f3a282b5daull},
    {"scenes/spikes.json/0/spikes", 0x0556fd13cee21db0ull},
    {"scenes/stress/amplitude-1e-7.json/0/d", 0x1d028e9107d59117ull},
    {"scenes/stress/amplitude-1e-7.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/amplitude-1e3.json/0/d", 0xcec3395df179b04full},
    {"scenes/stress/amplitude-1e3.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/cellnoise.json/0/d", 0x5f17c2b4949bc512ull},
    {"scenes/stress/cellnoise.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/divide-near-zero.json/0/d", 0xe621e94ffde206a1ull},
    {"scenes/stress/divide-near-zero.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/exp-overflow-raw.json/0/d", 0x4c691882a9327427ull},
    {"scenes/stress/exp-overflow-raw.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/exp-overflow.json/0/d", 0xe3a6d8939ba3ea09ull},
    {"scenes/stress/exp-overflow.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/fractal-12.json/0/d", 0x906bf7c6e0cbcc0cull},
    {"scenes/stress/fractal-12.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/frequency-1e3.json/0/d", 0xbe6b52feee31b30eull},
    {"scenes/stress/frequency-1e3.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/grazing.json/0/d", 0x20dcc64fac9e818dull},
    {"scenes/stress/grazing.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/if-else.json/0/d", 0x98a7109df29348afull},
    {"scenes/stress/if-else.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/nan.json/0/d", 0xd27241a418472f22ull},
    {"scenes/stress/nan.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/normalize-zero.json/0/d", 0x5806f0ddb4b4f85dull},
    {"scenes/stress/normalize-zero.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/offset-1e6.json/0/d", 0x040a697ea118af62ull},
    {"scenes/stress/offset-1e6.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/pow-fractional.json/0/d", 0xbb668290617ed1fdull},
    {"scenes/stress/pow-fractional.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/sawtooth.json/0/d", 0x23bbd112b321214aull},
    {"scenes/stress/sawtooth.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/scale-1e-5.json/0/d", 0x040a697ea118af62ull},
    {"scenes/stress/scale-1e-5.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/spikes-1e-4.json/0/d", 0xb62ef424a388aa3full},
    {"scenes/stress/spikes-1e-4.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/sqrt-log-near-zero.json/0/d", 0x853100e490906baaull},
    {"scenes/stress/sqrt-log-near-zero.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/stress/step.json/0/d", 0xf26b3425e02dbac5ull},
    {"scenes/stress/step.json/0/matte", 0x62e28f5df9c090caull},
    {"scenes/terrain.json/0/terrain", 0x7130276831047646ull},
    {"scenes/terrain.json/0/terrain_color", 0xf6d05ad4d50c2a66ull},
    {"scenes/ufo.json/0/ufo", 0x3ec82abbe96c3656ull},
    {"scenes/ufo.json/0/wood", 0xee19401458d37b3bull},
    {"scenes/wave-anim.json/0/matte", 0x3f73577f81a4fb76ull},
    {"scenes/wave-anim.json/0/wave_anim", 0xd53dc53c43e4e6b3ull},
    {"scenes/wave.json/0/matte", 0x3f73577f81a4fb76ull},
    {"scenes/wave.json/0/wave", 0x6bca6d5f48602fe2ull},
};

TEST(TapeGolden, TheCoverageShadersCompile) {
  for (const char* src : {kEveryBuiltin, kEveryLighting, kEveryLight}) {
    for (const CompileOptions& co : {CompileOptions{}, rich_options()}) {
      lang::Diagnostics d;
      EXPECT_TRUE(compile_shader("every.sl", src, lang::stock_library(), d, co)) << d.to_string();
    }
  }
}

TEST(TapeGolden, TheErrorCasesFailInTheLowering) {
  const char* kWant[] = {"pnoise periods must be constants",
                         "setcomp index must be a constant",
                         "",
                         "colour space 'xyz' is not supported",
                         "",
                         "pnoise periods must be constants"};
  static_assert(std::size(kWant) == std::size(kLoweringErrors));
  for (std::size_t i = 0; i < std::size(kLoweringErrors); ++i) {
    lang::Diagnostics d;
    bool ok = compile_shader("err.sl", kLoweringErrors[i], lang::stock_library(), d).has_value();
    EXPECT_EQ(ok, kWant[i][0] == 0) << kLoweringErrors[i] << "\n" << d.to_string();
    EXPECT_NE(d.to_string().find(kWant[i]), std::string::npos) << d.to_string();
  }
  CompileOptions given;
  given.params["c"] = ParamValue{{1, 2}, ""};
  lang::Diagnostics d;
  EXPECT_FALSE(compile_shader("err.sl", kLoweringErrors[4], lang::stock_library(), d, given));
  EXPECT_NE(d.to_string().find("parameter 'c' needs 3 values"), std::string::npos) << d.to_string();
}

TEST(TapeGolden, EveryShaderLowersToTheRecordedTape) {
  std::map<std::string, std::uint64_t> got = all_hashes();
  if (const char* p = std::getenv("RELIEF_PRINT_TAPE_HASHES"); p && std::strcmp(p, "1") == 0) {
    for (const auto& [name, h] : got)
      std::printf("    {\"%s\", 0x%016llxull},\n", name.c_str(),
                  static_cast<unsigned long long>(h));
  }
  EXPECT_EQ(got.size(), kGolden.size());
  for (const auto& [name, h] : got) {
    auto it = kGolden.find(name);
    if (it == kGolden.end()) {
      ADD_FAILURE() << name << ": no recorded hash";
      continue;
    }
    EXPECT_EQ(h, it->second) << name << ": the tape differs from the recorded one";
  }
}

}  // namespace
}  // namespace relief::shading

namespace relief::shading {
namespace {

/// Every field of a tape, in order: two tapes that differ anywhere differ here.
std::string exact_dump(const tape::Tape& t) {
  std::ostringstream o;
  for (const tape::Constant& c : t.constants) o << bits(c.d) << ' ';
  o << '|';
  for (const std::string& n : t.input_names) o << n << ' ';
  o << '|';
  for (const tape::Instr& i : t.code)
    o << static_cast<int>(i.op) << ',' << i.dst << ',' << i.a << ',' << i.b << ',' << i.c << ','
      << i.imm << ' ';
  o << '|' << t.num_regs;
  for (const auto& [name, regs] : t.outputs) {
    o << name;
    for (tape::Reg r : regs) o << ' ' << r;
  }
  return o.str();
}

std::string compile_exact(const std::string& source) {
  lang::Diagnostics d;
  auto sh = compile_shader("heap.sl", source, lang::stock_library(), d);
  EXPECT_TRUE(sh) << d.to_string();
  if (!sh) return {};
  return exact_dump(sh->full) + exact_dump(sh->bound) + exact_dump(sh->hit) + exact_dump(sh->shade);
}

// Workers compile each job's shaders themselves; the same source must give the
// same tape in every process, whatever the heap looked like before. Many
// variables live across branches and loops, so their phis and carries would
// come out in another order if the lowering walked them by address.
TEST(TapeGolden, TheTapeDoesNotDependOnTheHeap) {
  const std::string src = R"(
    displacement heap(float Km = 0.1) {
      float a = u, b = v, c = u * v, d = u + v, e = u - v, f = 2 * u, g = 3 * v;
      if (u > 0.5) { a = b + 1; c = d * 2; e = f - g; } else { b = a - 1; d = c * 3; g = e + f; }
      for (float i = 0; i < 3; i += 1) { a += b; c += d; e += f; g += a; }
      P += Km * (a + b + c + d + e + f + g) * normalize(N);
    })";
  const std::string first = compile_exact(src);
  for (int round = 0; round < 8; ++round) {
    // Allocations of assorted sizes between compilations move where the next
    // compilation's symbols land.
    std::vector<std::unique_ptr<char[]>> ballast;
    for (int i = 0; i < 200 * (round + 1); ++i)
      ballast.push_back(std::make_unique<char[]>(static_cast<std::size_t>(16 + (i * 37) % 300)));
    EXPECT_EQ(compile_exact(src), first) << "round " << round;
  }
}

}  // namespace
}  // namespace relief::shading
