// `relief shader check|eval|bounds`: a shader compiled on its own, evaluated
// at a point of a base shape (Dual) or bounded over a range of it.
#include "cli/shader_cmd.h"

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief::cli {
namespace {

namespace fs = std::filesystem;

struct Loaded {
  std::string source;
  lang::VirtualFiles includes;
};

bool load(const ShaderToolOptions& o, Loaded& l, std::ostream& err) {
  std::ifstream in(o.file, std::ios::binary);
  if (!in) {
    err << o.file << ": error: cannot read the file\n";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  l.source = ss.str();
  // A job ships its own headers: here, the *.h files beside the shader and in
  // every --include directory, on top of the stock library.
  std::vector<std::string> dirs = o.include_dirs;
  dirs.push_back(fs::path(o.file).parent_path().string());
  std::map<std::string, std::string> job;
  for (const std::string& d : dirs) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(d.empty() ? "." : d, ec)) {
      if (entry.path().extension() != ".h") continue;
      std::ifstream h(entry.path(), std::ios::binary);
      std::ostringstream hs;
      hs << h.rdbuf();
      job.emplace(entry.path().filename().string(), hs.str());
    }
  }
  l.includes = lang::stock_library();
  for (auto& [name, text] : job) l.includes.emplace(name, text);  // stock headers win
  return true;
}

bool parse_params(const ShaderToolOptions& o, shading::CompileOptions& co, std::ostream& err) {
  for (const std::string& p : o.params) {
    auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0) {
      err << "error: --param wants NAME=VALUE, got '" << p << "'\n";
      return false;
    }
    shading::ParamValue v;
    std::string val = p.substr(eq + 1);
    std::stringstream ss(val);
    std::string item;
    bool numeric = true;
    while (std::getline(ss, item, ',')) {
      char* end = nullptr;
      double d = std::strtod(item.c_str(), &end);
      if (end == item.c_str() || *end != '\0') {
        numeric = false;
        break;
      }
      v.v.push_back(d);
    }
    if (!numeric) {
      v.v.clear();
      v.text = val;
    }
    co.params[p.substr(0, eq)] = v;
  }
  return true;
}

bool make_shape(const ShaderToolOptions& o, geo::ShapeParams& s, std::ostream& err) {
  if (!geo::parse_shape_type(o.shape, s.type)) {
    err << "error: --shape must be patch, sphere, disk or cylinder, not '" << o.shape << "'\n";
    return false;
  }
  s.radius = o.radius;
  s.zmin = o.zmin;
  s.zmax = o.zmax;
  s.height = o.height;
  s.thetamax = o.thetamax;
  return true;
}

std::optional<shading::CompiledShader> compile(const ShaderToolOptions& o, std::ostream& err) {
  Loaded l;
  if (!load(o, l, err)) return std::nullopt;
  shading::CompileOptions co;
  if (!parse_params(o, co, err)) return std::nullopt;
  lang::Diagnostics diags;
  auto shader = shading::compile_shader(o.file, l.source, l.includes, diags, co);
  std::string text = diags.to_string();
  if (!text.empty()) err << text;
  return shader;
}

bool parse_range(const std::string& s, double& a, double& b) {
  auto c = s.find(':');
  char* e1 = nullptr;
  char* e2 = nullptr;
  if (c == std::string::npos) {
    a = b = std::strtod(s.c_str(), &e1);
    return e1 != s.c_str() && *e1 == '\0';
  }
  std::string x = s.substr(0, c), y = s.substr(c + 1);
  a = std::strtod(x.c_str(), &e1);
  b = std::strtod(y.c_str(), &e2);
  return e1 != x.c_str() && *e1 == '\0' && e2 != y.c_str() && *e2 == '\0' && a <= b;
}

template <class T>
nlohmann::json bounds_in(const shading::CompiledShader& sh, const geo::ShapeParams& shape,
                         double u0, double u1, double v0, double v1) {
  tape::EvalOptions eo;
  eo.shader_name = sh.name;
  tape::Evaluator<T> ev(sh.bound, eo);
  SymbolScope<T> symbols;  // the surface's symbols stay its own
  T u = parameter<T>(u0, u1, 0), v = parameter<T>(v0, v1, 1);
  geo::SurfacePoint<T> sp = geo::evaluate(shape, u, v);
  geo::bind_globals(ev, sp, u, v, {0, 0, 0});
  symbols.inputs_ready();
  ev.run();
  const std::vector<tape::Reg>& P = *sh.bound.find_output("P");
  nlohmann::json mn = nlohmann::json::array(), mx = nlohmann::json::array();
  bool disc = false, nan = false;
  for (tape::Reg r : P) {
    Interval iv = range_of(ev.reg(r));
    mn.push_back(iv.lo);
    mx.push_back(iv.hi);
    disc |= iv.discontinuous();
    nan |= iv.maybe_nan();
  }
  return {{"P", {{"min", mn}, {"max", mx}}},
          {"discontinuous", disc},
          {"maybe_nan", nan},
          {"tape_length", sh.bound.length()},
          {"ops", ev.ops()}};
}

