// Compiling a scene's shader references (scene_shaders.h): the front end
// first, for the checks the lowering must never see fail (the slot's kind,
// the parameters' names and types), then the compile itself, then a probe
// of the compiled shader under the instruction budget.
#include "proto/scene_shaders.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <optional>

#include "shaders/lang/frontend.h"
#include "shaders/lang/stock_library.h"
#include "shaders/tape/eval.h"

namespace relief::scene {
namespace {

/// The shader slots of an object, in the order check_shaders reports them.
enum class Slot { kDisplacement, kSurface };
constexpr Slot kSlots[] = {Slot::kDisplacement, Slot::kSurface};

const char* slot_name(Slot slot) {
  return slot == Slot::kDisplacement ? "displacement" : "surface";
}

lang::ShaderKind slot_kind(Slot slot) {
  return slot == Slot::kDisplacement ? lang::ShaderKind::kDisplacement : lang::ShaderKind::kSurface;
}

/// The lights a surface shader sees: ambient ones are folded into `ambient`.
int non_ambient_lights(const Scene& s) {
  int lights = 0;
  for (const Light& l : s.lights) lights += l.type != "ambient";
  return lights;
}

/// The error check_shaders reports for the object at `path`: the first
/// error diagnostic's position, or the whole text when there is none.
ShaderError shader_error(std::string path, const ShaderCompileError& e) {
  ShaderError err;
  err.path = std::move(path) + e.where;
  err.text = e.what();
  if (const lang::Diagnostic* d = e.diagnostics.first_error()) {
    err.file = d->file;
    err.message = d->message;
    err.line = static_cast<int>(d->line);
    err.column = static_cast<int>(d->column);
  } else {
    err.message = e.what();
  }
  return err;
}

// ---- kinds and parameters ----

/// What a scene's parameter value is, in words, for messages.
std::string value_kind(const Param& v) {
  if (v.v.empty()) return "a string";
  return v.v.size() == 1 ? "a number" : std::to_string(v.v.size()) + " numbers";
}

/// Why `v` cannot be the value of a parameter of type `t`; empty when it can.
/// A triple takes one number too (it is broadcast, as RSL does).
std::string param_mismatch(lang::Type t, const Param& v) {
  const bool number = v.v.size() == 1, triple = v.v.size() == 3, text = v.v.empty();
  std::string want;
  if (t == lang::Type::kFloat && !number) {
    want = "a number";
  } else if (lang::is_triple(t) && !number && !triple) {
    want = "3 numbers (or one, for all three)";
  } else if (t == lang::Type::kString && !text) {
    want = "a string";
  } else if (t != lang::Type::kFloat && !lang::is_triple(t) && t != lang::Type::kString) {
    return "parameters of type " + std::string(lang::type_name(t)) + " cannot be set from a scene";
  }
  if (want.empty()) return "";
  return "is a " + std::string(lang::type_name(t)) + ": give " + want + ", not " + value_kind(v);
}

/// The same for an array parameter: every element's numbers, one after
/// another (a JSON array of numbers, or of 3-number arrays for triples).
std::string array_param_mismatch(const lang::ParamInfo& p, const Param& v) {
  const std::string type =
      std::string(lang::type_name(p.type)) + "[" + std::to_string(p.array_size) + "]";
  if (p.type == lang::Type::kString) return "is a " + type + ": string arrays cannot be set";
  const std::size_t w = lang::is_triple(p.type) ? 3 : 1, n = std::size_t(p.array_size);
  if (v.v.size() == n * w) return "";
  return "is a " + type + ": give " + std::to_string(n) +
         (w == 3 ? " arrays of 3 numbers" : " numbers") + ", not " + value_kind(v);
}

/// The slot's kind, and every parameter of `ref` against the shader's
/// declarations: a ShaderCompileError naming the bad value otherwise.
void check_kind_and_params(const lang::CheckedProgram& prog, const ShaderRef& ref,
                           lang::ShaderKind slot) {
  const lang::ShaderInfo& info = prog.info;
  lang::Diagnostics d;
  if (info.kind != slot) {
    d.error(prog.sources, prog.shader().loc,
            "'" + info.name + "' is a " + std::string(lang::shader_kind_name(info.kind)) +
                " shader; the " + std::string(lang::shader_kind_name(slot)) + " slot takes a " +
                std::string(lang::shader_kind_name(slot)) + " shader");
    throw ShaderCompileError(d, ".shader");
  }
  for (const auto& [name, value] : ref.params) {
    const lang::ParamInfo* p = info.find_param(name);
    if (!p) {
      std::string known;
      for (const lang::ParamInfo& q : info.params) known += (known.empty() ? "" : ", ") + q.name;
      d.error(prog.sources, prog.shader().loc,
              "shader '" + info.name + "' has no parameter '" + name +
                  "' (its parameters: " + (known.empty() ? "none" : known) + ")");
      throw ShaderCompileError(d, ".params." + name);
    }
    const std::string why =
        p->array_size >= 0 ? array_param_mismatch(*p, value) : param_mismatch(p->type, value);
    if (!why.empty()) {
      d.error(prog.sources, p->decl->loc, "parameter '" + name + "' " + why);
      throw ShaderCompileError(d, ".params." + name);
    }
  }
}

// ---- the probe ----

/// The (u, v) points the probe evaluates a shader at: the centre, two
/// corners and two points off the diagonals.
constexpr std::array<std::array<double, 2>, 5> kProbePoints{
    {{0.5, 0.5}, {0.0, 0.0}, {1.0, 1.0}, {0.25, 0.75}, {0.8, 0.3}}};
/// The probe's filter widths du, dv.
constexpr double kProbeWidth = 1.0 / 16;

/// Whether `sh` runs within the budget at every probe point (in double,
/// every output). Inputs a shader reads are set to a plausible surface
/// point: P on the unit square, N up, the eye above, one white light.
/// An array index out of bounds at a probe point is not a runaway loop:
/// `index_error` gets the evaluator's message for it.
bool probe_ok(const shading::CompiledShader& sh, int lights, std::array<double, 2>* where,
              std::string* index_error = nullptr) {
  tape::EvalOptions eo;
  eo.shader_name = sh.name;
  tape::Evaluator<double> ev(sh.full, eo);
  for (const auto& [u, v] : kProbePoints) {
    auto set3 = [&](const std::string& name, double x, double y, double z) {
      ev.set_input(shading::component_name(name, 0), x);
      ev.set_input(shading::component_name(name, 1), y);
      ev.set_input(shading::component_name(name, 2), z);
    };
    for (const char* n : {"u", "s"}) ev.set_input(n, u);
    for (const char* n : {"v", "t"}) ev.set_input(n, v);
    for (const char* n : {"du", "dv"}) ev.set_input(n, kProbeWidth);
    set3("P", u, v, 0);
    set3("N", 0, 0, 1);
    set3("Ng", 0, 0, 1);
    set3("I", u, v, -1);
    set3("E", 0, 0, 1);
    set3("Cs", 1, 1, 1);
    set3("Os", 1, 1, 1);
    set3("ambient", 0, 0, 0);
    for (int i = 0; i < lights; ++i) {
      set3("L" + std::to_string(i), 0, 0, 1);
      set3("Cl" + std::to_string(i), 1, 1, 1);
    }
    const tape::EvalStatus status = ev.try_run();
    if (status != tape::EvalStatus::kOk) {
      if (where) *where = {u, v};
      if (index_error && status == tape::EvalStatus::kIndexOutOfBounds) {
        *index_error = ev.stop_message();
      }
      return false;
    }
  }
  return true;
}

/// The loops of the main file (where the scene's text is), innermost first:
/// a loop nested in another comes before it.
void collect_loops(const lang::Stmt* s, int depth,
                   std::vector<std::pair<int, const lang::Stmt*>>& out) {
  if (!s) return;
  using lang::StmtKind;
  if (s->kind == StmtKind::kWhile || s->kind == StmtKind::kFor) out.push_back({depth, s});
  for (const auto& c : s->stmts) collect_loops(c.get(), depth + 1, out);
  collect_loops(s->then_stmt.get(), depth + 1, out);
  collect_loops(s->else_stmt.get(), depth + 1, out);
  collect_loops(s->init.get(), depth + 1, out);
  collect_loops(s->body.get(), depth + 1, out);
}

/// The loop that runs away in `prog` (compiled with `co`): the first loop,
/// innermost first, whose body made to start with `break;` lets the probe
/// finish. The first loop of the source when none alone does; nullptr when
/// the source has none in its own file (the loop is in an include).
const lang::Stmt* runaway_loop(const lang::CheckedProgram& prog, const std::string& file,
                               const std::string& source, const lang::VirtualFiles& includes,
                               const shading::CompileOptions& co) {
  std::vector<std::pair<int, const lang::Stmt*>> loops;
  collect_loops(prog.shader().body.get(), 0, loops);
  for (const lang::FunctionDecl* f : prog.info.functions) collect_loops(f->body.get(), 0, loops);
  std::erase_if(loops,
                [&](const auto& l) { return prog.sources.name(l.second->loc.file) != file; });
  if (loops.empty()) return nullptr;
  std::vector<std::pair<int, const lang::Stmt*>> by_depth = loops;
  std::stable_sort(by_depth.begin(), by_depth.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (const auto& [depth, loop] : by_depth) {
    const lang::Stmt* body = loop->body.get();
    if (!body || body->kind != lang::StmtKind::kBlock) continue;
    const std::size_t at = body->loc.offset;
    if (at >= source.size() || source[at] != '{') continue;
    std::string cut = source;
    cut.insert(at + 1, " break; ");
    lang::Diagnostics d;
    auto sh = shading::compile_shader(file, cut, includes, d, co);
    if (sh && probe_ok(*sh, co.lights, nullptr)) return loop;
  }
  const auto first = std::min_element(loops.begin(), loops.end(), [](const auto& a, const auto& b) {
    return a.second->loc.offset < b.second->loc.offset;
  });
  return first->second;
}

/// Room for a double in "%a" form and a comma.
constexpr std::size_t kHexDoubleChars = 40;

/// What makes two references probe alike: the slot, the shader's text and
/// the parameter values (the object's transform aside).
std::string probe_key(const std::string& source, const ShaderRef& ref, lang::ShaderKind slot,
                      int lights) {
  std::string key = std::string(lang::shader_kind_name(slot)) + "|" + std::to_string(lights) + "|";
  for (const auto* values : {&ref.params, &ref.attributes}) {
    for (const auto& [k, v] : *values) {
      key += k + "=" + v.text + ":";
      for (double x : v.v) {
        char exact[kHexDoubleChars];  // every bit: close values must not share a key
        std::snprintf(exact, sizeof exact, "%a,", x);
        key += exact;
      }
      key += ";";
    }
    key += "|";
  }
  return key + "|" + source;
}

std::string fmt_point(const std::array<double, 2>& uv) {
  return "u=" + std::to_string(uv[0]) + ", v=" + std::to_string(uv[1]);
}

}  // namespace

std::uint64_t instruction_budget() { return tape::EvalOptions{}.instruction_budget; }

shading::CompiledShader compile_ref(const Scene& s, const ShaderRef& ref, const char* fallback,
                                    int lights, const Matrix4& to_object, lang::ShaderKind slot,
                                    std::set<std::string>* probed) {
  shading::CompileOptions co;
  co.lights = lights;
  co.unit_normal = true;  // every base shape binds a unit N
  co.time = s.time;
  for (const auto& [k, v] : ref.params) co.params[k] = shading::ParamValue{v.v, v.text};
  for (const auto& [k, v] : ref.attributes) co.attributes[k] = shading::ParamValue{v.v, v.text};
  co.to_space["object"] = to_object;
  co.to_space["shader"] = to_object;
  co.textures = s.texture_resolver;
  std::string file = "builtin.sl", source = fallback;
  lang::VirtualFiles includes = lang::stock_library();
  if (!ref.shader.empty()) {
    auto it = s.shaders.find(ref.shader);
    if (it == s.shaders.end()) {
      lang::Diagnostics d;
      d.add({lang::Severity::kError, "", 1, 1, "unknown shader '" + ref.shader + "'", ""});
      throw ShaderCompileError(d, ".shader");
    }
    file = it->second.file;
    source = it->second.source;
    lang::VirtualFiles job(it->second.includes.begin(), it->second.includes.end());
    includes = lang::include_set(job);
  }
  lang::Diagnostics d;
  // The front end alone first: the lowering trusts kinds and parameter
  // types, so they are checked before it runs.
  auto prog = lang::compile_frontend(file, source, includes, d);
  if (!prog) throw ShaderCompileError(d);
  check_kind_and_params(*prog, ref, slot);
  auto sh = shading::compile_shader(file, source, includes, d, co);
  if (!sh) throw ShaderCompileError(d);
  std::string key = probe_key(source, ref, slot, lights);
  for (const auto& [name, text] : includes) key += "|" + name + "|" + text;
  if (probed && !probed->insert(key).second) return *sh;
  std::array<double, 2> where{};
  std::string index_error;
  if (!probe_ok(*sh, lights, &where, &index_error)) {
    if (!index_error.empty()) {
      lang::Diagnostics pd;
      pd.error(prog->sources, prog->shader().loc, index_error + " at " + fmt_point(where));
      throw ShaderCompileError(pd);
    }
    const lang::Stmt* loop = runaway_loop(*prog, file, source, includes, co);
    lang::Diagnostics pd;
    pd.error(prog->sources, loop ? loop->loc : prog->shader().loc,
             "'" + prog->info.name + "' runs past the instruction budget of " +
                 std::to_string(instruction_budget()) + " at " + fmt_point(where) +
                 (loop ? " in this loop" : "") + " (a runaway loop?)");
    throw ShaderCompileError(pd);
  }
  return *sh;
}

std::vector<ShaderError> check_shaders(const Scene& s) {
  std::vector<ShaderError> out;
  const int lights = non_ambient_lights(s);
  std::set<std::string> probed;
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const Object& o = s.objects[i];
    Matrix4 to_object = inverse4(o.transform.matrix());
    for (Slot slot : kSlots) {
      const ShaderRef& ref = slot == Slot::kDisplacement ? o.displacement : o.surface;
      if (ref.shader.empty()) continue;
      try {
        compile_ref(s, ref, "", slot == Slot::kDisplacement ? 0 : lights, to_object,
                    slot_kind(slot), &probed);
      } catch (const ShaderCompileError& e) {
        out.push_back(shader_error("objects[" + std::to_string(i) + "]." + slot_name(slot), e));
      }
    }
  }
  return out;
}

}  // namespace relief::scene
