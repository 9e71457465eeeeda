#include "proto/scene.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace relief::scene {

using nlohmann::json;

std::array<double, 16> Transform::matrix() const {
  // R from axis-angle (Rodrigues), then M = T * R * S.
  double ang = rotate[0] * M_PI / 180.0;
  double ax = rotate[1], ay = rotate[2], az = rotate[3];
  double n = std::sqrt(ax * ax + ay * ay + az * az);
  if (n == 0) {
    ax = 0;
    ay = 0;
    az = 1;
    ang = 0;
  } else {
    ax /= n;
    ay /= n;
    az /= n;
  }
  double c = std::cos(ang), s = std::sin(ang), t = 1 - c;
  double r[3][3] = {{t * ax * ax + c, t * ax * ay - s * az, t * ax * az + s * ay},
                    {t * ax * ay + s * az, t * ay * ay + c, t * ay * az - s * ax},
                    {t * ax * az - s * ay, t * ay * az + s * ax, t * az * az + c}};
  std::array<double, 16> m{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[i * 4 + j] = r[i][j] * scale[j];
    m[i * 4 + 3] = translate[i];
  }
  m[15] = 1;
  return m;
}

namespace {

/// Reads fields of one JSON object, recording errors under its path, and
/// flagging keys nobody asked for (a typo must not pass silently).
class Reader {
 public:
  Reader(const json& j, std::string path, std::vector<Error>& errors)
      : j_(j), path_(std::move(path)), errors_(errors) {
    if (!j_.is_object()) error("", "must be an object");
  }
  ~Reader() {
    if (!j_.is_object()) return;
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (!used_.count(it.key())) error(it.key(), "unknown field");
    }
  }
  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  void error(const std::string& key, const std::string& msg) {
    errors_.push_back({key.empty() ? path_ : at(key), msg});
  }
  const json* get(const std::string& key) {
    used_.insert(key);
    if (!j_.is_object()) return nullptr;
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  bool has(const std::string& key) { return get(key) != nullptr; }
  void number(const std::string& key, double& out, double lo, double hi, bool lo_open = false) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_number()) return error(key, "must be a number");
    double x = v->get<double>();
    if (!std::isfinite(x)) return error(key, "must be finite");
    if (lo_open ? !(x > lo) : !(x >= lo)) {
      return error(key, std::string("must be ") + (lo_open ? "> " : ">= ") + fmt(lo));
    }
    if (!(x <= hi)) return error(key, "must be <= " + fmt(hi));
    out = x;
  }
  void integer(const std::string& key, int& out, int lo, int hi) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_number_integer()) return error(key, "must be an integer");
    long long x = v->get<long long>();
    if (x < lo) return error(key, "must be >= " + std::to_string(lo));
    if (x > hi) return error(key, "must be <= " + std::to_string(hi) + " (limit)");
    out = static_cast<int>(x);
  }
  void boolean(const std::string& key, bool& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_boolean()) return error(key, "must be true or false");
    out = v->get<bool>();
  }
  void string(const std::string& key, std::string& out, const std::set<std::string>& allowed = {}) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_string()) return error(key, "must be a string");
    std::string s = v->get<std::string>();
    if (!allowed.empty() && !allowed.count(s)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      return error(key, "must be one of " + list + ", not '" + s + "'");
    }
    out = s;
  }
  void vec3(const std::string& key, Vec3& out) {
    const json* v = get(key);
    if (v) vec3_of(*v, at(key), out);
  }
  bool vec3_of(const json& v, const std::string& path, Vec3& out) {
    if (!v.is_array() || v.size() != 3) {
      errors_.push_back({path, "must be an array of 3 numbers"});
      return false;
    }
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
        errors_.push_back({path + "[" + std::to_string(i) + "]", "must be a finite number"});
        return false;
      }
      out[i] = v[i].get<double>();
    }
    return true;
  }
  void required(const std::string& key) {
    if (!has(key)) error(key, "is required");
  }

 private:
  static std::string fmt(double x) {
    std::ostringstream s;
    s << x;
    return s.str();
  }
  const json& j_;
  std::string path_;
  std::vector<Error>& errors_;
  std::set<std::string> used_;
};

