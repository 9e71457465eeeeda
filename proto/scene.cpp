// The scene loader (docs/scene-format.md): one reader per section (camera,
// render, shaders, lights, objects, outputs), each built on Reader, the
// typed-field helper that names every error by its JSON path. Errors are
// collected in document order: the sections in that order, each object's
// fields as read, and its unknown fields last.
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

/// The typed-field helper every section reader shares: reads the fields of
/// one JSON object, records errors under its JSON path ("objects[2].shape"),
/// and, when it goes out of scope, flags the keys nobody asked for (a typo
/// must not pass silently). Those "unknown field" errors therefore come after
/// the object's own errors.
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
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// The JSON path of field `key` of this object.
  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  /// Records `msg` against field `key`, or against the object itself for "".
  void error(const std::string& key, const std::string& msg) {
    errors_.push_back({key.empty() ? path_ : at(key), msg});
  }
  /// Records `msg` against any path (an array element, a nested value).
  void error_at(const std::string& path, const std::string& msg) { errors_.push_back({path, msg}); }
  std::vector<Error>& errors() { return errors_; }

  /// The field, or nullptr when it is absent; marks it as known either way.
  const json* get(const std::string& key) {
    used_.insert(key);
    if (!j_.is_object()) return nullptr;
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  bool has(const std::string& key) { return get(key) != nullptr; }
  void required(const std::string& key) {
    if (!has(key)) error(key, "is required");
  }
  /// The field when it is an array of at most `max_items` (`noun` names them
  /// in the message); nullptr, with an error, when it is something else.
  const json* array(const std::string& key, int max_items, const std::string& noun) {
    const json* v = get(key);
    if (!v) return nullptr;
    if (!v->is_array()) {
      error(key, "must be an array");
      return nullptr;
    }
    if (static_cast<int>(v->size()) > max_items) {
      error(key, "more than " + std::to_string(max_items) + " " + noun);
      return nullptr;
    }
    return v;
  }

  // Typed fields: an absent field leaves `out` at its default; a present one
  // that breaks its rule leaves it too, with an error.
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
  void vec3(const std::string& key, Vec3& out, double max_abs = kMaxCoordinate) {
    const json* v = get(key);
    if (v) vec3_of(*v, at(key), out, max_abs);
  }
  /// Three finite numbers at `path`, each at most `max_abs` in magnitude;
  /// false, with an error, otherwise.
  bool vec3_of(const json& v, const std::string& path, Vec3& out, double max_abs = kMaxCoordinate) {
    if (!v.is_array() || v.size() != 3) {
      error_at(path, "must be an array of 3 numbers");
      return false;
    }
    for (int i = 0; i < 3; ++i) {
      const std::string at_i = path + "[" + std::to_string(i) + "]";
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
        error_at(at_i, "must be a finite number");
        return false;
      }
      if (!within(v[i].get<double>(), max_abs)) {
        error_at(at_i, out_of_range(max_abs));
        return false;
      }
      out[i] = v[i].get<double>();
    }
    return true;
  }
  static bool within(double x, double max_abs) { return std::fabs(x) <= max_abs; }
  static std::string out_of_range(double max_abs) {
    return "must be in [-" + fmt(max_abs) + ", " + fmt(max_abs) + "] (limit)";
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

/// Limits of render settings that are not in Limits.
constexpr double kMaxTolerancePx = 1e6;
constexpr int kMaxTessellation = 8192;
/// The widest field of view a pinhole camera can take, in degrees.
constexpr double kMaxFovDeg = 179;
/// thetamax sweeps at most a full turn.
constexpr double kFullTurnDeg = 360;

bool same_point(const Vec3& a, const Vec3& b) {
  return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
}

// ---- camera ----

/// A view the camera cannot be built from: look_at on the eye, or up along
/// the view direction (their cross product is zero).
void check_view(Reader& r, const Camera& c) {
  const Vec3 f = c.look_at - c.eye;
  if (f == Vec3{0, 0, 0}) r.error("look_at", "must differ from eye");
  if (cross(f, c.up) == Vec3{0, 0, 0}) r.error("up", "must not be parallel to the view direction");
}

void read_camera(const json& j, Camera& c, std::vector<Error>& errors, const Limits& lim) {
  Reader r(j, "camera", errors);
  r.vec3("eye", c.eye);
  r.vec3("look_at", c.look_at);
  r.vec3("up", c.up);
  r.number("fov_deg", c.fov_deg, 0, kMaxFovDeg, true);
  r.integer("width", c.width, 1, lim.max_resolution);
  r.integer("height", c.height, 1, lim.max_resolution);
  r.integer("spp", c.spp, 1, lim.max_spp);
  if (static_cast<long>(c.width) * c.height > lim.max_pixels) {
    r.error("width",
            "width x height is over the limit of " + std::to_string(lim.max_pixels) + " pixels");
  }
  check_view(r, c);
}

// ---- render ----

/// A byte count, or "unlimited" (stored as -1).
void read_cache_bytes(Reader& r, long long& out) {
  const json* cb = r.get("cache_bytes");
  if (!cb) return;
  if (cb->is_string() && cb->get<std::string>() == "unlimited") {
    out = -1;
  } else if (cb->is_number_integer() && cb->get<long long>() >= 0) {
    out = cb->get<long long>();
  } else {
    r.error("cache_bytes", "must be a byte count >= 0 or \"unlimited\"");
  }
}

void read_render(const json& j, RenderSettings& s, std::vector<Error>& errors, const Limits& lim) {
  Reader r(j, "render", errors);
  r.number("tolerance_px", s.tolerance_px, 0, kMaxTolerancePx, true);
  r.string("bounds", s.bounds, {"affine", "reduced-affine", "interval"});
  r.string("geometry", s.geometry, {"direct", "tessellate"});
  r.integer("tessellation", s.tessellation, 1, kMaxTessellation);
  read_cache_bytes(r, s.cache_bytes);
  r.string("cache_policy", s.cache_policy, {"paper", "clock"});
  r.string("ray_order", s.ray_order, {"scanline", "morton", "hilbert"});
  r.integer("tile", s.tile, lim.min_tile, lim.max_tile);
  r.boolean("shadows", s.shadows);
}

// ---- shaders ----

/// The text of a shader named by `path`, relative to the scene's folder.
bool read_shader_file(Reader& r, const std::string& base_dir, const std::string& file,
                      ShaderSource& src, const Limits& lim) {
  if (base_dir.empty()) {
    r.error("path", "is not allowed here: a job carries every shader as \"source\"");
    return false;
  }
  std::filesystem::path p = std::filesystem::path(base_dir) / file;
  std::error_code ec;
  auto size = std::filesystem::file_size(p, ec);
  if (ec) {
    r.error("path", "cannot read '" + p.string() + "'");
    return false;
  }
  if (size > lim.max_shader_bytes) {
    r.error("path",
            "shader file is over the limit of " + std::to_string(lim.max_shader_bytes) + " bytes");
    return false;
  }
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  src.source = ss.str();
  src.file = p.string();
  // The headers beside the shader travel with it (a job carries them inline).
  std::size_t total = 0;
  for (const auto& e : std::filesystem::directory_iterator(p.parent_path(), ec)) {
    if (e.path().extension() != ".h" || !e.is_regular_file(ec)) continue;
    total += e.file_size(ec);
    if (total > lim.max_shader_bytes) {
      r.error("path", "the headers beside the shader are over the limit of " +
                          std::to_string(lim.max_shader_bytes) + " bytes in total");
      return false;
    }
    std::ifstream h(e.path(), std::ios::binary);
    std::ostringstream hs;
    hs << h.rdbuf();
    src.includes[e.path().filename().string()] = hs.str();
  }
  return true;
}

/// "includes": {"name.h": "text", ...}, the headers a job's shader includes.
void read_includes(Reader& r, ShaderSource& src, const Limits& lim) {
  const json* found = r.get("includes");
  if (!found) return;
  const json& inc = *found;
  if (!inc.is_object()) return r.error("includes", "must be an object of file name to text");
  std::size_t total = 0;
  for (auto it = inc.begin(); it != inc.end(); ++it) {
    if (!it->is_string()) return r.error("includes." + it.key(), "must be a string");
    total += it->get_ref<const std::string&>().size();
    if (total > lim.max_shader_bytes) {
      return r.error("includes", "is over the limit of " + std::to_string(lim.max_shader_bytes) +
                                     " bytes in total");
    }
    src.includes[it.key()] = it->get<std::string>();
  }
}

/// One entry of "shaders": exactly one of a file `path` and inline `source`.
std::optional<ShaderSource> read_shader(const json& j, const std::string& name,
                                        const std::string& base_dir, std::vector<Error>& errors,
                                        const Limits& lim) {
  Reader r(j, "shaders." + name, errors);
  ShaderSource src;
  src.name = name;
  std::string file;
  r.string("path", file);
  r.string("source", src.source);
  bool has_path = r.has("path"), has_source = r.has("source");
  if (has_path == has_source) {
    r.error("", "needs exactly one of \"path\" and \"source\"");
    return std::nullopt;
  }
  if (has_path) {
    if (r.has("includes")) r.error("includes", "comes from the files beside \"path\"");
    if (!read_shader_file(r, base_dir, file, src, lim)) return std::nullopt;
    return src;
  }
  read_includes(r, src, lim);
  if (src.source.size() > lim.max_shader_bytes) {
    r.error("source", "is over the limit of " + std::to_string(lim.max_shader_bytes) + " bytes");
    return std::nullopt;
  }
  src.file = name + ".sl";
  return src;
}

void read_shaders(Reader& top, const std::string& base_dir, Scene& s, const Limits& lim) {
  const json* sh = top.get("shaders");
  if (!sh) return;
  if (!sh->is_object()) return top.error("shaders", "must be an object");
  for (auto it = sh->begin(); it != sh->end(); ++it) {
    if (auto src = read_shader(*it, it.key(), base_dir, top.errors(), lim))
      s.shaders[src->name] = *src;
  }
}

// ---- assets ----

/// A farm job's reference to a blob: "blob" (SHA-256, lower-case hex; a bad
/// one is reported and cleared) and "bytes", which go together.
void read_blob_ref(Reader& r, std::string& blob, std::uint64_t& bytes) {
  r.string("blob", blob);
  if (!blob.empty() &&
      (blob.size() != 64 || blob.find_first_not_of("0123456789abcdef") != std::string::npos)) {
    r.error("blob", "must be a SHA-256 in lower-case hex (64 characters)");
    blob.clear();
  }
  if (const json* b = r.get("bytes")) {
    if (!b->is_number_unsigned()) {
      r.error("bytes", "must be an integer >= 0");
    } else {
      bytes = b->get<std::uint64_t>();
    }
  }
  if (r.has("bytes") != r.has("blob")) r.error("", "\"blob\" and \"bytes\" go together");
}

// ---- textures ----

void read_textures(Reader& top, Scene& s) {
  const json* tx = top.get("textures");
  if (!tx) return;
  if (!tx->is_object()) return top.error("textures", "must be an object");
  if (static_cast<int>(tx->size()) > kMaxTextures) {
    return top.error("textures", "more than " + std::to_string(kMaxTextures) + " textures");
  }
  for (auto it = tx->begin(); it != tx->end(); ++it) {
    const std::string path = "textures." + it.key();
    if (it.key().empty() || it.key().size() > kMaxTextureName) {
      top.error_at(
          path, "a texture name must have 1 to " + std::to_string(kMaxTextureName) + " characters");
      continue;
    }
    Reader r(*it, path, top.errors());
    TextureRef t;
    r.string("wrap", t.wrap, {"periodic", "black", "clamp"});
    read_blob_ref(r, t.blob, t.bytes);
    s.textures[it.key()] = t;
  }
}

// ---- lights ----

Light read_light(const json& j, const std::string& path, std::vector<Error>& errors) {
  Reader r(j, path, errors);
  Light l;
  r.required("type");
  r.string("type", l.type, {"distant", "point", "ambient"});
  r.vec3("from", l.from);
  r.vec3("to", l.to);
  r.number("intensity", l.intensity, 0, kMaxValue);
  r.vec3("color", l.color, kMaxValue);
  if (l.type == "distant" && same_point(l.from, l.to)) r.error("to", "must differ from from");
  return l;
}

void read_lights(Reader& top, Scene& s, const Limits& lim) {
  const json* lj = top.array("lights", lim.max_lights, "lights");
  if (!lj) return;
  for (std::size_t i = 0; i < lj->size(); ++i)
    s.lights.push_back(read_light((*lj)[i], index("lights", i), top.errors()));
}

// ---- objects ----

/// A patch's 4 corners, in the order (0,0) (1,0) (0,1) (1,1).
void read_patch_corners(Reader& r, Shape& shape) {
  r.required("P");
  const json* pj = r.get("P");
  if (!pj) return;
  if (!pj->is_array() || pj->size() != 4) {
    return r.error("P", "must be an array of 4 points, in the order (0,0) (1,0) (0,1) (1,1)");
  }
  for (int k = 0; k < 4; ++k) r.vec3_of((*pj)[k], index(r.at("P"), k), shape.P[k]);
}

/// Radius and sweep of the quadrics, and the z range of those with one.
void read_quadric(Reader& r, Shape& shape) {
  const std::string& t = shape.type;
  if (t == "sphere" || t == "disk" || t == "cylinder") {
    r.number("radius", shape.radius, 0, kMaxCoordinate, true);
    r.number("thetamax", shape.thetamax, 0, kFullTurnDeg, true);
  }
  if (t == "sphere" || t == "cylinder") {
    shape.zmin = -shape.radius;
    shape.zmax = shape.radius;
    r.number("zmin", shape.zmin, -kMaxCoordinate, kMaxCoordinate);
    r.number("zmax", shape.zmax, -kMaxCoordinate, kMaxCoordinate);
    if (!(shape.zmin < shape.zmax)) r.error("zmax", "must be > zmin");
  }
  if (t == "disk") r.number("height", shape.height, -kMaxCoordinate, kMaxCoordinate);
}

/// A mesh's file, its blob on a farm job, and the crease angle.
void read_mesh(Reader& r, Shape& shape) {
  r.required("file");
  r.string("file", shape.file);
  if (r.has("file") && shape.file.empty()) r.error("file", "must not be empty");
  if (shape.file.size() > kMaxMeshFileName)
    r.error("file", "is longer than " + std::to_string(kMaxMeshFileName) + " characters");
  if (shape.file.find('\0') != std::string::npos) r.error("file", "must not hold a NUL");
  r.number("crease_angle", shape.crease_angle, 0, 180);
  read_blob_ref(r, shape.blob, shape.bytes);
}

void read_shape(const json& j, const std::string& path, Shape& shape, std::vector<Error>& errors) {
  Reader r(j, path, errors);
  r.required("type");
  r.string("type", shape.type, {"patch", "sphere", "disk", "cylinder", "mesh"});
  if (shape.type == "patch") read_patch_corners(r, shape);
  read_quadric(r, shape);
  if (shape.type == "mesh") read_mesh(r, shape);
}

/// [degrees, axis x, axis y, axis z]; a bad element leaves the rest unread.
void read_rotation(Reader& r, std::array<double, 4>& rotate) {
  const json* rot = r.get("rotate");
  if (!rot) return;
  const char* kForm = "must be [degrees, axis x, axis y, axis z]";
  if (!rot->is_array() || rot->size() != 4) return r.error("rotate", kForm);
  for (int k = 0; k < 4; ++k) {
    if (!(*rot)[k].is_number()) return r.error("rotate", kForm);
    const double x = (*rot)[k].get<double>();
    if (!std::isfinite(x) || !Reader::within(x, kMaxCoordinate)) {
      return r.error_at(index(r.at("rotate"), k), Reader::out_of_range(kMaxCoordinate));
    }
    rotate[k] = x;
  }
}

void read_transform(const json& j, const std::string& path, Transform& t,
                    std::vector<Error>& errors) {
  Reader r(j, path, errors);
  r.vec3("translate", t.translate);
  r.vec3("scale", t.scale, kMaxScale);
  for (int k = 0; k < 3; ++k) {
    if (t.scale[k] == 0) {
      r.error("scale", "must not be 0");
    } else if (std::fabs(t.scale[k]) < kMinScale) {
      r.error_at(index(r.at("scale"), k), "must be at least 1e-09 in magnitude (limit)");
    }
  }
  read_rotation(r, t.rotate);
}

/// A parameter value at `path`: a number, a string or 3 numbers.
/// The most entries of a shader parameter's array value (the compiler's
/// longest array, 4096 elements).
constexpr std::size_t kMaxParamNumbers = 4096;

bool read_param(Reader& r, const json& j, const std::string& path, Param& out) {
  if (j.is_number()) {
    out.v = {j.get<double>()};
  } else if (j.is_string()) {
    out.text = j.get<std::string>();
  } else if (j.is_array() && !j.empty() && j.size() <= kMaxParamNumbers) {
    // A triple, the numbers of a float array parameter, or the triples of a
    // point/vector/normal/color array ([[x, y, z], ...]), one after another.
    const bool triples = j[0].is_array();
    for (std::size_t i = 0; i < j.size(); ++i) {
      const std::string at_i = path + "[" + std::to_string(i) + "]";
      if (triples) {
        Vec3 x;
        if (!r.vec3_of(j[i], at_i, x, kMaxValue)) return false;
        out.v.insert(out.v.end(), {x[0], x[1], x[2]});
      } else if (!j[i].is_number() || !std::isfinite(j[i].get<double>())) {
        r.error_at(at_i, "must be a finite number");
        return false;
      } else if (!Reader::within(j[i].get<double>(), kMaxValue)) {
        r.error_at(at_i, Reader::out_of_range(kMaxValue));
        return false;
      } else {
        out.v.push_back(j[i].get<double>());
      }
    }
  } else {
    r.error_at(path,
               "must be a number, a string, or an array of numbers or of arrays of 3 numbers");
    return false;
  }
  if (!out.v.empty() && !std::isfinite(out.v[0])) {
    r.error_at(path, "must be finite");
    return false;
  }
  if (!out.v.empty() && !Reader::within(out.v[0], kMaxValue)) {
    r.error_at(path, Reader::out_of_range(kMaxValue));
    return false;
  }
  return true;
}

void read_shader_ref(const json& j, const std::string& path, ShaderRef& ref,
                     std::vector<Error>& errors) {
  Reader r(j, path, errors);
  r.required("shader");
  r.string("shader", ref.shader);
  const json* p = r.get("params");
  if (!p) return;
  if (!p->is_object()) return r.error("params", "must be an object");
  for (auto it = p->begin(); it != p->end(); ++it) {
    Param v;
    if (read_param(r, *it, r.at("params") + "." + it.key(), v)) ref.params[it.key()] = v;
  }
}

Object read_object(const json& j, const std::string& path, const Scene& s,
                   std::vector<Error>& errors) {
  Reader r(j, path, errors);
  Object o;
  r.string("name", o.name);
  r.required("shape");
  if (const json* sj = r.get("shape")) read_shape(*sj, path + ".shape", o.shape, errors);
  if (const json* tj = r.get("transform")) {
    read_transform(*tj, path + ".transform", o.transform, errors);
  }
  if (const json* aj = r.get("attributes")) {
    if (!aj->is_object()) {
      r.error("attributes", "must be an object");
    } else if (aj->size() > kMaxAttributes) {
      r.error("attributes", "at most " + std::to_string(kMaxAttributes) + " attributes");
    } else {
      for (auto it = aj->begin(); it != aj->end(); ++it) {
        const std::string at = r.at("attributes") + "." + it.key();
        const std::size_t colon = it.key().find(':');
        if (it.key().size() > kMaxAttributeName || colon == 0 || colon == std::string::npos ||
            colon + 1 == it.key().size()) {
          r.error_at(at, "an attribute is named category:name (\"user:layer\"), at most " +
                             std::to_string(kMaxAttributeName) + " characters");
          continue;
        }
        Param v;
        if (read_param(r, *it, at, v)) o.attributes[it.key()] = v;
      }
    }
  }
  for (const char* kind : {"displacement", "surface"}) {
    const json* dj = r.get(kind);
    if (!dj) continue;
    ShaderRef& ref = std::string(kind) == "surface" ? o.surface : o.displacement;
    read_shader_ref(*dj, path + "." + kind, ref, errors);
    ref.attributes = o.attributes;
    if (!ref.shader.empty() && !s.shaders.count(ref.shader)) {
      r.error_at(path + "." + kind + ".shader",
                 "unknown shader '" + ref.shader + "' (not in \"shaders\")");
    }
  }
  return o;
}

void read_objects(Reader& top, Scene& s, const Limits& lim) {
  const json* oj = top.array("objects", lim.max_objects, "objects");
  if (!oj) return;
  for (std::size_t i = 0; i < oj->size(); ++i)
    s.objects.push_back(read_object((*oj)[i], index("objects", i), s, top.errors()));
}

// ---- outputs ----

void read_outputs(Reader& top, Scene& s) {
  static const std::set<std::string> kOutputs = {"rgba", "z", "n", "cost", "err"};
  const json* outj = top.get("outputs");
  if (!outj) return;
  if (!outj->is_array()) return top.error("outputs", "must be an array");
  s.outputs.clear();
  for (std::size_t i = 0; i < outj->size(); ++i) {
    const json& v = (*outj)[i];
    if (!v.is_string() || !kOutputs.count(v.get<std::string>())) {
      top.error_at(index("outputs", i), "must be one of rgba, z, n, cost, err");
      continue;
    }
    s.outputs.push_back(v.get<std::string>());
  }
}

/// Every section in order; the top-level unknown fields are reported when
/// `top` leaves scope, after them all.
void read_sections(const json& j, const std::string& base_dir, Scene& s, std::vector<Error>& errors,
                   const Limits& lim) {
  Reader top(j, "", errors);
  top.required("camera");
  top.required("objects");
  if (const json* c = top.get("camera")) read_camera(*c, s.camera, errors, lim);
  if (const json* r = top.get("render")) read_render(*r, s.render, errors, lim);
  read_shaders(top, base_dir, s, lim);
  read_textures(top, s);
  s.base_dir = base_dir;
  read_lights(top, s, lim);
  read_objects(top, s, lim);
  read_outputs(top, s);
  top.get("frames");  // read_frames's, before the keyframes were resolved
}

// ---- frames and keyframes (docs/scene-format.md, "Frames and keyframes") ----

/// Keys one keyframed value may have.
constexpr int kMaxKeys = 10000;
/// Frames per second: the shader global `time` is frame / fps.
constexpr double kMaxFps = 1e6;

bool is_keyed(const json& v) { return v.is_object() && v.contains("keys"); }

std::optional<Frames> read_frames(const json& j, std::vector<Error>& errors) {
  auto it = j.find("frames");
  if (it == j.end()) return std::nullopt;
  Frames f;
  Reader r(*it, "frames", errors);
  if (!it->is_object()) return std::nullopt;
  const std::size_t before = errors.size();
  r.required("start");
  r.required("end");
  r.integer("start", f.start, -kMaxFrameNumber, kMaxFrameNumber);
  r.integer("end", f.end, -kMaxFrameNumber, kMaxFrameNumber);
  r.integer("step", f.step, 1, kMaxFrameNumber);
  r.number("fps", f.fps, 0, kMaxFps, true);
  if (errors.size() != before) return std::nullopt;
  if (f.end < f.start) {
    r.error("end", "must be >= start");
    return std::nullopt;
  }
  if (f.count() > kMaxFrames) {
    r.error("end", "more than " + std::to_string(kMaxFrames) + " frames");
    return std::nullopt;
  }
  return f;
}

/// A key's value as numbers: a number, or an array of numbers.
bool key_numbers(const json& v, std::vector<double>& out) {
  out.clear();
  if (v.is_number()) {
    out.push_back(v.get<double>());
    return true;
  }
  if (!v.is_array() || v.empty() || v.size() > 4) return false;
  for (const json& x : v) {
    if (!x.is_number()) return false;
    out.push_back(x.get<double>());
  }
  return true;
}

/// The value of the keyframed `v` (at `path`) at `frame`: linear or smooth
/// (smoothstep) between the keys around it, the end keys' values outside.
std::optional<json> key_value(const json& v, const std::string& path, int frame,
                              std::vector<Error>& errors) {
  Reader r(v, path, errors);
  std::string interp = "linear";
  r.string("interp", interp, {"linear", "smooth"});
  const json* keys = r.array("keys", kMaxKeys, "keys");
  if (!keys) return std::nullopt;
  if (keys->empty()) {
    r.error("keys", "must have at least one key");
    return std::nullopt;
  }
  std::vector<double> at;
  std::vector<std::vector<double>> vals;
  bool is_array = false;
  for (std::size_t i = 0; i < keys->size(); ++i) {
    const json& k = (*keys)[i];
    const std::string kp = index(r.at("keys"), i);
    std::vector<double> nums;
    if (!k.is_array() || k.size() != 2 || !k[0].is_number() || !key_numbers(k[1], nums)) {
      r.error_at(kp, "must be [frame, value] with a number or an array of numbers as the value");
      return std::nullopt;
    }
    if (i == 0) is_array = k[1].is_array();
    if (k[1].is_array() != is_array || (!vals.empty() && nums.size() != vals[0].size())) {
      r.error_at(kp, "must have a value of the same size as the first key's");
      return std::nullopt;
    }
    const double f = k[0].get<double>();
    if (!at.empty() && !(f > at.back())) {
      r.error_at(kp, "frames must increase from key to key");
      return std::nullopt;
    }
    at.push_back(f);
    vals.push_back(nums);
  }
  std::vector<double> out = vals.front();
  if (frame >= at.back()) {
    out = vals.back();
  } else if (frame > at.front()) {
    std::size_t i = 1;
    while (at[i] <= frame) ++i;
    double t = (frame - at[i - 1]) / (at[i] - at[i - 1]);
    if (interp == "smooth") t = t * t * (3 - 2 * t);
    for (std::size_t c = 0; c < out.size(); ++c)
      out[c] = vals[i - 1][c] + (vals[i][c] - vals[i - 1][c]) * t;
  }
  if (!is_array) return json(out[0]);
  return json(out);
}

/// Replaces every keyframed value where keyframes are allowed (camera eye,
/// look_at, up, fov_deg; light from, to, intensity, color; object
/// transforms; shader parameters) by its value at `frame` (nullopt: the
/// scene has no frame, and a keyframed value is an error).
void resolve_keys(json& j, std::optional<int> frame, std::vector<Error>& errors) {
  auto sub = [&](json& parent, const char* key, const std::string& path) {
    if (!parent.is_object()) return;
    auto it = parent.find(key);
    if (it == parent.end() || !is_keyed(*it)) return;
    std::optional<json> v;
    if (!frame) {
      errors.push_back({path,
                        "a keyframed value needs a frame: give the scene \"frames\" or render it "
                        "with --frame"});
    } else {
      v = key_value(*it, path, *frame, errors);
    }
    if (v) {
      *it = *v;
    } else {
      parent.erase(it);  // reported above; the section reader must not report it again
    }
  };
  if (!j.is_object()) return;
  if (auto c = j.find("camera"); c != j.end()) {
    for (const char* k : {"eye", "look_at", "up", "fov_deg"})
      sub(*c, k, std::string("camera.") + k);
  }
  if (auto l = j.find("lights"); l != j.end() && l->is_array()) {
    for (std::size_t i = 0; i < l->size(); ++i) {
      for (const char* k : {"from", "to", "intensity", "color"})
        sub((*l)[i], k, index("lights", i) + "." + k);
    }
  }
  auto o = j.find("objects");
  if (o == j.end() || !o->is_array()) return;
  for (std::size_t i = 0; i < o->size(); ++i) {
    json& obj = (*o)[i];
    if (!obj.is_object()) continue;
    const std::string op = index("objects", i);
    if (auto t = obj.find("transform"); t != obj.end()) {
      for (const char* k : {"translate", "rotate", "scale"}) sub(*t, k, op + ".transform." + k);
    }
    for (const char* slot : {"displacement", "surface"}) {
      auto ref = obj.find(slot);
      if (ref == obj.end() || !ref->is_object()) continue;
      auto params = ref->find("params");
      if (params == ref->end() || !params->is_object()) continue;
      std::vector<std::string> names;
      for (auto p = params->begin(); p != params->end(); ++p) names.push_back(p.key());
      for (const std::string& n : names) sub(*params, n.c_str(), op + "." + slot + ".params." + n);
    }
  }
}

// ---- the pre-scan ----

/// The SAX handler of check_json: tracks the JSON path of the current value
/// (for messages), the nesting depth (it stops the parse past the limit,
/// before anything recursive sees the document) and each open object's keys
/// (a duplicate is an error: JSON readers disagree on which one wins).
class PreScan {
 public:
  using json_t = json;
  PreScan(std::vector<Error>& errors, int max_depth) : errors_(errors), max_depth_(max_depth) {}

  bool null() { return value(); }
  bool boolean(bool) { return value(); }
  bool number_integer(json::number_integer_t) { return value(); }
  bool number_unsigned(json::number_unsigned_t) { return value(); }
  bool number_float(json::number_float_t x, const std::string& text) {
    if (!value()) return false;
    if (!std::isfinite(x)) return fail(path(), "number out of range: " + text);
    return true;
  }
  bool string(std::string&) { return value(); }
  bool binary(json::binary_t&) { return value(); }
  bool start_object(std::size_t) { return open(false); }
  bool key(std::string& k) {
    Frame& f = frames_.back();
    f.key = k;
    if (!f.keys.insert(k).second && duplicates_ < kMaxDuplicateErrors) {
      ++duplicates_;
      errors_.push_back({path(), "duplicate key"});
    }
    return true;
  }
  bool end_object() { return close(); }
  bool start_array(std::size_t) { return open(true); }
  bool end_array() { return close(); }
  bool parse_error(std::size_t, const std::string& token, const nlohmann::detail::exception& e) {
    // 406: a number too large for a double (nlohmann's "number overflow").
    constexpr int kNumberOverflow = 406;
    if (e.id == kNumberOverflow) {
      value();  // the number is the value that failed: its own path
      return fail(path(), "number out of range: " + token);
    }
    return fail("", std::string("malformed JSON: ") + e.what());
  }
  bool stopped() const { return stopped_; }

 private:
  /// Duplicate keys reported at most; past them the rest are not named.
  static constexpr int kMaxDuplicateErrors = 20;
  struct Frame {
    bool array = false;
    long index = -1;
    std::string key;
    std::set<std::string> keys;
  };
  /// A value starts: in an array it is the next element.
  bool value() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
    return true;
  }
  bool open(bool array) {
    value();
    if (static_cast<int>(frames_.size()) >= max_depth_) {
      return fail(path(), "nested deeper than the limit of " + std::to_string(max_depth_) +
                              " arrays and objects");
    }
    frames_.push_back(Frame{array, -1, {}, {}});
    return true;
  }
  bool close() {
    frames_.pop_back();
    return true;
  }
  bool fail(const std::string& where, const std::string& msg) {
    errors_.push_back({where, msg});
    stopped_ = true;
    return false;
  }
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (f.array) {
        if (f.index >= 0) p += "[" + std::to_string(f.index) + "]";
      } else if (!f.key.empty() || !f.keys.empty()) {
        p += (p.empty() ? "" : ".") + f.key;
      }
    }
    return p;
  }
  std::vector<Error>& errors_;
  int max_depth_;
  std::vector<Frame> frames_;
  int duplicates_ = 0;
  bool stopped_ = false;
};

