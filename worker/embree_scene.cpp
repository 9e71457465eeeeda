// The Embree adapter (embree_scene.h): user geometries for the objects'
// boxes, triangle meshes for tessellated ones, and the callbacks that hand
// each candidate object back to relief in double precision.
#include "worker/embree_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "shaders/range/fp.h"

namespace relief::render {

namespace {

/// The intersect context, extended with the query and the double-precision
/// closest t (Embree's float tfar only culls, rounded up).
struct Context {
  RTCIntersectContext base;
  SceneQuery* query;
  double best_t;
  unsigned best_id, best_prim;
  bool hit;
  /// The best hit's window (CandidateHit): a refined candidate before
  /// best_limit still wins over an unrefined best. Used only in a scene
  /// without Embree triangles (which Embree accepts by tfar alone).
  double best_limit;
  bool best_refined;
  bool windows;
};

/// How far along the ray a candidate may still win: up to the closest hit
/// so far, or, past an unrefined one, to its window's end.
double window_end(const Context& ctx) {
  if (!ctx.hit) return ctx.best_t;
  return ctx.best_refined || !ctx.windows ? ctx.best_t : ctx.best_limit;
}

/// Whether candidate h wins over the best so far (the rule of a surface's
/// own traversal, Intersector::traverse's take_hit): a refined hit wins if
/// nearer than a refined best or within an unrefined best's window; an
/// unrefined one if its whole window lies before a refined best, or it is
/// nearer than an unrefined best.
bool wins(const Context& ctx, const CandidateHit& h, double limit) {
  if (!ctx.hit || !ctx.windows) return h.t < limit;
  if (h.refined) return ctx.best_refined ? h.t < ctx.best_t : h.t <= ctx.best_limit;
  return ctx.best_refined ? h.limit < ctx.best_t : h.t < ctx.best_t;
}

void record(Context& ctx, const CandidateHit& h, unsigned id, unsigned prim) {
  ctx.query->accept();
  ctx.best_t = h.t;
  ctx.best_limit = std::max(h.t, h.limit);
  ctx.best_refined = h.refined;
  ctx.best_id = id;
  ctx.best_prim = prim;
  ctx.hit = true;
}

struct Geo {
  std::array<double, 6> box;
  unsigned id;
  bool mesh = false;
  /// One box per primitive (a displaced mesh's triangles); nullptr: `box`.
  const std::vector<std::array<double, 6>>* prims = nullptr;
  /// The primitive ids the BVH holds (the others, huge, are tested always).
  std::vector<unsigned> ids;
};

void bounds_fn(const RTCBoundsFunctionArguments* args) {
  // The userPtr argument is ignored by Embree 3 for this callback: use the
  // geometry's user data.
  const Geo* g = static_cast<const Geo*>(args->geometryUserPtr);
  RTCBounds* b = args->bounds_o;
  const std::array<double, 6>& box = g->prims ? (*g->prims)[g->ids[args->primID]] : g->box;
  // Only boxes within kHuge reach the BVH (see EmbreeScene::Impl::always).
  b->lower_x = fp::to_float_down(box[0]);
  b->lower_y = fp::to_float_down(box[1]);
  b->lower_z = fp::to_float_down(box[2]);
  b->upper_x = fp::to_float_up(box[3]);
  b->upper_y = fp::to_float_up(box[4]);
  b->upper_z = fp::to_float_up(box[5]);
}

void intersect_fn(const RTCIntersectFunctionNArguments* args) {
  if (!args->valid[0]) return;
  Context* ctx = reinterpret_cast<Context*>(args->context);
  const Geo* g = static_cast<const Geo*>(args->geometryUserPtr);
  RTCRayHit* rh = reinterpret_cast<RTCRayHit*>(args->rayhit);
  // The closest hit so far may be a triangle, which Embree recorded in tfar
  // without touching the context: a user geometry must come closer than both.
  double limit =
      ctx->windows ? window_end(*ctx) : std::min(ctx->best_t, static_cast<double>(rh->ray.tfar));
  const unsigned prim = g->prims ? g->ids[args->primID] : 0;
  auto h = ctx->query->intersect(g->id, prim, limit);
  if (h && wins(*ctx, *h, limit)) {
    record(*ctx, *h, g->id, prim);
    // Culls only boxes that start beyond what may still win.
    rh->ray.tfar = fp::to_float_up(window_end(*ctx));
    rh->hit.geomID = g->id;
    rh->hit.primID = args->primID;
  }
}

void occluded_fn(const RTCOccludedFunctionNArguments* args) {
  if (!args->valid[0]) return;
  Context* ctx = reinterpret_cast<Context*>(args->context);
  const Geo* g = static_cast<const Geo*>(args->geometryUserPtr);
  RTCRay* r = reinterpret_cast<RTCRay*>(args->ray);
  const unsigned prim = g->prims ? g->ids[args->primID] : 0;
  if (ctx->query->occluded(g->id, prim, ctx->best_t)) {
    ctx->hit = true;
    r->tfar = -std::numeric_limits<float>::infinity();
  }
}

std::atomic<std::size_t> g_bytes{0};
bool memory_monitor(void*, ssize_t bytes, bool) {
  g_bytes += bytes;
  return true;
}

/// Past this magnitude a box stays out of the BVH: Embree's float bounds and
/// its surface-area sums would overflow (an unbounded box, e.g. from exp()
/// overflowing or normalize() of a zero vector, would be dropped silently).
constexpr double kHuge = 1e18;

bool huge(const std::array<double, 6>& b) {
  for (double x : b)
    if (!(std::fabs(x) <= kHuge)) return true;
  return false;
}

}  // namespace

struct EmbreeScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Geo> geos;
  /// Objects (and primitives) whose box is huge or unbounded: every ray
  /// tests them, outside the BVH, so that none is lost.
  std::vector<std::pair<unsigned, unsigned>> always;
  /// Whether the scene holds Embree triangles (the tessellation baseline).
  bool triangles = false;
  std::size_t bytes = 0;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

EmbreeScene::EmbreeScene(const std::vector<std::array<double, 6>>& boxes,
                         const std::vector<const Mesh*>& meshes,
                         const std::vector<const std::vector<std::array<double, 6>>*>& prims)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw std::runtime_error("Embree: cannot create a device");
  std::size_t before = g_bytes.load();
  rtcSetDeviceMemoryMonitorFunction(impl_->device, memory_monitor, nullptr);
  impl_->scene = rtcNewScene(impl_->device);
  impl_->geos.resize(boxes.size());
  for (unsigned i = 0; i < boxes.size(); ++i) {
    impl_->geos[i].box = boxes[i];
    impl_->geos[i].id = i;
    impl_->geos[i].mesh = i < meshes.size() && meshes[i] != nullptr;
    if (impl_->geos[i].mesh) {
      impl_->triangles = true;
      const Mesh& m = *meshes[i];
      RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
      float* v = static_cast<float*>(rtcSetNewGeometryBuffer(
          g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), m.xyz.size() / 3));
      std::copy(m.xyz.begin(), m.xyz.end(), v);
      unsigned* idx = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                  3 * sizeof(unsigned), m.indices.size() / 3));
      std::copy(m.indices.begin(), m.indices.end(), idx);
      rtcCommitGeometry(g);
      rtcAttachGeometryByID(impl_->scene, g, i);
      rtcReleaseGeometry(g);
      continue;
    }
    Geo& geo = impl_->geos[i];
    geo.prims = i < prims.size() ? prims[i] : nullptr;
    if (geo.prims) {
      for (unsigned p = 0; p < geo.prims->size(); ++p) {
        if (huge((*geo.prims)[p])) {
          impl_->always.push_back({i, p});
        } else {
          geo.ids.push_back(p);
        }
      }
      if (geo.ids.empty()) continue;
    } else if (huge(boxes[i])) {
      impl_->always.push_back({i, 0});
      continue;
    }
    RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, geo.prims ? static_cast<unsigned>(geo.ids.size()) : 1);
    rtcSetGeometryUserData(g, &impl_->geos[i]);
    rtcSetGeometryBoundsFunction(g, bounds_fn, nullptr);
    rtcSetGeometryIntersectFunction(g, intersect_fn);
    rtcSetGeometryOccludedFunction(g, occluded_fn);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(impl_->scene, g, i);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(impl_->scene);
  impl_->bytes = g_bytes.load() - before;
}