/// A triple output's value after a Dual run.
Vec3<double> value_of(const tape::Evaluator<Dual>& ev, const std::vector<tape::Reg>& regs) {
  return {ev.reg(regs[0]).v, ev.reg(regs[1]).v, ev.reg(regs[2]).v};
}

std::string fmt_vec(const nlohmann::json& a) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << a[0].get<double>() << ", " << a[1].get<double>() << ", " << a[2].get<double>() << ")";
  return s.str();
}

}  // namespace

int shader_check(const ShaderToolOptions& o, std::ostream& out, std::ostream& err) {
  auto sh = compile(o, err);
  if (!sh) return 1;
  static const char* kKinds[] = {"displacement", "surface", "light"};
  out << o.file << ": ok: " << kKinds[static_cast<int>(sh->kind)] << " " << sh->name
      << "; tape lengths: full " << sh->full.length() << ", bound (P) " << sh->bound.length()
      << ", hit (P, N) " << sh->hit.length() << ", shade (Ci, Oi) " << sh->shade.length() << "\n";
  return 0;
}

int shader_eval(const ShaderToolOptions& o, std::ostream& out, std::ostream& err) {
  geo::ShapeParams shape;
  if (!make_shape(o, shape, err)) return 2;
  double u, v, tmp;
  if (!parse_range(o.u, u, tmp) || !parse_range(o.v, v, tmp)) {
    err << "error: --u and --v want numbers\n";
    return 2;
  }
  auto sh = compile(o, err);
  if (!sh) return 1;
  if (sh->kind != lang::ShaderKind::kDisplacement) {
    err << o.file << ": error: eval needs a displacement shader\n";
    return 1;
  }
  try {
    tape::EvalOptions eo;
    eo.shader_name = sh->name;
    tape::Evaluator<Dual> ev(sh->hit, eo);
    Dual du = Dual::variable(u, 0), dv = Dual::variable(v, 1);
    geo::SurfacePoint<Dual> sp = geo::evaluate(shape, du, dv);
    geo::bind_globals(ev, sp, du, dv, {0, 0, 0});
    ev.run();
    Vec3<double> p = value_of(ev, *sh->hit.find_output("P"));
    Vec3<double> n = value_of(ev, *sh->hit.find_output("N"));
    double len = length(n);
    if (len > 0) n = n / len;
    nlohmann::json j = {{"P", {p.x, p.y, p.z}}, {"N", {n.x, n.y, n.z}}};
    if (o.json) {
      out << j.dump() << "\n";
    } else {
      out << "P = " << fmt_vec(j["P"]) << "\nN = " << fmt_vec(j["N"]) << "\n";
    }
  } catch (const tape::EvalError& e) {
    err << o.file << ": error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int shader_bounds(const ShaderToolOptions& o, std::ostream& out, std::ostream& err) {
  geo::ShapeParams shape;
  if (!make_shape(o, shape, err)) return 2;
  double u0, u1, v0, v1;
  if (!parse_range(o.u, u0, u1) || !parse_range(o.v, v0, v1)) {
    err << "error: --u and --v want U0:U1 with U0 <= U1\n";
    return 2;
  }
  if (o.domain != "affine" && o.domain != "reduced-affine" && o.domain != "interval") {
    err << "error: --domain must be affine, reduced-affine or interval\n";
    return 2;
  }
  auto sh = compile(o, err);
  if (!sh) return 1;
  if (sh->kind != lang::ShaderKind::kDisplacement) {
    err << o.file << ": error: bounds needs a displacement shader\n";
    return 1;
  }
  try {
    nlohmann::json j = o.domain == "affine" ? bounds_in<Affine>(*sh, shape, u0, u1, v0, v1)
                       : o.domain == "interval"
                           ? bounds_in<Interval>(*sh, shape, u0, u1, v0, v1)
                           : bounds_in<ReducedAffine>(*sh, shape, u0, u1, v0, v1);
    if (o.json) {
      out << j.dump() << "\n";
    } else {
      out << "P min " << fmt_vec(j["P"]["min"]) << "\nP max " << fmt_vec(j["P"]["max"])
          << "\ndiscontinuous " << j["discontinuous"] << ", maybe_nan " << j["maybe_nan"]
          << ", tape length " << j["tape_length"] << ", ops " << j["ops"] << "\n";
    }
  } catch (const tape::EvalError& e) {
    err << o.file << ": error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace relief::cli