std::string index(const std::string& base, std::size_t i) {
  return base + "[" + std::to_string(i) + "]";
}

void read_shader_ref(const json& j, const std::string& path, ShaderRef& ref,
                     std::vector<Error>& errors) {
  Reader r(j, path, errors);
  r.required("shader");
  r.string("shader", ref.shader);
  if (const json* p = r.get("params")) {
    if (!p->is_object()) {
      errors.push_back({r.at("params"), "must be an object"});
      return;
    }
    for (auto it = p->begin(); it != p->end(); ++it) {
      Param v;
      std::string pp = r.at("params") + "." + it.key();
      if (it->is_number()) {
        v.v = {it->get<double>()};
      } else if (it->is_string()) {
        v.text = it->get<std::string>();
      } else if (it->is_array() && it->size() == 3) {
        Vec3 x;
        if (!r.vec3_of(*it, pp, x)) continue;
        v.v = {x[0], x[1], x[2]};
      } else {
        errors.push_back({pp, "must be a number, a string or an array of 3 numbers"});
        continue;
      }
      if (!v.v.empty() && !std::isfinite(v.v[0])) {
        errors.push_back({pp, "must be finite"});
        continue;
      }
      ref.params[it.key()] = v;
    }
  }
}

}  // namespace

std::optional<Scene> parse_scene(const std::string& text, const std::string& base_dir,
                                 std::vector<Error>& errors, const Limits& lim) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    errors.push_back({"", std::string("malformed JSON: ") + e.what()});
    return std::nullopt;
  }
  Scene s;
  std::size_t before = errors.size();
  {
    Reader top(j, "", errors);
    top.required("camera");
    top.required("objects");
    if (const json* c = top.get("camera")) {
      Reader r(*c, "camera", errors);
      r.vec3("eye", s.camera.eye);
      r.vec3("look_at", s.camera.look_at);
      r.vec3("up", s.camera.up);
      r.number("fov_deg", s.camera.fov_deg, 0, 179, true);
      r.integer("width", s.camera.width, 1, lim.max_resolution);
      r.integer("height", s.camera.height, 1, lim.max_resolution);
      r.integer("spp", s.camera.spp, 1, lim.max_spp);
      if (static_cast<long>(s.camera.width) * s.camera.height > lim.max_pixels) {
        r.error("width", "width x height is over the limit of " + std::to_string(lim.max_pixels) +
                             " pixels");
      }
      Vec3 f{s.camera.look_at[0] - s.camera.eye[0], s.camera.look_at[1] - s.camera.eye[1],
             s.camera.look_at[2] - s.camera.eye[2]};
      if (f[0] == 0 && f[1] == 0 && f[2] == 0) r.error("look_at", "must differ from eye");
      Vec3& u = s.camera.up;
      double cx = f[1] * u[2] - f[2] * u[1], cy = f[2] * u[0] - f[0] * u[2],
             cz = f[0] * u[1] - f[1] * u[0];
      if (cx == 0 && cy == 0 && cz == 0)
        r.error("up", "must not be parallel to the view direction");
    }
    if (const json* rj = top.get("render")) {
      Reader r(*rj, "render", errors);
      r.number("tolerance_px", s.render.tolerance_px, 0, 1e6, true);
      r.string("bounds", s.render.bounds, {"affine", "reduced-affine", "interval"});
      r.string("geometry", s.render.geometry, {"direct", "tessellate"});
      r.integer("tessellation", s.render.tessellation, 1, 8192);
      if (const json* cb = r.get("cache_bytes")) {
        if (cb->is_string() && cb->get<std::string>() == "unlimited") {
          s.render.cache_bytes = -1;
        } else if (cb->is_number_integer() && cb->get<long long>() >= 0) {
          s.render.cache_bytes = cb->get<long long>();
        } else {
          r.error("cache_bytes", "must be a byte count >= 0 or \"unlimited\"");
        }
      }
      r.string("cache_policy", s.render.cache_policy, {"paper", "clock"});
      r.string("ray_order", s.render.ray_order, {"scanline", "morton", "hilbert"});
      r.integer("tile", s.render.tile, lim.min_tile, lim.max_tile);
      r.boolean("shadows", s.render.shadows);
    }
    if (const json* sh = top.get("shaders")) {
      if (!sh->is_object()) {
        errors.push_back({"shaders", "must be an object"});
      } else {
        for (auto it = sh->begin(); it != sh->end(); ++it) {
          std::string path = "shaders." + it.key();
          Reader r(*it, path, errors);
          ShaderSource src;
          src.name = it.key();
          std::string file;
          r.string("path", file);
          r.string("source", src.source);
          bool has_path = r.has("path"), has_source = r.has("source");
          if (has_path == has_source) {
            r.error("", "needs exactly one of \"path\" and \"source\"");
            continue;
          }
          if (has_path) {
            if (base_dir.empty()) {
              r.error("path", "is not allowed here: a job carries every shader as \"source\"");
              continue;
            }
            std::filesystem::path p = std::filesystem::path(base_dir) / file;
            std::error_code ec;
            auto size = std::filesystem::file_size(p, ec);
            if (ec) {
              r.error("path", "cannot read '" + p.string() + "'");
              continue;
            }
            if (size > lim.max_shader_bytes) {
              r.error("path", "shader file is over the limit of " +
                                  std::to_string(lim.max_shader_bytes) + " bytes");
              continue;
            }
            std::ifstream in(p, std::ios::binary);
            std::ostringstream ss;
            ss << in.rdbuf();
            src.source = ss.str();
            src.file = p.string();
          } else {
            if (src.source.size() > lim.max_shader_bytes) {
              r.error("source",
                      "is over the limit of " + std::to_string(lim.max_shader_bytes) + " bytes");
              continue;
            }
            src.file = it.key() + ".sl";
          }
          s.shaders[src.name] = src;
        }
      }
    }
    if (const json* lj = top.get("lights")) {
      if (!lj->is_array()) {
        errors.push_back({"lights", "must be an array"});
      } else if (static_cast<int>(lj->size()) > lim.max_lights) {
        errors.push_back({"lights", "more than " + std::to_string(lim.max_lights) + " lights"});
      } else {
        for (std::size_t i = 0; i < lj->size(); ++i) {
          Reader r((*lj)[i], index("lights", i), errors);
          Light l;
          r.required("type");
          r.string("type", l.type, {"distant", "point", "ambient"});
          r.vec3("from", l.from);
          r.vec3("to", l.to);
          r.number("intensity", l.intensity, 0, 1e30);
          r.vec3("color", l.color);
          if (l.type == "distant" && l.from == l.to) r.error("to", "must differ from from");
          s.lights.push_back(l);
        }
      }
    }
    if (const json* oj = top.get("objects")) {
      if (!oj->is_array()) {
        errors.push_back({"objects", "must be an array"});
      } else if (static_cast<int>(oj->size()) > lim.max_objects) {
        errors.push_back({"objects", "more than " + std::to_string(lim.max_objects) + " objects"});
      } else {
        for (std::size_t i = 0; i < oj->size(); ++i) {
          std::string op = index("objects", i);
          Reader r((*oj)[i], op, errors);
          Object o;
          r.string("name", o.name);
          r.required("shape");
          if (const json* sj = r.get("shape")) {
            Reader sr(*sj, op + ".shape", errors);
            sr.required("type");
            sr.string("type", o.shape.type, {"patch", "sphere", "disk", "cylinder"});
            const std::string& t = o.shape.type;
            if (t == "patch") {
              sr.required("P");
              if (const json* pj = sr.get("P")) {
                if (!pj->is_array() || pj->size() != 4) {
                  sr.error("P",
                           "must be an array of 4 points, in the order (0,0) (1,0) (0,1) (1,1)");
                } else {
                  for (int k = 0; k < 4; ++k)
                    sr.vec3_of((*pj)[k], index(sr.at("P"), k), o.shape.P[k]);
                }
              }
            }
            if (t == "sphere" || t == "disk" || t == "cylinder") {
              sr.number("radius", o.shape.radius, 0, 1e30, true);
              sr.number("thetamax", o.shape.thetamax, 0, 360, true);
            }
            if (t == "sphere" || t == "cylinder") {
              o.shape.zmin = -o.shape.radius;
              o.shape.zmax = o.shape.radius;
              sr.number("zmin", o.shape.zmin, -1e30, 1e30);
              sr.number("zmax", o.shape.zmax, -1e30, 1e30);
              if (!(o.shape.zmin < o.shape.zmax)) sr.error("zmax", "must be > zmin");
            }
            if (t == "disk") sr.number("height", o.shape.height, -1e30, 1e30);
          }
          if (const json* tj = r.get("transform")) {
            Reader tr(*tj, op + ".transform", errors);
            tr.vec3("translate", o.transform.translate);
            tr.vec3("scale", o.transform.scale);
            for (int k = 0; k < 3; ++k) {
              if (o.transform.scale[k] == 0) tr.error("scale", "must not be 0");
            }
            if (const json* rot = tr.get("rotate")) {
              if (!rot->is_array() || rot->size() != 4) {
                tr.error("rotate", "must be [degrees, axis x, axis y, axis z]");
              } else {
                for (int k = 0; k < 4; ++k) {
                  if (!(*rot)[k].is_number()) {
                    tr.error("rotate", "must be [degrees, axis x, axis y, axis z]");
                    break;
                  }
                  o.transform.rotate[k] = (*rot)[k].get<double>();
                }
              }
            }
          }
          for (const char* kind : {"displacement", "surface"}) {
            if (const json* dj = r.get(kind)) {
              ShaderRef& ref = std::string(kind) == "surface" ? o.surface : o.displacement;
              read_shader_ref(*dj, op + "." + kind, ref, errors);
              if (!ref.shader.empty() && !s.shaders.count(ref.shader)) {
                errors.push_back({op + "." + kind + ".shader",
                                  "unknown shader '" + ref.shader + "' (not in \"shaders\")"});
              }
            }
          }
          s.objects.push_back(o);
        }
      }
    }
    if (const json* outj = top.get("outputs")) {
      static const std::set<std::string> kOut = {"rgba", "z", "n", "cost"};
      if (!outj->is_array()) {
        errors.push_back({"outputs", "must be an array"});
      } else {
        s.outputs.clear();
        for (std::size_t i = 0; i < outj->size(); ++i) {
          const json& v = (*outj)[i];
          if (!v.is_string() || !kOut.count(v.get<std::string>())) {
            errors.push_back({index("outputs", i), "must be one of rgba, z, n, cost"});
            continue;
          }
          s.outputs.push_back(v.get<std::string>());
        }
      }
    }
  }
  if (errors.size() != before) return std::nullopt;
  return s;
}

bool read_scene_file(const std::string& path, std::string& text, std::string& base_dir,
                     std::vector<Error>& errors) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    errors.push_back({"", "cannot read '" + path + "'"});
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  text = ss.str();
  base_dir = std::filesystem::path(path).parent_path().string();
  if (base_dir.empty()) base_dir = ".";
  return true;
}

std::optional<Scene> load_scene(const std::string& path, std::vector<Error>& errors,
                                const Limits& limits) {
  std::string text, dir;
  if (!read_scene_file(path, text, dir, errors)) return std::nullopt;
  return parse_scene(text, dir, errors, limits);
}

}  // namespace relief::scene