EmbreeScene::~EmbreeScene() = default;

std::size_t EmbreeScene::bvh_bytes() const { return impl_->bytes; }

namespace {
void setup_ray(RTCRay& r, const Vec3<double>& o, const Vec3<double>& d, double tmin, double tmax) {
  r.org_x = static_cast<float>(o.x);
  r.org_y = static_cast<float>(o.y);
  r.org_z = static_cast<float>(o.z);
  r.dir_x = static_cast<float>(d.x);
  r.dir_y = static_cast<float>(d.y);
  r.dir_z = static_cast<float>(d.z);
  // The float ray only selects candidate boxes: widen its range so that its
  // rounding cannot drop one (relief intersects in double).
  r.tnear = std::max(0.0f, fp::to_float_down(tmin) * 0.999f);
  r.tfar = tmax >= 3e38 ? std::numeric_limits<float>::infinity() : fp::to_float_up(tmax) * 1.001f;
  r.time = 0;
  r.mask = 0xffffffffu;
  r.id = 0;
  r.flags = 0;
}
}  // namespace

std::optional<BvhHit> EmbreeScene::intersect(const Vec3<double>& o, const Vec3<double>& d,
                                             double tmin, double tmax, SceneQuery& q) {
  Context ctx;
  rtcInitIntersectContext(&ctx.base);
  ctx.query = &q;
  ctx.best_t = tmax;
  ctx.best_id = 0;
  ctx.best_prim = 0;
  ctx.hit = false;
  ctx.best_limit = tmax;
  ctx.best_refined = true;
  ctx.windows = !impl_->triangles;
  RTCRayHit rh;
  setup_ray(rh.ray, o, d, tmin, tmax);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx.base, &rh);
  bool mesh_hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID && rh.hit.geomID < impl_->geos.size() &&
                  impl_->geos[rh.hit.geomID].mesh;
  for (auto [i, prim] : impl_->always) {
    // Up to the closest hit so far: the BVH's (a triangle's float t, widened)
    // or a user geometry's double t.
    double limit =
        mesh_hit ? std::min(ctx.best_t, static_cast<double>(rh.ray.tfar)) : window_end(ctx);
    auto h = q.intersect(i, prim, limit);
    if (h && wins(ctx, *h, limit)) {
      record(ctx, *h, i, prim);
      mesh_hit = false;
    }
  }
  // Embree keeps the closest hit's geometry: a triangle (unless an object
  // outside the BVH came closer), or a user geometry whose double-precision
  // t the context holds.
  BvhHit h;
  if (mesh_hit) {
    h.object = rh.hit.geomID;
    h.t = rh.ray.tfar;
    h.mesh = true;
    h.prim = rh.hit.primID;
    h.b1 = rh.hit.u;
    h.b2 = rh.hit.v;
    return h;
  }
  if (!ctx.hit) return std::nullopt;
  h.object = ctx.best_id;
  h.prim = ctx.best_prim;
  h.t = ctx.best_t;
  return h;
}

bool EmbreeScene::occluded(const Vec3<double>& o, const Vec3<double>& d, double tmin, double tmax,
                           SceneQuery& q) {
  Context ctx;
  rtcInitIntersectContext(&ctx.base);
  ctx.query = &q;
  ctx.best_t = tmax;
  ctx.hit = false;
  ctx.best_limit = tmax;
  ctx.best_refined = true;
  ctx.windows = false;
  RTCRay r;
  setup_ray(r, o, d, tmin, tmax);
  rtcOccluded1(impl_->scene, &ctx.base, &r);
  if (ctx.hit || r.tfar < 0) return true;  // a triangle sets tfar to -inf
  for (auto [i, prim] : impl_->always)
    if (q.occluded(i, prim, tmax)) return true;
  return false;
}

}  // namespace relief::render
