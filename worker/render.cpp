// relief render (render.h): a Renderer's construction (settings, shaders,
// world boxes, the BVH and the tessellation baseline) and its render calls
// (tiles in parallel, a pixel's camera samples, the normal and surface
// shading of a hit, shadow rays), with the per-thread state that carries
// over between calls. The camera (camera.h), the lights (lights.h) and the
// tessellated meshes (tessellate.h) live in files of their own.
#include "worker/render.h"

#include <sys/resource.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>

#include "proto/scene_shaders.h"
#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/fp.h"
#include "shaders/range/transform.h"
#include "shaders/tape/eval.h"
#include "worker/analytic.h"
#include "worker/camera.h"
#include "worker/embree_scene.h"
#include "worker/intersect.h"
#include "worker/lights.h"
#include "worker/mesh.h"
#include "worker/tessellate.h"
#include "worker/vector_math.h"

namespace relief::render {
namespace {

/// Rays start this far along themselves: past the surface they leave.
constexpr double kRayTmin = 1e-9;
/// A shadow ray's start moves off the surface by this much of |P| too (the
/// rounding of P itself).
constexpr double kShadowOffsetRelative = 1e-9;
/// A world box is padded by this much of its coordinates' size: its corners
/// were mapped to world in double, each rounded.
constexpr double kWorldBoxPad = 1e-9;
/// A root cell whose box is unbounded is split this many levels deep (4^6 =
/// 4096 cells) before the object's box is given up as unbounded.
constexpr int kMaxBoxSplitDepth = 6;
/// The NaN warning samples the displacement on a grid of this many cells a
/// side (17 x 17 points).
constexpr int kNanSampleCells = 16;
/// A small region is cut into tiles no smaller than this many pixels a side
/// to give every thread work...
constexpr int kMinTileSide = 8;
/// ...until there are this many tiles per thread.
constexpr int kTilesPerThread = 4;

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

/// Writes a sample's values into a surface tape's input registers, skipping
/// the ones the tape does not read (kNoReg).
struct ShadeInputs {
  tape::Evaluator<double>& ev;
  void set(tape::Reg r, double value) const {
    if (r != tape::kNoReg) ev.reg(r) = value;
  }
  void set(const ShadeSlots::R3& r, const Vec3<double>& value) const {
    for (int c = 0; c < 3; ++c) set(r[c], value[c]);
  }
};

struct ObjectData {
  DisplacedSurface surface;
  shading::CompiledShader displacement;
  std::optional<shading::CompiledShader> shader;  ///< surface shader
  ShadeSlots slots;                               ///< its shade tape's registers
  Transform to_world, to_object;
  double max_scale = 1;
  bool undisplaced = false;  ///< no displacement shader: exact analytic intersection
  /// The tessellation baseline's mesh; none with direct geometry, and for
  /// undisplaced objects, which stay analytic.
  std::optional<TessellatedSurface> tessellation;
  /// A mesh object's triangles (worker/mesh.h), each its own displaced
  /// surface and Embree primitive, with their world boxes.
  std::shared_ptr<const TriangleMesh> mesh;
  std::vector<std::array<double, 6>> prim_boxes;
  /// The tessellation's triangles per mesh triangle (a hit's triangle over
  /// this is the mesh triangle it lies on).
  unsigned tessellated_per_prim = 1;

  /// The base surface of the hit's primitive: the object's shape, or the
  /// mesh triangle the hit lies on.
  geo::ShapeParams shape_at(const Hit& hit) const {
    if (!mesh) return surface.shape;
    return triangle_shape(*mesh, tessellation ? hit.prim / tessellated_per_prim : hit.prim);
  }
};

using scene::compile_ref;  // proto/scene_shaders.h: the coordinator compiles the same way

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
  // The counters since the last merge_into.
  std::uint64_t rays = 0;
  IntersectStats intersect_stats;
  // The current ray, in world space, and the objects' data.
  const std::vector<ObjectData>* objs = nullptr;
  WorldRay ray;
  double tmin = kRayTmin;
  std::vector<Hit> last;                   ///< per object: its last accepted hit
  Hit pending;                             ///< the last intersect()'s hit...
  unsigned pending_object = 0;             ///< ...and its object
  std::vector<std::pair<int, int>> order;  ///< scratch: a tile's pixels in ray order

