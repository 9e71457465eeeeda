#include "worker/render.h"

#include <sys/resource.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <OpenImageIO/imageio.h>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/tape/eval.h"
#include "worker/analytic.h"
#include "worker/embree_scene.h"
#include "worker/intersect.h"

namespace relief::render {
namespace {

using V3 = Vec3<double>;
V3 sub(V3 a, V3 b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 add(V3 a, V3 b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
V3 mul(V3 a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(V3 a, V3 b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross(V3 a, V3 b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 norm(V3 a) {
  double l = std::sqrt(dot(a, a));
  return l > 0 ? mul(a, 1 / l) : a;
}

using M4 = std::array<double, 16>;
V3 xform_point(const M4& m, V3 p) {
  return {m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[3],
          m[4] * p[0] + m[5] * p[1] + m[6] * p[2] + m[7],
          m[8] * p[0] + m[9] * p[1] + m[10] * p[2] + m[11]};
}
V3 xform_vector(const M4& m, V3 v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[4] * v[0] + m[5] * v[1] + m[6] * v[2],
          m[8] * v[0] + m[9] * v[1] + m[10] * v[2]};
}
/// Normals transform by the inverse transpose: n' = (M^-1)^T n.
V3 xform_normal(const M4& inv, V3 n) {
  return {inv[0] * n[0] + inv[4] * n[1] + inv[8] * n[2],
          inv[1] * n[0] + inv[5] * n[1] + inv[9] * n[2],
          inv[2] * n[0] + inv[6] * n[1] + inv[10] * n[2]};
}
M4 inverse(const M4& m) { return shading::inverse4(m); }

/// The surface tape's inputs and outputs, resolved once per object: shading
/// a sample writes registers, it does not look names up.
struct ShadeSlots {
  using R3 = std::array<tape::Reg, 3>;
  static constexpr R3 kNone{tape::kNoReg, tape::kNoReg, tape::kNoReg};
  R3 P = kNone, N = kNone, Ng = kNone, I = kNone, E = kNone, Cs = kNone, Os = kNone,
     ambient = kNone;
  tape::Reg u = tape::kNoReg, v = tape::kNoReg, s = tape::kNoReg, t = tape::kNoReg;
  std::vector<R3> L, Cl;  ///< per light the shader sees (ambient ones aside)
  /// Per light: whether the shader reads its Cl at all (else no shadow ray:
  /// nothing would see its answer).
  std::vector<bool> reads_cl;
  const std::vector<tape::Reg>* Ci = nullptr;
  const std::vector<tape::Reg>* Oi = nullptr;
  ShadeSlots() = default;
  ShadeSlots(const tape::Tape& tp, int lights) {
    auto r3 = [&](const std::string& n) {
      R3 r;
      for (int c = 0; c < 3; ++c) r[c] = tp.find_input(shading::component_name(n, c));
      return r;
    };
    P = r3("P"), N = r3("N"), Ng = r3("Ng"), I = r3("I"), E = r3("E");
    Cs = r3("Cs"), Os = r3("Os"), ambient = r3("ambient");
    u = tp.find_input("u"), v = tp.find_input("v"), s = tp.find_input("s"), t = tp.find_input("t");
    for (int i = 0; i < lights; ++i) {
      L.push_back(r3("L" + std::to_string(i)));
      Cl.push_back(r3("Cl" + std::to_string(i)));
      reads_cl.push_back(Cl.back()[0] != tape::kNoReg || Cl.back()[1] != tape::kNoReg ||
                         Cl.back()[2] != tape::kNoReg);
    }
    Ci = tp.find_output("Ci");
    Oi = tp.find_output("Oi");
  }
};

struct ObjectData {
  DisplacedSurface surface;
  shading::CompiledShader displacement;
  std::optional<shading::CompiledShader> shader;  ///< surface shader
  ShadeSlots slots;                               ///< its shade tape's registers
  M4 to_world, to_object;
  double max_scale = 1;
  bool undisplaced = false;  ///< no displacement shader: exact analytic intersection
  // The tessellation baseline: an N x N grid of the displaced surface.
  Mesh mesh;
  std::vector<float> normals, uvs;  ///< per vertex: world normal, (u, v)
  bool tessellated = false;
};

struct ShaderCompileError : std::runtime_error {
  explicit ShaderCompileError(const lang::Diagnostics& d)
      : std::runtime_error(d.to_string()), diagnostics(d) {}
  lang::Diagnostics diagnostics;
};

shading::CompiledShader compile_ref(const scene::Scene& s, const scene::ShaderRef& ref,
                                    const char* fallback, int lights, const M4& to_object) {
  shading::CompileOptions co;
  co.lights = lights;
  for (const auto& [k, v] : ref.params) co.params[k] = shading::ParamValue{v.v, v.text};
  shading::Matrix4 m;
  std::copy(to_object.begin(), to_object.end(), m.begin());
  co.to_space["object"] = m;
  co.to_space["shader"] = m;
  std::string file = "builtin.sl", source = fallback;
  if (!ref.shader.empty()) {
    const scene::ShaderSource& src = s.shaders.at(ref.shader);
    file = src.file;
    source = src.source;
  }
  lang::Diagnostics d;
  auto sh = shading::compile_shader(file, source, lang::stock_library(), d, co);
  if (!sh) throw ShaderCompileError(d);
  return *sh;
}

geo::ShapeParams shape_of(const scene::Shape& sh) {
  geo::ShapeParams p;
  geo::parse_shape_type(sh.type, p.type);
  for (int i = 0; i < 4; ++i) p.corners[i] = sh.P[i];
  p.radius = sh.radius;
  p.zmin = sh.zmin;
  p.zmax = sh.zmax;
  p.height = sh.height;
  p.thetamax = sh.thetamax;
  return p;
}

/// The per-thread state: one intersector per object, and the query the BVH
/// calls back for each candidate object of the current ray.
struct ThreadState final : SceneQuery {
  std::unique_ptr<BoxCache> cache;  ///< this thread's pool, shared by its intersectors
  std::vector<std::unique_ptr<Intersector>> isect;
  std::vector<std::unique_ptr<tape::Evaluator<double>>> shade;
  std::vector<std::unique_ptr<tape::Evaluator<Dual>>> normal;  ///< hit tapes, for N
  std::vector<geo::GlobalInputs> normal_in;
  std::uint64_t rays = 0;
  IntersectStats stats;
  // The current ray, in world space, and the objects' data.
  const std::vector<ObjectData>* objs = nullptr;
  V3 o, d;
  double tmin = 1e-9, f0 = 0, f1 = 0;
  std::vector<Hit> last;                   ///< per object: its last hit
  std::vector<std::pair<int, int>> order;  ///< scratch: a tile's pixels in ray order

  Ray object_ray(unsigned i, double tmax) const;
  std::optional<double> intersect(unsigned object, double tmax) override;
  bool occluded(unsigned object, double tmax) override;
};

struct Found {
  std::size_t object;
  Hit hit;
};

Ray ThreadState::object_ray(unsigned i, double tmax) const {
  const ObjectData& od = (*objs)[i];
  Ray r;
  r.o = xform_point(od.to_object, o);
  r.d = xform_vector(od.to_object, d);
  r.tmin = tmin;
  r.tmax = tmax;
  r.footprint0 = f0 / od.max_scale;
  r.footprint1 = f1 / od.max_scale;
  return r;
}

std::optional<double> ThreadState::intersect(unsigned i, double tmax) {
  const ObjectData& od = (*objs)[i];
  Ray r = object_ray(i, tmax);
  std::optional<Hit> h =
      od.undisplaced ? intersect_analytic(od.surface.shape, r) : isect[i]->closest(r, stats);
  if (!h) return std::nullopt;
  last[i] = *h;
  return h->t;
}

bool ThreadState::occluded(unsigned i, double tmax) {
  const ObjectData& od = (*objs)[i];
  Ray r = object_ray(i, tmax);
  if (od.undisplaced) return intersect_analytic(od.surface.shape, r).has_value();
  return isect[i]->occluded(r, stats);
}

/// The object's box in world space: the union of range boxes over cells of
/// the parameter domain (the root cell, split further where a box is
/// unbounded, e.g. where normalize(N) over a whole sphere meets the zero
/// vector), its corners mapped to world and padded for the rounding of that
/// map. A box still unbounded after 4096 cells stays unbounded.
void cell_union(Intersector& is, double u0, double u1, double v0, double v1, int depth, Box& acc,
                bool& unbounded) {
  Box b = is.bound(u0, u1, v0, v1);
  acc.maybe_nan |= b.maybe_nan;
  if (b.unbounded()) {
    if (depth >= 6) {
      unbounded = true;
      return;
    }
    double mu = 0.5 * (u0 + u1), mv = 0.5 * (v0 + v1);
    cell_union(is, u0, mu, v0, mv, depth + 1, acc, unbounded);
    cell_union(is, mu, u1, v0, mv, depth + 1, acc, unbounded);
    cell_union(is, u0, mu, mv, v1, depth + 1, acc, unbounded);
    cell_union(is, mu, u1, mv, v1, depth + 1, acc, unbounded);
    return;
  }
  for (int k = 0; k < 3; ++k) {
    acc.lo[k] = std::min(acc.lo[k], b.lo[k]);
    acc.hi[k] = std::max(acc.hi[k], b.hi[k]);
  }
}

std::array<double, 6> world_box(Intersector& is, const ObjectData& d, bool& maybe_nan) {
  Box b;
  b.lo = {fp::kInf, fp::kInf, fp::kInf};
  b.hi = {-fp::kInf, -fp::kInf, -fp::kInf};
  bool unbounded = false;
  cell_union(is, 0, 1, 0, 1, 0, b, unbounded);
  maybe_nan = b.maybe_nan;
  if (unbounded) return {-fp::kInf, -fp::kInf, -fp::kInf, fp::kInf, fp::kInf, fp::kInf};
  std::array<double, 6> w{fp::kInf, fp::kInf, fp::kInf, -fp::kInf, -fp::kInf, -fp::kInf};
  for (int c = 0; c < 8; ++c) {
    V3 p{c & 1 ? b.hi[0] : b.lo[0], c & 2 ? b.hi[1] : b.lo[1], c & 4 ? b.hi[2] : b.lo[2]};
    V3 q = xform_point(d.to_world, p);
    for (int k = 0; k < 3; ++k) {
      w[k] = std::min(w[k], q[k]);
      w[3 + k] = std::max(w[3 + k], q[k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    double pad = 1e-9 * (std::fabs(w[k]) + std::fabs(w[3 + k]) + 1e-300);
    w[k] -= pad;
    w[3 + k] += pad;
  }
  return w;
}

}  // namespace

struct Renderer::Impl {
  Impl(const scene::Scene& scene_in, const RenderOptions& opt_in);
  /// with_cache: a render thread's state, with a share of the cache budget.
  std::unique_ptr<ThreadState> make_state(bool with_cache) const;

  scene::Scene s;
  RenderOptions opt;
  BoundsDomain dom = BoundsDomain::kReducedAffine;
  bool tessellate = false;
  int tess = 256;
  int lights = 0;
  V3 ambient{0, 0, 0};
  std::vector<ObjectData> objs;
  const scene::Camera& cam = s.camera;
  int spp = 1;
  V3 f{}, right{}, up{};
  double half = 0, px = 0;
  std::uint64_t setup_evals = 0;
  bool counted_setup = false;
  std::vector<std::string> warnings;  ///< found while preparing; reported once
  // The cache budget covers the process: each of `threads` render threads
  // gets limit / threads. A thread state made past that many (a farm worker
  // whose renders land on other threads) gets none, so the sum stays within.
  int threads = 1;
  long long thread_limit = 0;  ///< -1: unlimited
  CachePolicy policy = CachePolicy::kClock;
  RayOrder order = RayOrder::kHilbert;
  mutable std::atomic<int> caches_made{0};
  std::unique_ptr<EmbreeScene> bvh;
  // Render threads keep their state (intersectors, evaluators and, with the
  // cache, their box caches) across render() calls of this Renderer.
  tbb::enumerable_thread_specific<std::unique_ptr<ThreadState>> tls{
      [this] { return make_state(true); }};
};

std::unique_ptr<ThreadState> Renderer::Impl::make_state(bool with_cache) const {
  auto ts = std::make_unique<ThreadState>();
  ts->objs = &objs;
  ts->last.resize(objs.size());
  if (with_cache && thread_limit != 0 && caches_made.fetch_add(1) < threads)
    ts->cache = std::make_unique<BoxCache>(thread_limit, policy);
  for (const ObjectData& d : objs) {
    ts->isect.push_back(std::make_unique<Intersector>(d.surface));
    ts->isect.back()->set_cache(ts->cache.get());
    ts->shade.push_back(std::make_unique<tape::Evaluator<double>>(d.shader->shade));
    ts->normal.push_back(std::make_unique<tape::Evaluator<Dual>>(d.displacement.hit));
    ts->normal_in.emplace_back(d.displacement.hit);
  }
  return ts;
}

Renderer::Impl::Impl(const scene::Scene& scene_in, const RenderOptions& opt_in)
    : s(scene_in), opt(opt_in) {
  std::string bounds = opt.bounds.value_or(s.render.bounds);
  dom = bounds == "affine"     ? BoundsDomain::kAffine
        : bounds == "interval" ? BoundsDomain::kInterval
                               : BoundsDomain::kReducedAffine;
  threads = opt.threads > 0 ? opt.threads : tbb::info::default_concurrency();
  long long limit = s.render.cache_bytes;
  thread_limit = limit < 0 ? -1 : limit / threads;
  if (!parse_cache_policy(s.render.cache_policy, policy))
    throw std::runtime_error("render: cache_policy must be paper or clock");
  if (!parse_ray_order(s.render.ray_order, order))
    throw std::runtime_error("render: ray_order must be scanline, morton or hilbert");
  tessellate = s.render.geometry == "tessellate";
  tess = std::max(1, s.render.tessellation);
  lights = 0;
  ambient = {0, 0, 0};
  for (const scene::Light& l : s.lights) {
    if (l.type == "ambient") {
      ambient = add(ambient, mul(l.color, l.intensity));
    } else {
      ++lights;
    }
  }
  // Compile every object's shaders once (specialized to its parameters).
  objs = std::vector<ObjectData>(s.objects.size());
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const scene::Object& o = s.objects[i];
    ObjectData& d = objs[i];
    d.to_world = o.transform.matrix();
    d.to_object = inverse(d.to_world);
    d.max_scale = std::max({std::fabs(o.transform.scale[0]), std::fabs(o.transform.scale[1]),
                            std::fabs(o.transform.scale[2])});
    d.displacement = compile_ref(s, o.displacement, "displacement none() { }", 0, d.to_object);
    d.shader = compile_ref(s, o.surface,
                           "surface defaultsurface() { normal Nf = faceforward(normalize(N), I); "
                           "Oi = Os; Ci = Os * Cs * (ambient() + diffuse(Nf)); }",
                           lights, d.to_object);
    d.slots = ShadeSlots(d.shader->shade, lights);
    d.surface.shape = shape_of(o.shape);
    d.undisplaced = o.displacement.shader.empty();
    d.surface.shader = &d.displacement;
    d.surface.tolerance_px = opt.tolerance_px.value_or(s.render.tolerance_px);
    d.surface.domain = dom;
    d.surface.all_hits = opt.all_hits;
  }
  spp = opt.spp.value_or(cam.spp);
  f = norm(sub(cam.look_at, cam.eye));
  right = norm(cross(f, cam.up));
  up = cross(right, f);
  half = std::tan(cam.fov_deg * M_PI / 360.0);
  px = 2.0 * half / std::min(cam.width, cam.height);  // one pixel, per unit distance

  // The scene BVH over the objects' world boxes (Embree).
  std::vector<std::array<double, 6>> boxes;
  {
    auto ts = make_state(false);
    for (std::size_t i = 0; i < objs.size(); ++i) {
      bool nan = false;
      boxes.push_back(world_box(*ts->isect[i], objs[i], nan));
      if (nan && !objs[i].undisplaced) {
        // The bound says "may be NaN", which loose bounds say too (sqrt of a
        // square whose range dips below 0): warn only when points sampled
        // on a 17 x 17 grid show it.
        std::string where;
        for (int j = 0; j <= 16 && where.empty(); ++j)
          for (int k = 0; k <= 16 && where.empty(); ++k) {
            V3 p;
            try {
              p = ts->isect[i]->point(k / 16.0, j / 16.0, 1 / 16.0, 1 / 16.0);
            } catch (const tape::EvalError&) {
              continue;
            }
            if (std::isnan(p[0]) || std::isnan(p[1]) || std::isnan(p[2]))
              where = "u=" + std::to_string(k / 16.0) + ", v=" + std::to_string(j / 16.0);
          }
        if (!where.empty()) {
          warnings.push_back("objects[" + std::to_string(i) + "]: the displacement is NaN at " +
                             where +
                             " (e.g. sqrt or log of a negative number); where it is NaN the "
                             "surface has a hole, with either geometry");
        }
      }
    }
    setup_evals = objs.size();
  }
  std::vector<const Mesh*> meshes(objs.size(), nullptr);
  if (tessellate) {
    // Sample the displaced surface (Dual: P and its exact normal) on an
    // N x N grid; undisplaced objects stay analytic.
    for (std::size_t i = 0; i < objs.size(); ++i) {
      ObjectData& d = objs[i];
      if (d.undisplaced) continue;
      tape::Evaluator<Dual> ev(d.displacement.hit);
      const auto& P = *d.displacement.hit.find_output("P");
      const auto& N = *d.displacement.hit.find_output("N");
      int n = tess;
      for (int j = 0; j <= n; ++j)
        for (int k = 0; k <= n; ++k) {
          double u = double(k) / n, v = double(j) / n;
          Dual du = Dual::variable(u, 0), dv = Dual::variable(v, 1);
          auto sp = geo::evaluate(d.surface.shape, du, dv);
          geo::bind_globals(ev, sp, du, dv, 1.0 / n, 1.0 / n, {0, 0, 0});
          ev.run();
          V3 p = xform_point(d.to_world, {ev.reg(P[0]).v, ev.reg(P[1]).v, ev.reg(P[2]).v});
          V3 nn = norm(xform_normal(d.to_object, {ev.reg(N[0]).v, ev.reg(N[1]).v, ev.reg(N[2]).v}));
          for (int c = 0; c < 3; ++c) {
            d.mesh.xyz.push_back(static_cast<float>(p[c]));
            d.normals.push_back(static_cast<float>(nn[c]));
          }
          d.uvs.push_back(static_cast<float>(u));
          d.uvs.push_back(static_cast<float>(v));
        }
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) {
          unsigned a = j * (n + 1) + k, b = a + 1, c = a + (n + 1), e = c + 1;
          d.mesh.indices.insert(d.mesh.indices.end(), {a, b, e, a, e, c});
        }
      d.tessellated = true;
      meshes[i] = &d.mesh;
    }
  }
  bvh = std::make_unique<EmbreeScene>(boxes, meshes);
}

Image Renderer::render(const std::optional<std::array<int, 4>>& crop_opt, RenderStats& stats,
                       const std::function<void(int, int, std::uint64_t)>& progress,
                       const std::atomic<bool>* cancel) {
  auto t_start = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  const scene::Scene& s = im.s;
  const scene::Camera& cam = s.camera;
  auto& objs = im.objs;
  const int spp = im.spp;
  const double px = im.px;
  const V3 f = im.f, right = im.right, up = im.up, ambient = im.ambient;
  auto& bvh = im.bvh;
  auto& tls = im.tls;
  if (!im.counted_setup) {
    stats.range_evals += im.setup_evals;
    stats.warnings.insert(stats.warnings.end(), im.warnings.begin(), im.warnings.end());
    im.counted_setup = true;
  }
  stats.geometry_bytes = bvh->bvh_bytes();
  std::array<int, 4> crop = crop_opt.value_or(std::array<int, 4>{0, 0, cam.width, cam.height});
  if (crop[0] < 0 || crop[1] < 0 || crop[2] > cam.width || crop[3] > cam.height ||
      crop[0] >= crop[2] || crop[1] >= crop[3]) {
    throw std::runtime_error("render: --crop must lie inside the image and be non-empty");
  }
  Image img;
  img.width = crop[2] - crop[0];
  img.height = crop[3] - crop[1];
  img.pixels.assign(static_cast<std::size_t>(img.width) * img.height * Image::kChannels, 0.0f);

  auto trace = [&](ThreadState& ts, const V3& o, const V3& dir, double f0, double f1, bool any,
                   double tmax) -> std::optional<Found> {
    ts.o = o;
    ts.d = dir;
    ts.f0 = f0;
    ts.f1 = f1;
    if (any) {
      if (bvh->occluded(o, dir, ts.tmin, tmax, ts)) return Found{0, Hit{}};
      return std::nullopt;
    }
    auto h = bvh->intersect(o, dir, ts.tmin, tmax, ts);
    if (!h) return std::nullopt;
    if (!h->mesh) return Found{h->object, ts.last[h->object]};
    // A triangle: (u, v) interpolated from its vertices.
    const ObjectData& od = objs[h->object];
    const unsigned* tri = &od.mesh.indices[3 * h->prim];
    double w0 = 1.0 - h->b1 - h->b2;
    Hit hit;
    hit.t = h->t;
    hit.u = w0 * od.uvs[2 * tri[0]] + h->b1 * od.uvs[2 * tri[1]] + h->b2 * od.uvs[2 * tri[2]];
    hit.v = w0 * od.uvs[2 * tri[0] + 1] + h->b1 * od.uvs[2 * tri[1] + 1] +
            h->b2 * od.uvs[2 * tri[2] + 1];
    hit.prim = h->prim;
    hit.b1 = h->b1;
    hit.b2 = h->b2;
    return Found{h->object, hit};
  };

  auto shade_pixel = [&](ThreadState& ts, int x, int y, float* out) {
    // cost: the cell boxes the pixel's rays used, each a range evaluation
    // without the cache; read from it or not, the count is the same, so the
    // channel too is independent of cache, threads and crops.
    auto boxes = [&] { return ts.stats.cache_hits + ts.stats.cache_misses; };
    std::uint64_t evals0 = boxes();
    int m = static_cast<int>(std::ceil(std::sqrt(double(spp))));
    double acc[4] = {0, 0, 0, 0};
    for (int k = 0; k < spp; ++k) {
      // Stratified, deterministic: cell k of an m x m grid, at its centre
      // (spp 1: the pixel centre).
      double sx = (k % m + 0.5) / m, sy = (k / m + 0.5) / m;
      double ndc_x = (x + sx - cam.width * 0.5) * px;
      double ndc_y = -(y + sy - cam.height * 0.5) * px;
      V3 dir = add(f, add(mul(right, ndc_x), mul(up, ndc_y)));
      ++ts.rays;
      auto found = trace(ts, cam.eye, dir, 0.0, px * std::sqrt(dot(dir, dir)), false, 1e300);
      if (!found) continue;
      const ObjectData& d = objs[found->object];
      // Position and normal at the hit, from the Dual hit tape in object space.
      V3 P = add(cam.eye, mul(dir, found->hit.t));
      // Normal: the shape's, or the displacement shader's N (calculatenormal)
      // by the Dual hit tape.
      V3 No;
      bool world_normal = false;
      if (d.tessellated) {
        // The mesh's shading normal: the vertices' exact normals, interpolated,
        // unless one of them is more than 60 degrees from the triangle's own
        // normal (a crease: a triangle spanning a jump, whose vertices carry
        // the normals of the two sides); there the face normal is taken, as a
        // mesh's crease angle does.
        const unsigned* tri = &d.mesh.indices[3 * found->hit.prim];
        double w0 = 1.0 - found->hit.b1 - found->hit.b2;
        for (int c = 0; c < 3; ++c) {
          No[c] = w0 * d.normals[3 * tri[0] + c] + found->hit.b1 * d.normals[3 * tri[1] + c] +
                  found->hit.b2 * d.normals[3 * tri[2] + c];
        }
        auto vtx = [&](int corner) {
          const float* q = &d.mesh.xyz[3 * tri[corner]];
          return V3{q[0], q[1], q[2]};
        };
        V3 face = cross(sub(vtx(1), vtx(0)), sub(vtx(2), vtx(0)));
        double fl = std::sqrt(dot(face, face));
        bool crease = false;
        for (int corner = 0; corner < 3 && fl > 0; ++corner) {
          const float* q = &d.normals[3 * tri[corner]];
          V3 n{q[0], q[1], q[2]};
          double nl = std::sqrt(dot(n, n));
          crease |= nl > 0 && std::fabs(dot(face, n)) < 0.5 * fl * nl;
        }
        if (crease) No = face;
        world_normal = true;
      } else if (d.undisplaced) {
        auto sp0 = geo::evaluate(d.surface.shape, found->hit.u, found->hit.v);
        No = {sp0.N.x, sp0.N.y, sp0.N.z};
      } else if (auto wn = found->hit.wall ? ts.isect[found->object]->wall_normal(
                                                 found->hit.cell[0], found->hit.cell[1],
                                                 found->hit.cell[2], found->hit.cell[3])
                                           : std::nullopt) {
        // A wall (the discontinuity rule): the normal of the wall itself,
        // not of the surface on either side of the jump.
        No = *wn;
      } else {
        tape::Evaluator<Dual>& nev = *ts.normal[found->object];
        Dual du = Dual::variable(found->hit.u, 0), dv = Dual::variable(found->hit.v, 1);
        auto sp = geo::evaluate(d.surface.shape, du, dv);
        geo::bind_globals(nev, ts.normal_in[found->object], sp, du, dv, 1e-3, 1e-3, {0, 0, 0});
        nev.run();
        const auto& Nreg = *d.displacement.hit.find_output("N");
        No = {nev.reg(Nreg[0]).v, nev.reg(Nreg[1]).v, nev.reg(Nreg[2]).v};
      }
      V3 N = world_normal ? norm(No) : norm(xform_normal(d.to_object, No));
      if (dot(N, dir) > 0) N = mul(N, -1);  // face the viewer for shading and shadows
      // Surface shading in double: lights as inputs.
      tape::Evaluator<double>& sev = *ts.shade[found->object];
      const ShadeSlots& sl = d.slots;
      auto set1 = [&](tape::Reg r, double value) {
        if (r != tape::kNoReg) sev.reg(r) = value;
      };
      auto set3 = [&](const ShadeSlots::R3& r, V3 v) {
        for (int c = 0; c < 3; ++c) set1(r[c], v[c]);
      };
      set3(sl.P, P);
      set3(sl.N, N);
      set3(sl.Ng, N);
      set3(sl.I, sub(P, cam.eye));
      set3(sl.E, cam.eye);
      set3(sl.Cs, {1, 1, 1});
      set3(sl.Os, {1, 1, 1});
      set3(sl.ambient, ambient);
      set1(sl.u, found->hit.u);
      set1(sl.v, found->hit.v);
      set1(sl.s, found->hit.u);
      set1(sl.t, found->hit.v);
      int li = 0;
      for (const scene::Light& l : s.lights) {
        if (l.type == "ambient") continue;
        V3 L = l.type == "point" ? sub(l.from, P) : sub(l.from, l.to);
        V3 cl = mul(l.color, l.intensity);
        if (l.type == "point") cl = mul(cl, 1.0 / std::max(dot(L, L), 1e-300));
        if (s.render.shadows && sl.reads_cl[li] && dot(L, N) > 0) {
          // Offset along the normal, from the bounds' errors: the hit point is
          // within hit.error of the surface, and the shadow ray's own leaves
          // are boxes up to tolerance_px footprints wide (their diagonal),
          // one of which may hold its start. Meshes have no such bound: they
          // use the leaf term alone.
          double fp0 = px * found->hit.t * std::sqrt(dot(dir, dir));
          double off = found->hit.error * d.max_scale +
                       std::sqrt(3.0) * d.surface.tolerance_px * fp0 + 1e-9 * std::sqrt(dot(P, P));
          V3 o = add(P, mul(N, off));
          double tmax = l.type == "point" ? 1.0 : 1e300;
          ++ts.rays;
          if (trace(ts, o, L, px * found->hit.t, 0.0, true, tmax)) cl = {0, 0, 0};
        }
        set3(sl.L[li], L);
        set3(sl.Cl[li], cl);
        ++li;
      }
      sev.run();
      const auto& ci = *sl.Ci;
      const auto& oi = *sl.Oi;
      for (int c = 0; c < 3; ++c) acc[c] += sev.reg(ci[c]);
      acc[3] += (sev.reg(oi[0]) + sev.reg(oi[1]) + sev.reg(oi[2])) / 3.0;
      if (k == 0) {
        out[4] = static_cast<float>(found->hit.t * dot(dir, f));
        out[5] = static_cast<float>(N[0]);
        out[6] = static_cast<float>(N[1]);
        out[7] = static_cast<float>(N[2]);
      }
    }
    for (int c = 0; c < 4; ++c) out[c] = static_cast<float>(acc[c] / spp);
    if (out[3] == 0.0f && out[4] == 0.0f) out[4] = std::numeric_limits<float>::infinity();
    out[8] = static_cast<float>(boxes() - evals0);
  };

  int threads = im.threads;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
  // Blocks of the scene's tile size; a small region (a farm tile) is cut
  // finer so that every thread has work. Pixels do not depend on blocks.
  int tile = s.render.tile;
  while (tile > 8 &&
         ((img.width + tile - 1) / tile) * ((img.height + tile - 1) / tile) < 4 * threads)
    tile /= 2;
  int tiles_x = (img.width + tile - 1) / tile, tiles_y = (img.height + tile - 1) / tile;
  std::atomic<bool> failed{false};
  std::atomic<int> tiles_done{0};
  std::atomic<std::uint64_t> rays_done{0};
  std::string failure;
  tbb::parallel_for(0, tiles_x * tiles_y, [&](int ti) {
    if (cancel && cancel->load(std::memory_order_relaxed)) return;
    ThreadState& ts = *tls.local();
    int tx = (ti % tiles_x) * tile, ty = (ti / tiles_x) * tile;
    int tw = std::min(tile, img.width - tx), th = std::min(tile, img.height - ty);
    // Rays in the scene's order within the tile (the cache's coherence);
    // pixels do not depend on it.
    tile_order(im.order, tw, th, ts.order);
    for (auto [ox, oy] : ts.order) {
      int x = tx + ox, y = ty + oy;
      try {
        std::uint64_t r0 = ts.rays;
        shade_pixel(ts, crop[0] + x, crop[1] + y, img.at(x, y));
        rays_done += ts.rays - r0;
      } catch (const std::exception& e) {
        if (!failed.exchange(true)) failure = e.what();
      }
    }
    int done = ++tiles_done;
    if (progress) progress(done, tiles_x * tiles_y, rays_done.load());
  });
  if (failed) throw std::runtime_error(failure);
  if (cancel && cancel->load()) throw Cancelled();
  for (auto& ts : tls) {
    stats.rays += ts->rays;
    stats.range_evals += ts->stats.range_evals;
    stats.boxes_tested += ts->stats.boxes_tested;
    stats.unresolved_cells += ts->stats.unresolved;
    stats.cache_hits += ts->stats.cache_hits;
    stats.cache_misses += ts->stats.cache_misses;
    stats.cache_evals_saved += ts->stats.cache_hits;
    if (ts->cache) {
      stats.cache_evictions += ts->cache->stats().evictions;
      stats.cache_sweeps += ts->cache->stats().sweeps;
      stats.cache_peak_bytes += ts->cache->peak_bytes();
      ts->cache->stats() = CacheStats{};
    }
    // Per call: the thread states (and their caches) live on.
    ts->rays = 0;
    ts->stats = IntersectStats{};
  }
  if (!im.tessellate) stats.geometry_bytes += stats.cache_peak_bytes;
  stats.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  stats.peak_rss_bytes = static_cast<std::uint64_t>(ru.ru_maxrss) * 1024;
  stats.cache_limit_bytes = s.render.cache_bytes;
  return img;
}

std::vector<ShaderError> check_shaders(const scene::Scene& s) {
  std::vector<ShaderError> out;
  int lights = 0;
  for (const scene::Light& l : s.lights) lights += l.type != "ambient";
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const scene::Object& o = s.objects[i];
    M4 to_object = inverse(o.transform.matrix());
    for (int slot = 0; slot < 2; ++slot) {
      const scene::ShaderRef& ref = slot == 0 ? o.displacement : o.surface;
      if (ref.shader.empty()) continue;
      try {
        compile_ref(s, ref, "", slot == 0 ? 0 : lights, to_object);
      } catch (const ShaderCompileError& e) {
        ShaderError err;
        err.path = "objects[" + std::to_string(i) + "]." + (slot == 0 ? "displacement" : "surface");
        err.text = e.what();
        if (const lang::Diagnostic* d = e.diagnostics.first_error()) {
          err.file = d->file;
          err.message = d->message;
          err.line = static_cast<int>(d->line);
          err.column = static_cast<int>(d->column);
        } else {
          err.message = e.what();
        }
        out.push_back(std::move(err));
      }
    }
  }
  return out;
}

Renderer::Renderer(const scene::Scene& s, const RenderOptions& opt)
    : impl_(std::make_unique<Impl>(s, opt)) {}
Renderer::~Renderer() = default;

std::uint64_t Renderer::geometry_bytes() const {
  std::uint64_t b = impl_->bvh->bvh_bytes();
  if (!impl_->tessellate)
    for (auto& ts : impl_->tls)
      if (ts->cache) b += ts->cache->peak_bytes();
  return b;
}

Image render(const scene::Scene& s, const RenderOptions& opt, RenderStats& stats) {
  auto t0 = std::chrono::steady_clock::now();
  Renderer r(s, opt);
  Image img = r.render(opt.crop, stats, opt.progress);
  stats.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return img;
}

void write_exr(const Image& img, const std::string& path) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw std::runtime_error("cannot create " + path + ": " + OIIO::geterror());
  OIIO::ImageSpec spec(img.width, img.height, Image::kChannels, OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "cost"};
  spec.alpha_channel = 3;
  spec.z_channel = 4;
  spec.attribute("compression", "zip");
  if (!out->open(path, spec))
    throw std::runtime_error("cannot write " + path + ": " + out->geterror());
  if (!out->write_image(OIIO::TypeDesc::FLOAT, img.pixels.data())) {
    throw std::runtime_error("cannot write " + path + ": " + out->geterror());
  }
  out->close();
}

void write_png(const Image& img, const std::string& path) {
  std::vector<unsigned char> px(static_cast<std::size_t>(img.width) * img.height * 4);
  auto srgb = [](double c) {
    c = std::clamp(c, 0.0, 1.0);
    c = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
    return static_cast<unsigned char>(std::lround(c * 255));
  };
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const float* p = img.at(x, y);
      unsigned char* q = &px[(static_cast<std::size_t>(y) * img.width + x) * 4];
      for (int c = 0; c < 3; ++c) q[c] = srgb(p[c]);
      q[3] = static_cast<unsigned char>(std::lround(std::clamp(double(p[3]), 0.0, 1.0) * 255));
    }
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw std::runtime_error("cannot create " + path + ": " + OIIO::geterror());
  OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::UINT8);
  if (!out->open(path, spec) || !out->write_image(OIIO::TypeDesc::UINT8, px.data())) {
    throw std::runtime_error("cannot write " + path + ": " + out->geterror());
  }
  out->close();
}

}  // namespace relief::render