/// A frame asked for that the scene's range does not hold (or past the
/// frame numbers' limit).
bool frame_out_of_range(int frame, const std::optional<Frames>& f, std::vector<Error>& errors) {
  if (std::abs(frame) > kMaxFrameNumber) {
    errors.push_back({"", "frame " + std::to_string(frame) + " is past the limit of +-" +
                              std::to_string(kMaxFrameNumber)});
    return true;
  }
  if (!f || f->contains(frame)) return false;
  errors.push_back({"frames", "frame " + std::to_string(frame) + " is not one of the scene's (" +
                                  std::to_string(f->start) + " to " + std::to_string(f->end) +
                                  " step " + std::to_string(f->step) + ")"});
  return true;
}

}  // namespace

bool check_json(const std::string& text, std::vector<Error>& errors, const Limits& lim) {
  const std::size_t before = errors.size();
  PreScan scan(errors, lim.max_json_depth);
  const bool ok = json::sax_parse(text, &scan);
  if (!ok && !scan.stopped()) errors.push_back({"", "malformed JSON"});
  return ok && errors.size() == before;
}

std::vector<int> Frames::list() const {
  std::vector<int> out;
  for (int f = start; f <= end; f += step) out.push_back(f);
  return out;
}

std::optional<Scene> parse_scene(const std::string& text, const std::string& base_dir,
                                 std::vector<Error>& errors, const Limits& lim) {
  return parse_scene_at(text, base_dir, std::nullopt, errors, lim);
}

std::optional<Scene> parse_scene_at(const std::string& text, const std::string& base_dir,
                                    std::optional<int> frame, std::vector<Error>& errors,
                                    const Limits& lim) {
  if (!check_json(text, errors, lim)) return std::nullopt;
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    errors.push_back({"", std::string("malformed JSON: ") + e.what()});
    return std::nullopt;
  }
  Scene s;
  std::size_t before = errors.size();
  if (j.is_object()) {
    s.frames = read_frames(j, errors);
    if (frame && frame_out_of_range(*frame, s.frames, errors)) return std::nullopt;
    s.frame = frame ? frame : s.frames ? std::optional<int>(s.frames->start) : std::nullopt;
    if (s.frame) s.time = *s.frame / (s.frames ? s.frames->fps : Frames{}.fps);
    resolve_keys(j, s.frame, errors);
  }
  read_sections(j, base_dir, s, errors, lim);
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