  Ray object_ray(unsigned i, double tmax) const;
  std::optional<CandidateHit> intersect(unsigned object, unsigned prim, double tmax) override;
  void accept() override { last[pending_object] = pending; }
  bool occluded(unsigned object, unsigned prim, double tmax) override;
  /// The object's intersector, on the primitive's triangle for a mesh.
  Intersector& intersector(unsigned object, unsigned prim);
  /// The cell boxes this thread's rays have used, from the cache or
  /// evaluated: the same count with any cache.
  std::uint64_t boxes_used() const {
    return intersect_stats.cache_hits + intersect_stats.cache_misses;
  }
  /// Adds the counters (and the cache's) to `stats` and starts them over;
  /// the state itself, caches included, lives on for the next call.
  void merge_into(RenderStats& stats);
};

struct Found {
  std::size_t object;
  Hit hit;
};

Ray ThreadState::object_ray(unsigned i, double tmax) const {
  const ObjectData& od = (*objs)[i];
  Ray r;
  r.o = od.to_object.point(ray.origin);
  r.d = od.to_object.vector(ray.dir);
  r.tmin = tmin;
  r.tmax = tmax;
  r.footprint0 = ray.footprint0 / od.max_scale;
  r.footprint1 = ray.footprint1 / od.max_scale;
  return r;
}

Intersector& ThreadState::intersector(unsigned i, unsigned prim) {
  const ObjectData& od = (*objs)[i];
  Intersector& is = *isect[i];
  if (od.mesh) is.select(triangle_shape(*od.mesh, prim), prim);
  return is;
}

std::optional<CandidateHit> ThreadState::intersect(unsigned i, unsigned prim, double tmax) {
  const ObjectData& od = (*objs)[i];
  Ray r = object_ray(i, tmax);
  std::optional<Hit> h =
      od.undisplaced
          ? intersect_analytic(od.mesh ? triangle_shape(*od.mesh, prim) : od.surface.shape, r)
          : intersector(i, prim).closest(r, intersect_stats);
  if (!h) return std::nullopt;
  h->prim = prim;
  // A candidate that does not win leaves the object's last hit as it was:
  // the last one kept is the BVH's answer's (EmbreeScene records which).
  // An analytic hit is a point of the surface; the intersector's carries
  // its window (Hit::limit).
  const bool exact = od.undisplaced || h->refined;
  const CandidateHit c{h->t, exact ? h->t : h->limit, exact};
  pending = *h;
  pending_object = i;
  return c;
}

bool ThreadState::occluded(unsigned i, unsigned prim, double tmax) {
  const ObjectData& od = (*objs)[i];
  Ray r = object_ray(i, tmax);
  if (od.undisplaced)
    return intersect_analytic(od.mesh ? triangle_shape(*od.mesh, prim) : od.surface.shape, r)
        .has_value();
  return intersector(i, prim).occluded(r, intersect_stats);
}

void ThreadState::merge_into(RenderStats& stats) {
  stats.rays += rays;
  stats.range_evals += intersect_stats.range_evals;
  stats.boxes_tested += intersect_stats.boxes_tested;
  stats.unresolved_cells += intersect_stats.unresolved;
  stats.leaves += intersect_stats.leaves;
  stats.leaf_depth_sum += intersect_stats.leaf_depth_sum;
  stats.max_depth_leaves += intersect_stats.max_depth_leaves;
  stats.finer_leaves += intersect_stats.finer_leaves;
  stats.near_misses += intersect_stats.near_misses;
  stats.uncrossed_walls += intersect_stats.uncrossed_walls;
  stats.sampled_flagged += intersect_stats.sampled_flagged;
  stats.spurious_walls += intersect_stats.spurious_walls;
  stats.leaf_depth_max = std::max(stats.leaf_depth_max, intersect_stats.leaf_depth_max);
  stats.cache_hits += intersect_stats.cache_hits;
  stats.cache_misses += intersect_stats.cache_misses;
  stats.cache_evals_saved += intersect_stats.cache_hits;
  if (cache) {
    stats.cache_evictions += cache->stats().evictions;
    stats.cache_sweeps += cache->stats().sweeps;
    stats.cache_peak_bytes += cache->peak_bytes();
    cache->stats() = CacheStats{};
  }
  rays = 0;
  intersect_stats = IntersectStats{};
}

/// The object's box in world space: the union of range boxes over cells of
/// the parameter domain (the root cell, split further where a box is
/// unbounded, e.g. where normalize(N) over a whole sphere meets the zero
/// vector), its corners mapped to world and padded for the rounding of that
/// map. A box still unbounded after 4096 cells stays unbounded.
void cell_union(Intersector& is, double u0, double u1, double v0, double v1, int depth, Box& acc,
                bool& unbounded, const std::atomic<bool>* cancel) {
  // Each cell is one evaluation, up to the instruction budget: the set-up
  // stops between them when cancelled.
  if (cancel && cancel->load(std::memory_order_relaxed)) throw Cancelled();
  Box b = is.bound(u0, u1, v0, v1);
  acc.maybe_nan |= b.maybe_nan;
  if (b.unbounded()) {
    if (depth >= kMaxBoxSplitDepth) {
      unbounded = true;
      return;
    }
    double mu = 0.5 * (u0 + u1), mv = 0.5 * (v0 + v1);
    cell_union(is, u0, mu, v0, mv, depth + 1, acc, unbounded, cancel);
    cell_union(is, mu, u1, v0, mv, depth + 1, acc, unbounded, cancel);
    cell_union(is, u0, mu, mv, v1, depth + 1, acc, unbounded, cancel);
    cell_union(is, mu, u1, mv, v1, depth + 1, acc, unbounded, cancel);
    return;
  }
  for (int k = 0; k < 3; ++k) {
    acc.lo[k] = std::min(acc.lo[k], b.lo[k]);
    acc.hi[k] = std::max(acc.hi[k], b.hi[k]);
  }
}

std::array<double, 6> world_box(Intersector& is, const ObjectData& d, bool& maybe_nan,
                                const std::atomic<bool>* cancel) {
  Box b;
  b.lo = {fp::kInf, fp::kInf, fp::kInf};
  b.hi = {-fp::kInf, -fp::kInf, -fp::kInf};
  bool unbounded = false;
  cell_union(is, 0, 1, 0, 1, 0, b, unbounded, cancel);
  maybe_nan = b.maybe_nan;
  if (unbounded) return {-fp::kInf, -fp::kInf, -fp::kInf, fp::kInf, fp::kInf, fp::kInf};
  std::array<double, 6> w{fp::kInf, fp::kInf, fp::kInf, -fp::kInf, -fp::kInf, -fp::kInf};
  for (int c = 0; c < 8; ++c) {
    Vec3<double> corner{c & 1 ? b.hi[0] : b.lo[0], c & 2 ? b.hi[1] : b.lo[1],
                        c & 4 ? b.hi[2] : b.lo[2]};
    Vec3<double> q = d.to_world.point(corner);
    for (int k = 0; k < 3; ++k) {
      w[k] = std::min(w[k], q[k]);
      w[3 + k] = std::max(w[3 + k], q[k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    double pad = kWorldBoxPad * (std::fabs(w[k]) + std::fabs(w[3 + k]) + 1e-300);
    w[k] -= pad;
    w[3 + k] += pad;
  }
  return w;
}

/// Where the displacement is NaN at a point of a grid over (u, v), as
/// "u=..., v=..." (the first such point, v slowest); empty where none is.
/// The bound saying "may be NaN" is not enough: loose bounds say it too
/// (sqrt of a square whose range dips below 0).
std::string nan_sample(Intersector& is, const std::atomic<bool>* cancel) {
  for (int j = 0; j <= kNanSampleCells; ++j)
    for (int k = 0; k <= kNanSampleCells; ++k) {
      if (cancel && cancel->load(std::memory_order_relaxed)) throw Cancelled();
      double u = k / double(kNanSampleCells), v = j / double(kNanSampleCells);
      const std::optional<Vec3<double>> p = is.try_point(u, v);
      if (!p) continue;  // over the instruction budget: no answer here
      if (std::isnan(p->x) || std::isnan(p->y) || std::isnan(p->z))
        return "u=" + std::to_string(u) + ", v=" + std::to_string(v);
    }
  return "";
}

/// Whether Embree may be handed this ray: every component of its origin and
/// direction finite and within kMaxRayCoordinate, a direction that is not
/// zero, and a tmax that is not NaN. A hit far out on a wild displacement,
/// or a light that far away, makes rays that fail it: they miss.
bool traceable(const WorldRay& ray, double tmax) {
  bool nonzero = false;
  for (int k = 0; k < 3; ++k) {
    if (!(std::fabs(ray.origin[k]) <= kMaxRayCoordinate)) return false;
    if (!(std::fabs(ray.dir[k]) <= kMaxRayCoordinate)) return false;
    nonzero |= ray.dir[k] != 0;
  }
  return nonzero && !std::isnan(tmax);
}

BoundsDomain bounds_domain(const std::string& name) {
  return name == "affine"     ? BoundsDomain::kAffine
         : name == "interval" ? BoundsDomain::kInterval
                              : BoundsDomain::kReducedAffine;
}

/// This process's peak resident set, in bytes.
std::uint64_t peak_rss_bytes() {
  constexpr std::uint64_t kBytesPerKiB = 1024;  // Linux gives ru_maxrss in KiB
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<std::uint64_t>(ru.ru_maxrss) * kBytesPerKiB;
}

/// The first error of a render call's pixels, from any thread.
struct FirstFailure {
  std::atomic<bool> failed{false};
  std::string message;
  void record(const std::exception& e) {
    if (!failed.exchange(true)) message = e.what();
  }
};

/// What shading a camera sample gives its pixel.
struct ShadedSample {
  Vec3<double> color;   ///< Ci
  double alpha;         ///< the mean of Oi
  Vec3<double> normal;  ///< the shading normal, facing the viewer
};

constexpr const char* kNoDisplacement = "displacement none() { }";
constexpr const char* kDefaultSurface =
    "surface defaultsurface() { normal Nf = faceforward(normalize(N), I); "
    "Oi = Os; Ci = Os * Cs * (ambient() + diffuse(Nf)); }";

/// The err stats over the hit pixels, reduced in pixel order in one thread
/// (the same for any thread count); NaN propagates (a pixel without a bound
/// leaves the image without one).
void error_stats(const image::Image& img, const std::vector<std::uint8_t>& hit,
                 RenderStats& stats) {
  double max = 0, sum = 0;
  std::uint64_t n = 0;
  for (std::size_t i = 0; i < hit.size(); ++i) {
    if (!hit[i]) continue;
    double e = img.err[i];
    max = std::isnan(e) || std::isnan(max) ? std::numeric_limits<double>::quiet_NaN()
                                           : std::max(max, e);
    sum += e;
    ++n;
  }
  stats.err_max_px = max;
  stats.err_mean_px = n > 0 ? sum / n : 0.0;
  stats.err_pixels = n;
}

}  // namespace

struct Renderer::Impl {
  Impl(const scene::Scene& scene_in, const RenderOptions& opt_in);
  /// with_cache: a render thread's state, with a share of the cache budget.
  std::unique_ptr<ThreadState> make_state(bool with_cache) const;

  // Construction, in order.
  void resolve_settings();
  void compile_objects();
  /// Throws Cancelled when RenderOptions::setup_cancel is raised.
  void check_setup_cancel() const;
  /// The objects' world boxes for the BVH, with a warning per object whose
  /// displacement is NaN somewhere.
  std::vector<std::array<double, 6>> world_boxes();
  /// The tessellation baseline's meshes (nullptr: the object's box).
  std::vector<const Mesh*> tessellate_objects();
  void load_object_mesh(std::size_t i, ObjectData& d);
  /// The mesh objects' models and their triangles' boxes (either geometry
  /// keeps them), and a tessellation's shading arrays.
  std::uint64_t mesh_bytes() const {
    std::uint64_t b = 0;
    for (const ObjectData& d : objs) {
      if (d.mesh) b += d.mesh->bytes() + d.prim_boxes.size() * sizeof(d.prim_boxes[0]);
      if (d.tessellation)
        b += (d.tessellation->normals.size() + d.tessellation->uvs.size()) * sizeof(float);
    }
    return b;
  }
  std::array<double, 6> mesh_boxes(ThreadState& ts, std::size_t i, bool& nan);

  // A render call, in order.
  void report_setup_once(RenderStats& stats);
  Region checked_region(const std::optional<Region>& crop) const;
  void render_tiles(Image& img, std::vector<std::uint8_t>& hit, const Region& region,
                    const ProgressCallback& progress, const std::atomic<bool>* cancel);
  void collect_stats(RenderStats& stats, std::chrono::steady_clock::time_point start);

  // Tiles, pixels and samples.
  int tile_side(int width, int height) const;
  void shade_pixel(ThreadState& ts, int x, int y, float* out, float& err, std::uint8_t& hit) const;
  float error_px(const Found& found, const WorldRay& ray) const;
  ShadedSample shade_hit(ThreadState& ts, const WorldRay& ray, const Found& found) const;
  Vec3<double> surface_normal(ThreadState& ts, const Found& found) const;
  Vec3<double> displacement_normal(ThreadState& ts, const Found& found) const;
  bool shadowed(ThreadState& ts, const WorldRay& ray, const Found& found, const Vec3<double>& P,
                const Vec3<double>& N, const Vec3<double>& L, double tmax) const;
  std::optional<Found> closest_hit(ThreadState& ts, const WorldRay& ray) const;
  bool any_hit(ThreadState& ts, const WorldRay& ray, double tmax) const;

  scene::Scene s;
  RenderOptions opt;
  BoundsDomain dom = BoundsDomain::kReducedAffine;
  bool use_tessellation = false;
  int tessellation_n = 256;  ///< the grid is N x N cells
  bool err_output = false;   ///< the scene's outputs name "err"
  SceneLights lights;
  Camera camera;
  std::vector<ObjectData> objs;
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
    : s(scene_in), opt(opt_in), lights(s.lights), camera(s.camera, opt.spp.value_or(s.camera.spp)) {
  resolve_settings();
  compile_objects();
  std::vector<std::array<double, 6>> boxes = world_boxes();
  std::vector<const Mesh*> meshes = tessellate_objects();
  check_setup_cancel();
  std::vector<const std::vector<std::array<double, 6>>*> prims(objs.size(), nullptr);
  for (std::size_t i = 0; i < objs.size(); ++i)
    if (objs[i].mesh && !meshes[i]) prims[i] = &objs[i].prim_boxes;
  bvh = std::make_unique<EmbreeScene>(boxes, meshes, prims);
}

/// The scene's render settings under the options; throws on a cache policy
/// or ray order it does not know.
void Renderer::Impl::resolve_settings() {
  dom = bounds_domain(opt.bounds.value_or(s.render.bounds));
  threads = opt.threads > 0 ? opt.threads : tbb::info::default_concurrency();
  long long limit = s.render.cache_bytes;
  thread_limit = limit < 0 ? -1 : limit / threads;
  if (!parse_cache_policy(s.render.cache_policy, policy))
    throw std::runtime_error("render: cache_policy must be paper or clock");
  if (!parse_ray_order(s.render.ray_order, order))
    throw std::runtime_error("render: ray_order must be scanline, morton or hilbert");
  use_tessellation = s.render.geometry == "tessellate";
  tessellation_n = std::max(1, s.render.tessellation);
  err_output = std::find(s.outputs.begin(), s.outputs.end(), "err") != s.outputs.end();
}

void Renderer::Impl::check_setup_cancel() const {
  if (opt.setup_cancel && opt.setup_cancel->load(std::memory_order_relaxed)) throw Cancelled();
}

namespace {

/// The object's shader in `slot`, compiled; its errors name the object, as
/// the coordinator's check does ("objects[1].surface.params.Km: ...").
shading::CompiledShader compile_slot(const scene::Scene& s, std::size_t i, const char* slot,
                                     const scene::ShaderRef& ref, const char* fallback, int lights,
                                     const Matrix4& to_object, lang::ShaderKind kind,
                                     std::set<std::string>& probed) {
  try {
    return compile_ref(s, ref, fallback, lights, to_object, kind, &probed);
  } catch (const scene::ShaderCompileError& e) {
    if (e.where.empty()) throw;
    throw std::runtime_error("objects[" + std::to_string(i) + "]." + slot + e.where + ": " +
                             e.what());
  }
}

}  // namespace

/// Every object's shaders, compiled once (specialized to its parameters),
/// and its surface for the intersector.
void Renderer::Impl::compile_objects() {
  const int shader_lights = static_cast<int>(lights.direct.size());
  objs = std::vector<ObjectData>(s.objects.size());
  std::set<std::string> probed;  // a shader shared by many objects is probed once
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    check_setup_cancel();
    const scene::Object& o = s.objects[i];
    ObjectData& d = objs[i];
    d.to_world = Transform(o.transform.matrix());
    d.to_object = d.to_world.inverse();
    d.max_scale = std::max({std::fabs(o.transform.scale[0]), std::fabs(o.transform.scale[1]),
                            std::fabs(o.transform.scale[2])});
    d.displacement = compile_slot(s, i, "displacement", o.displacement, kNoDisplacement, 0,
                                  d.to_object.matrix(), lang::ShaderKind::kDisplacement, probed);
    d.shader = compile_slot(s, i, "surface", o.surface, kDefaultSurface, shader_lights,
                            d.to_object.matrix(), lang::ShaderKind::kSurface, probed);
    d.slots = ShadeSlots(d.shader->shade, shader_lights);
    d.surface.shape = shape_of(o.shape);
    d.undisplaced = o.displacement.shader.empty();
    if (o.shape.type == "mesh") {
      load_object_mesh(i, d);
    }
    d.surface.shader = &d.displacement;
    d.surface.tolerance_px = opt.tolerance_px.value_or(s.render.tolerance_px);
    d.surface.domain = dom;
    d.surface.all_hits = opt.all_hits;
  }
}

/// A mesh object's model: a farm job's blob, or the file beside the scene;
/// its triangles' notes (and UVs a shader reads but the model lacks) become
/// warnings. Errors name the object.
void Renderer::Impl::load_object_mesh(std::size_t i, ObjectData& d) {
  const scene::Shape& sh = s.objects[i].shape;
  const std::string where = "objects[" + std::to_string(i) + "].shape.file";
  MeshOptions mo;
  mo.crease_angle_deg = sh.crease_angle;
  try {
    std::string path;
    if (!sh.blob.empty()) {
      if (!s.blob_path) throw std::runtime_error(sh.file + ": the model's blob cannot be had here");
      path = s.blob_path(sh.blob);
    } else if (s.base_dir.empty()) {
      // A farm job (no folder): its models come as blobs, never from a path
      // on the worker, absolute or not.
      throw std::runtime_error(sh.file + ": a farm job names each model by its blob");
    } else {
      path = (std::filesystem::path(s.base_dir) / sh.file).string();
    }
    d.mesh = MeshCache::process().get(path, sh.file, mo);
  } catch (const Cancelled&) {
    throw;
  } catch (const std::exception& e) {
    throw std::runtime_error(where + ": " + e.what());
  }
  for (const std::string& n : d.mesh->notes)
    warnings.push_back("objects[" + std::to_string(i) + "]: " + n);
  d.surface.shape = triangle_shape(*d.mesh, 0);
  if (!d.mesh->has_st) {
    auto reads_st = [](const tape::Tape& tp) {
      const geo::GlobalInputs in(tp);
      return in.scalar[geo::GlobalInputs::kS] != tape::kNoReg ||
             in.scalar[geo::GlobalInputs::kT] != tape::kNoReg;
    };
    bool reads = reads_st(d.displacement.bound) || reads_st(d.shader->shade);
    if (reads)
      warnings.push_back("objects[" + std::to_string(i) + "]: " + sh.file +
                         " has no texture coordinates: s and t are 0 on it, and its shaders read "
                         "them");
  }
}

std::vector<std::array<double, 6>> Renderer::Impl::world_boxes() {
  std::vector<std::array<double, 6>> boxes;
  auto ts = make_state(false);
  std::uint64_t evals = 0;
  for (std::size_t i = 0; i < objs.size(); ++i) {
    bool nan = false;
    if (objs[i].mesh) {
      boxes.push_back(mesh_boxes(*ts, i, nan));
      evals += objs[i].mesh->triangles();
    } else {
      boxes.push_back(world_box(*ts->isect[i], objs[i], nan, opt.setup_cancel));
      ++evals;
    }
    if (!nan || objs[i].undisplaced) continue;
    std::string where = nan_sample(*ts->isect[i], opt.setup_cancel);
    if (!where.empty()) {
      warnings.push_back("objects[" + std::to_string(i) + "]: the displacement is NaN at " + where +
                         " (e.g. sqrt or log of a negative number); where it is NaN the "
                         "surface has a hole, with either geometry");
    }
  }
  setup_evals = evals;
  return boxes;
}

/// A mesh object's triangles' world boxes (ObjectData::prim_boxes) and
/// their union; `nan` when the displacement may be NaN on one (the first
/// such triangle is left selected for the NaN sampling).
std::array<double, 6> Renderer::Impl::mesh_boxes(ThreadState& ts, std::size_t i, bool& nan) {
  ObjectData& d = objs[i];
  std::array<double, 6> all{fp::kInf, fp::kInf, fp::kInf, -fp::kInf, -fp::kInf, -fp::kInf};
  d.prim_boxes.resize(d.mesh->triangles());
  int nan_prim = -1;
  for (std::size_t t = 0; t < d.mesh->triangles(); ++t) {
    bool maybe_nan = false;
    d.prim_boxes[t] = world_box(ts.intersector(i, t), d, maybe_nan, opt.setup_cancel);
    if (maybe_nan && nan_prim < 0) nan_prim = static_cast<int>(t);
    for (int k = 0; k < 3; ++k) {
      all[k] = std::min(all[k], d.prim_boxes[t][k]);
      all[3 + k] = std::max(all[3 + k], d.prim_boxes[t][3 + k]);
    }
  }
  nan = nan_prim >= 0;
  if (nan) ts.intersector(i, static_cast<unsigned>(nan_prim));
  return all;
}

std::vector<const Mesh*> Renderer::Impl::tessellate_objects() {
  std::vector<const Mesh*> meshes(objs.size(), nullptr);
  if (!use_tessellation) return meshes;
  for (std::size_t i = 0; i < objs.size(); ++i) {
    ObjectData& d = objs[i];
    if (d.undisplaced) continue;
    check_setup_cancel();
    if (d.mesh) {
      d.tessellation =
          tessellate_mesh(*d.mesh, d.displacement, d.to_world, tessellation_n, threads);
      d.tessellated_per_prim = static_cast<unsigned>(tessellation_n) * tessellation_n;
    } else {
      d.tessellation =
          tessellate(d.surface.shape, d.displacement, d.to_world, tessellation_n, threads);
    }
    meshes[i] = &d.tessellation->mesh;
  }
  return meshes;
}

/// The preparation's range evaluations and warnings go to the first call's
/// stats alone.
void Renderer::Impl::report_setup_once(RenderStats& stats) {
  if (counted_setup) return;
  stats.range_evals += setup_evals;
  stats.warnings.insert(stats.warnings.end(), warnings.begin(), warnings.end());
  counted_setup = true;
}

Region Renderer::Impl::checked_region(const std::optional<Region>& crop) const {
  const scene::Camera& cam = s.camera;
  Region region = crop.value_or(Region{0, 0, cam.width, cam.height});
  if (region[0] < 0 || region[1] < 0 || region[2] > cam.width || region[3] > cam.height ||
      region[0] >= region[2] || region[1] >= region[3]) {
    throw std::runtime_error("render: --crop must lie inside the image and be non-empty");
  }
  return region;
}

/// Blocks of the scene's tile size; a small region (a farm tile) is cut
/// finer so that every thread has work. Pixels do not depend on blocks.
int Renderer::Impl::tile_side(int width, int height) const {
  int tile = s.render.tile;
  while (tile > kMinTileSide &&
         ((width + tile - 1) / tile) * ((height + tile - 1) / tile) < kTilesPerThread * threads)
    tile /= 2;
  return tile;
}

void Renderer::Impl::render_tiles(Image& img, std::vector<std::uint8_t>& hit, const Region& region,
                                  const ProgressCallback& progress,
                                  const std::atomic<bool>* cancel) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
  const int tile = tile_side(img.width, img.height);
  const int tiles_x = (img.width + tile - 1) / tile, tiles_y = (img.height + tile - 1) / tile;
  FirstFailure failure;
  std::atomic<int> tiles_done{0};
  std::atomic<std::uint64_t> rays_done{0};
  tbb::parallel_for(0, tiles_x * tiles_y, [&](int ti) {
    if (cancel && cancel->load(std::memory_order_relaxed)) return;
    ThreadState& ts = *tls.local();
    int tx = (ti % tiles_x) * tile, ty = (ti / tiles_x) * tile;
    int tw = std::min(tile, img.width - tx), th = std::min(tile, img.height - ty);
    // Rays in the scene's order within the tile (the cache's coherence);
    // pixels do not depend on it.
    tile_order(order, tw, th, ts.order);
    for (auto [ox, oy] : ts.order) {
      // A pixel can take long (a shader near its budget): the cancel and an
      // earlier failure are looked at before each, not only per tile.
      if (failure.failed.load(std::memory_order_relaxed)) break;
      if (cancel && cancel->load(std::memory_order_relaxed)) break;
      int x = tx + ox, y = ty + oy;
      try {
        std::uint64_t r0 = ts.rays;
        const std::size_t i = static_cast<std::size_t>(y) * img.width + x;
        shade_pixel(ts, region[0] + x, region[1] + y, img.at(x, y), img.err[i], hit[i]);
        rays_done += ts.rays - r0;
      } catch (const std::exception& e) {
        failure.record(e);
      }
    }
    int done = ++tiles_done;
    if (progress) progress(done, tiles_x * tiles_y, rays_done.load());
  });
  if (failure.failed) throw std::runtime_error(failure.message);
  if (cancel && cancel->load()) throw Cancelled();
}

/// Every thread's counters into `stats` (the one place they merge), then
/// what the call as a whole measured.
void Renderer::Impl::collect_stats(RenderStats& stats,
                                   std::chrono::steady_clock::time_point start) {
  for (auto& ts : tls) ts->merge_into(stats);
  if (!use_tessellation) stats.geometry_bytes += stats.cache_peak_bytes;
  stats.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stats.peak_rss_bytes = peak_rss_bytes();
  stats.cache_limit_bytes = s.render.cache_bytes;
}

/// One pixel's channels: its camera samples' shading averaged; depth,
/// normal and err (with `hit`) from the first sample; the cost.
void Renderer::Impl::shade_pixel(ThreadState& ts, int x, int y, float* out, float& err,
                                 std::uint8_t& hit) const {
  // cost: the cell boxes the pixel's rays used, each a range evaluation
  // without the cache; read from it or not, the count is the same, so the
  // channel too is independent of cache, threads and crops.
  const std::uint64_t boxes_before = ts.boxes_used();
  const int spp = camera.spp();
  double acc[4] = {0, 0, 0, 0};
  for (int k = 0; k < spp; ++k) {
    WorldRay ray = camera.primary(x, y, k);
    ++ts.rays;
    std::optional<Found> found = closest_hit(ts, ray);
    if (!found) continue;
    ShadedSample sample = shade_hit(ts, ray, *found);
    for (int c = 0; c < 3; ++c) acc[c] += sample.color[c];
    acc[Image::kAlpha] += sample.alpha;
    if (k == 0) {
      out[Image::kDepth] = static_cast<float>(camera.depth(found->hit.t, ray.dir));
      for (int c = 0; c < 3; ++c) out[Image::kNormal + c] = static_cast<float>(sample.normal[c]);
      err = error_px(*found, ray);
      hit = 1;
    }
  }
  for (int c = 0; c < 4; ++c) out[c] = static_cast<float>(acc[c] / spp);
  // Nothing hit: an infinite depth.
  if (out[Image::kAlpha] == 0.0f && out[Image::kDepth] == 0.0f)
    out[Image::kDepth] = std::numeric_limits<float>::infinity();
  out[Image::kCost] = static_cast<float>(ts.boxes_used() - boxes_before);
}

/// The err channel at a camera ray's hit: Hit::first_error, a bound in
/// object space on the distance to where the ray first meets the surface, taken to world space
/// through the largest scale of the object's transform, in pixel footprints at the hit, and rounded
/// up (a double ulp, then to float) so that it stays a bound. A triangle of the tessellation
/// baseline has no sound bound (nothing bounds the surface between its
/// vertices): NaN.
float Renderer::Impl::error_px(const Found& found, const WorldRay& ray) const {
  const ObjectData& d = objs[found.object];
  if (d.tessellation) return std::numeric_limits<float>::quiet_NaN();
  double px = found.hit.first_error * d.max_scale / camera.footprint_at(found.hit.t, ray.dir);
  return fp::to_float_up(std::nextafter(px, fp::kInf));
}

/// The surface shader, in double, at a camera ray's hit: the hit's globals,
/// and per light its L and Cl (black where a shadow ray is occluded).
ShadedSample Renderer::Impl::shade_hit(ThreadState& ts, const WorldRay& ray,
                                       const Found& found) const {
  const ObjectData& d = objs[found.object];
  const ShadeSlots& sl = d.slots;
  const Vec3<double>& eye = ray.origin;
  Vec3<double> P = eye + ray.dir * found.hit.t;
  Vec3<double> N = surface_normal(ts, found);
  if (dot(N, ray.dir) > 0) N = N * -1.0;  // face the viewer for shading and shadows
  tape::Evaluator<double>& shader = *ts.shade[found.object];
  const ShadeInputs in{shader};
  in.set(sl.P, P);
  in.set(sl.N, N);
  in.set(sl.Ng, N);
  in.set(sl.I, P - eye);
  in.set(sl.E, eye);
  in.set(sl.Cs, Vec3<double>(1.0));
  in.set(sl.Os, Vec3<double>(1.0));
  in.set(sl.ambient, lights.ambient);
  if (d.mesh) {
    // A triangle's barycentric u, v and its interpolated s, t.
    auto sp = geo::evaluate(d.shape_at(found.hit), found.hit.u, found.hit.v,
                            geo::SurfaceNeeds{false, false, false, false});
    in.set(sl.u, sp.bu);
    in.set(sl.v, sp.bv);
    in.set(sl.s, sp.s);
    in.set(sl.t, sp.t);
  } else {
    in.set(sl.u, found.hit.u);
    in.set(sl.v, found.hit.v);
    in.set(sl.s, found.hit.u);
    in.set(sl.t, found.hit.v);
  }
  for (std::size_t li = 0; li < lights.direct.size(); ++li) {
    const Light& light = lights.direct[li];
    Vec3<double> L = light.toward(P);
    Vec3<double> cl = light.color_for(L);
    if (s.render.shadows && sl.reads_cl[li] && dot(L, N) > 0 &&
        shadowed(ts, ray, found, P, N, L, light.shadow_tmax()))
      cl = Vec3<double>(0.0);
    in.set(sl.L[li], L);
    in.set(sl.Cl[li], cl);
  }
  shader.run();
  const auto& ci = *sl.Ci;
  const auto& oi = *sl.Oi;
  ShadedSample sample;
  sample.color = {shader.reg(ci[0]), shader.reg(ci[1]), shader.reg(ci[2])};
  sample.alpha = (shader.reg(oi[0]) + shader.reg(oi[1]) + shader.reg(oi[2])) / 3.0;
  sample.normal = N;
  return sample;
}

/// The unit world-space normal at a hit (either orientation), from its one
/// source: a mesh's shading normal (tessellate.h, already in world space),
/// the shape's own (undisplaced objects), a wall's (the discontinuity rule:
/// the normal of the wall itself, not of the surface on either side of the
/// jump), or the displacement shader's N.
Vec3<double> Renderer::Impl::surface_normal(ThreadState& ts, const Found& found) const {
  const ObjectData& d = objs[found.object];
  const Hit& hit = found.hit;
  if (d.tessellation) return unit_or_zero(d.tessellation->shading_normal(hit));
  Vec3<double> object_normal;
  if (d.undisplaced) {
    object_normal = geo::evaluate(d.shape_at(hit), hit.u, hit.v).N;
  } else if (auto wall = hit.wall
                             ? ts.intersector(found.object, hit.prim)
                                   .wall_normal(hit.cell[0], hit.cell[1], hit.cell[2], hit.cell[3])
                             : std::nullopt) {
    object_normal = *wall;
  } else {
    object_normal = displacement_normal(ts, found);
  }
  return unit_or_zero(d.to_world.normal(object_normal));
}

/// The displacement shader's N (calculatenormal) at a hit, in object space:
/// the hit tape in Dual, whose derivatives give the displaced tangents.
Vec3<double> Renderer::Impl::displacement_normal(ThreadState& ts, const Found& found) const {
  const ObjectData& d = objs[found.object];
  tape::Evaluator<Dual>& hit_tape = *ts.normal[found.object];
  // On a mesh triangle's folded square, dP/dv vanishes at u = 0 (the corner
  // A): the normal is taken a hair inside.
  double u = d.mesh ? std::max(found.hit.u, geo::kFoldCornerU) : found.hit.u;
  Dual du = Dual::variable(u, 0), dv = Dual::variable(found.hit.v, 1);
  auto sp = geo::evaluate(d.shape_at(found.hit), du, dv);
  geo::bind_globals(hit_tape, ts.normal_in[found.object], sp, du, dv, {0, 0, 0});
  hit_tape.run();
  const auto& n = *d.displacement.hit.find_output("N");
  return {hit_tape.reg(n[0]).v, hit_tape.reg(n[1]).v, hit_tape.reg(n[2]).v};
}

/// Whether a shadow ray from the hit P towards L is occluded before tmax.
/// It starts offset along N by the bounds' errors: the hit point is within
/// hit.error of the surface, and the shadow ray's own leaves are boxes up
/// to tolerance_px footprints wide (their diagonal, sqrt 3 sides), one of
/// which may hold its start; a relative term covers the rounding of P.
/// Meshes have no such bound: they use the leaf term alone.
bool Renderer::Impl::shadowed(ThreadState& ts, const WorldRay& ray, const Found& found,
                              const Vec3<double>& P, const Vec3<double>& N, const Vec3<double>& L,
                              double tmax) const {
  const ObjectData& d = objs[found.object];
  double fp0 = camera.footprint_at(found.hit.t, ray.dir);
  double off = found.hit.error * d.max_scale + kBoxDiagonalPerSide * d.surface.tolerance_px * fp0 +
               kShadowOffsetRelative * std::sqrt(dot(P, P));
  WorldRay shadow;
  shadow.origin = P + N * off;
  shadow.dir = L;
  shadow.footprint0 = camera.secondary_footprint(found.hit.t);
  shadow.footprint1 = 0.0;
  ++ts.rays;
  return any_hit(ts, shadow, tmax);
}

std::optional<Found> Renderer::Impl::closest_hit(ThreadState& ts, const WorldRay& ray) const {
  if (!traceable(ray, kUnlimitedT)) return std::nullopt;
  ts.ray = ray;
  auto h = bvh->intersect(ray.origin, ray.dir, ts.tmin, kUnlimitedT, ts);
  if (!h) return std::nullopt;
  if (!h->mesh) return Found{h->object, ts.last[h->object]};
  // A triangle: (u, v) interpolated from its vertices.
  const ObjectData& d = objs[h->object];
  Found f{h->object, d.tessellation->hit(h->t, h->prim, h->b1, h->b2)};
  if (d.mesh) {
    // A mesh triangle's tessellation carries barycentric coordinates (of B
    // and C): back to its folded square.
    double b1 = f.hit.u, b2 = f.hit.v, u = b1 + b2;
    f.hit.u = u;
    f.hit.v = u > 0 ? b2 / u : 0.5;
  }
  return f;
}

bool Renderer::Impl::any_hit(ThreadState& ts, const WorldRay& ray, double tmax) const {
  if (!traceable(ray, tmax)) return false;
  ts.ray = ray;
  return bvh->occluded(ray.origin, ray.dir, ts.tmin, tmax, ts);
}

Image Renderer::render(const std::optional<Region>& crop, RenderStats& stats,
                       const ProgressCallback& progress, const std::atomic<bool>* cancel) {
  auto start = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  im.report_setup_once(stats);
  stats.geometry_bytes = im.bvh->bvh_bytes() + im.mesh_bytes();
  Region region = im.checked_region(crop);
  Image img;
  img.width = region[2] - region[0];
  img.height = region[3] - region[1];
  const std::size_t pixels = static_cast<std::size_t>(img.width) * img.height;
  img.pixels.assign(pixels * Image::kChannels, 0.0f);
  // The err plane is filled whether or not the scene asks for the channel:
  // the stats report it either way.
  img.err.assign(pixels, 0.0f);
  std::vector<std::uint8_t> hit(pixels, 0);
  im.render_tiles(img, hit, region, progress, cancel);
  im.collect_stats(stats, start);
  error_stats(img, hit, stats);
  if (!im.err_output) img.err = {};
  return img;
}

Renderer::Renderer(const scene::Scene& s, const RenderOptions& opt)
    : impl_(std::make_unique<Impl>(s, opt)) {}
Renderer::~Renderer() = default;

std::uint64_t Renderer::geometry_bytes() const {
  std::uint64_t b = impl_->bvh->bvh_bytes() + impl_->mesh_bytes();
  if (!impl_->use_tessellation)
    for (auto& ts : impl_->tls)
      if (ts->cache) b += ts->cache->peak_bytes();
  return b;
}

Image render(const scene::Scene& s, const RenderOptions& opt, RenderStats& stats,
             const std::optional<Region>& crop, const ProgressCallback& progress) {
  auto t0 = std::chrono::steady_clock::now();
  Renderer r(s, opt);
  Image img = r.render(crop, stats, progress);
  stats.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return img;
}

}  // namespace relief::render
