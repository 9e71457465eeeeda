// Direct intersection of a displaced surface (intersect.h): cell boxes from
// the bounding tape, the traversal that visits them front to back, Newton
// refinement of its leaves, and the sampling tests of the discontinuity
// rule (jump_seen, wall_normal).
#include "worker/intersect.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <unordered_map>
#include <vector>

#include "shaders/range/range.h"
#include "worker/cell_surface.h"

namespace relief::render {

namespace {
/// slab() widens each end by this much relative to it, so that rounding in
/// the ray itself cannot lose a grazing box...
constexpr double kSlabRelativeWidening = 0x1p-40;
/// ...and by this much absolutely, for ends at or near zero.
constexpr double kSlabAbsoluteWidening = 0x1p-1000;
}  // namespace

// Box and slab name the axes rather than loop over Vec3::operator[]: a
// loop of three with a variable index does not unroll, and these run for
// every box the traversal tests.
bool Box::unbounded() const {
  return !std::isfinite(lo.x) || !std::isfinite(hi.x) || !std::isfinite(lo.y) ||
         !std::isfinite(hi.y) || !std::isfinite(lo.z) || !std::isfinite(hi.z);
}

double Box::size() const {
  return std::max(std::max(std::max(0.0, hi.x - lo.x), hi.y - lo.y), hi.z - lo.z);
}

double Box::thickness() const {
  return std::min(std::min(std::min(fp::kInf, hi.x - lo.x), hi.y - lo.y), hi.z - lo.z);
}

namespace {
/// One axis of the slab test: narrows [lo, hi] to where the ray, of origin
/// o and direction d along the axis (inv_d = 1 / d, rounded, or 0 when that
/// is not finite), is within [box_lo, box_hi]; false when it is empty.
bool slab_axis(double o, double d, double inv_d, double box_lo, double box_hi, double& lo,
               double& hi) {
  if (d == 0.0) return !(o < box_lo || o > box_hi);
  // (box - o) / d, as a product with the rounded reciprocal where it is
  // finite: three roundings (reciprocal, difference, product) of at most
  // 2^-53 each, far inside the 2^-40 widening below, which also covers the
  // rounding in the ray itself.
  double a, c;
  if (inv_d != 0.0) {
    a = (box_lo - o) * inv_d;
    c = (box_hi - o) * inv_d;
  } else {
    a = (box_lo - o) / d;
    c = (box_hi - o) / d;
  }
  double near = std::min(a, c), far = std::max(a, c);
  near = near - (std::fabs(near) * kSlabRelativeWidening + kSlabAbsoluteWidening);
  far = far + (std::fabs(far) * kSlabRelativeWidening + kSlabAbsoluteWidening);
  lo = std::max(lo, near);
  hi = std::min(hi, far);
  return !(lo > hi);
}

/// 1 / d, or 0 where that is not a normal finite number (the slab test then
/// divides).
double reciprocal(double d) {
  double r = 1.0 / d;
  return std::isnormal(r) ? r : 0.0;
}
}  // namespace

SlabRay::SlabRay(const Ray& r)
    : o(r.o), d(r.d), inv{reciprocal(r.d.x), reciprocal(r.d.y), reciprocal(r.d.z)} {
  for (int k = 0; k < 3; ++k)
    mode[k] = d[k] == 0.0 ? kParallel : inv[k] == 0 ? kDivide : inv[k] > 0 ? kPositive : kNegative;
}

namespace {
/// slab_axis with the ray's mode: with the reciprocal's sign known, the end
/// the ray meets first is known too, and min / max are not needed (the
/// same values: (lo - o) * inv <= (hi - o) * inv for inv > 0, rounding
/// being monotone).
[[gnu::always_inline]] inline bool slab_axis_mode(SlabRay::Mode mode, double o, double d,
                                                  double inv_d, double box_lo, double box_hi,
                                                  double& lo, double& hi) {
  double near, far;
  switch (mode) {
    case SlabRay::kPositive:
      near = (box_lo - o) * inv_d;
      far = (box_hi - o) * inv_d;
      break;
    case SlabRay::kNegative:
      near = (box_hi - o) * inv_d;
      far = (box_lo - o) * inv_d;
      break;
    case SlabRay::kParallel:
      return !(o < box_lo || o > box_hi);
    default:
      return slab_axis(o, d, inv_d, box_lo, box_hi, lo, hi);
  }
  near = near - (std::fabs(near) * kSlabRelativeWidening + kSlabAbsoluteWidening);
  far = far + (std::fabs(far) * kSlabRelativeWidening + kSlabAbsoluteWidening);
  lo = std::max(lo, near);
  hi = std::min(hi, far);
  return !(lo > hi);
}

/// slab() on a box given by its ends per axis: a cache node's floats
/// (exactly) or a Box's doubles.
template <class T>
[[gnu::always_inline]] inline bool slab_ends(const SlabRay& r, double tmin, double tmax,
                                             const T* box_lo, const T* box_hi, double& t0,
                                             double& t1) {
  double lo = tmin, hi = tmax;
  if (!slab_axis_mode(r.mode[0], r.o.x, r.d.x, r.inv.x, box_lo[0], box_hi[0], lo, hi) ||
      !slab_axis_mode(r.mode[1], r.o.y, r.d.y, r.inv.y, box_lo[1], box_hi[1], lo, hi) ||
      !slab_axis_mode(r.mode[2], r.o.z, r.d.z, r.inv.z, box_lo[2], box_hi[2], lo, hi))
    return false;
  t0 = lo;
  t1 = hi;
  return true;
}
}  // namespace

bool slab(const SlabRay& r, double tmin, double tmax, const Box& b, double& t0, double& t1) {
  const double lo[3] = {b.lo.x, b.lo.y, b.lo.z}, hi[3] = {b.hi.x, b.hi.y, b.hi.z};
  return slab_ends(r, tmin, tmax, lo, hi, t0, t1);
}

bool slab(const Ray& r, const Box& b, double& t0, double& t1) {
  return slab(SlabRay(r), r.tmin, r.tmax, b, t0, t1);
}

namespace {
/// A cell of the traversal, with its box and where the ray meets it.
struct Cell {
  double u0, u1, v0, v1;
  Box box;        ///< the node's float box, exactly
  bool split_u;   ///< the node's split direction
  double t0, t1;  ///< where the ray enters and leaves the box
  double parent_size, grand_size;
  bool parent_flagged;
  int depth;
  std::uint32_t node;  ///< its node in the cache, or BoxCache::kNone
  /// Its linear model in the ray's model arena when it was just evaluated
  /// (reduced affine and affine), kNoModel otherwise.
  std::int32_t model;
};
constexpr std::int32_t kNoModel = -1;
/// The traversal's heap holds where the ray enters a cell and the cell's
/// place in the ray's cell arena: sifting moves 16 bytes, not a cell.
struct Pending {
  double t0;
  std::uint32_t cell;
};
}  // namespace

namespace {
/// A cell of a primitive, exactly.
struct SpreadKey {
  double u0, u1, v0, v1;
  unsigned prim;
  bool operator==(const SpreadKey& o) const {
    return u0 == o.u0 && u1 == o.u1 && v0 == o.v0 && v1 == o.v1 && prim == o.prim;
  }
};
struct SpreadKeyHash {
  std::size_t operator()(const SpreadKey& k) const {
    std::uint64_t h = k.prim * 0x9E3779B97F4A7C15ull;
    for (double d : {k.u0, k.u1, k.v0, k.v1}) {
      std::uint64_t b;
      std::memcpy(&b, &d, sizeof b);
      h = (h ^ b) * 0xff51afd7ed558ccdull;
      h ^= h >> 33;
    }
    return static_cast<std::size_t>(h);
  }
};
/// The most spreads an intersector keeps (about 3 MiB).
constexpr std::size_t kMaxSpreads = std::size_t{1} << 16;
}  // namespace

struct Intersector::Impl {
  tape::Evaluator<ReducedAffine> ra;
  tape::Evaluator<Affine> af;
  tape::Evaluator<Interval> iv;
  /// The bounding tape (P only) in Dual: Newton and the surface samples
  /// need P and its parameter derivatives, never N (the shading normal is
  /// the renderer's, from the hit tape).
  tape::Evaluator<Dual> dual;
  geo::GlobalInputs bound_in, dual_in;  ///< resolved once: binding is per cell
  geo::CellSurface
      cell_surface;  ///< the base surface as the bounding tape reads it (cells and Newton's points)
  const std::vector<tape::Reg>* bound_P;  ///< P's registers in the bounding tape
  const std::vector<tape::Reg>* dual_P;   ///< P's registers in `dual`, resolved once
  /// The traversal's heap and the cells and linear models it refers to,
  /// reused by every ray (no allocation once they have grown).
  std::vector<Pending> heap;
  std::vector<Cell> cells;
  std::vector<LinearModel> models;
  BoxCache* cache = nullptr;             ///< the thread's pool (not owned)
  std::uint32_t root = BoxCache::kNone;  ///< this object's root node in it
  /// The base surface the traversal works on: the object's shape, or the
  /// mesh triangle `prim` (select()), whose roots are kept per triangle.
  geo::ShapeParams shape;
  unsigned prim = 0;
  bool selected = false;
  std::vector<std::uint32_t> roots;
  /// jump_seen's sample spreads by cell (sample_spread), emptied when full.
  std::unordered_map<SpreadKey, double, SpreadKeyHash> spreads;
  Impl(const shading::CompiledShader& sh, const geo::ShapeParams& base)
      : ra(sh.bound),
        af(sh.bound),
        iv(sh.bound),
        dual(sh.bound),
        bound_in(sh.bound),
        dual_in(sh.bound),
        cell_surface(base, bound_in),
        bound_P(sh.bound.find_output("P")),
        dual_P(bound_P),
        shape(base) {}
};

Intersector::Intersector(const DisplacedSurface& s)
    : impl_(std::make_unique<Impl>(*s.shader, s.shape)), s_(s) {}
Intersector::~Intersector() = default;

void Intersector::set_cache(BoxCache* cache) {
  impl_->cache = cache && cache->enabled() ? cache : nullptr;
  impl_->root = BoxCache::kNone;
  std::fill(impl_->roots.begin(), impl_->roots.end(), BoxCache::kNone);
}

void Intersector::select(const geo::ShapeParams& shape, unsigned prim) {
  Impl& im = *impl_;
  if (im.selected && prim == im.prim) return;
  im.selected = true;
  if (im.roots.size() <= std::max(prim, im.prim))
    im.roots.resize(std::max(prim, im.prim) + 1, BoxCache::kNone);
  im.roots[im.prim] = im.root;
  im.prim = prim;
  im.root = im.roots[prim];
  im.shape = shape;
  im.cell_surface = geo::CellSurface(shape, im.bound_in);
}

const geo::ShapeParams& Intersector::shape() const { return impl_->shape; }

CacheNode Intersector::node(double u0, double u1, double v0, double v1, LinearModel* model) {
  std::array<double, 2> w{};
  Box b = bound(u0, u1, v0, v1, &w, model);
  return cache_node(b.lo, b.hi, b.discontinuous, w[0] >= w[1], b.maybe_nan);
}

namespace {
/// The box of a cell whose evaluation ran past the budget: unbounded and
/// flagged, split along its longer side.
Box unbounded_box(double u0, double u1, double v0, double v1, std::array<double, 2>* split) {
  Box b;
  b.lo = Vec3<double>(-fp::kInf);
  b.hi = Vec3<double>(fp::kInf);
  b.discontinuous = true;
  if (split) *split = {u1 - u0, v1 - v0};  // the longer side
  return b;
}

template <class T>
Box eval_box(tape::Evaluator<T>& ev, const geo::GlobalInputs& in, const geo::CellSurface& surface,
             const std::vector<tape::Reg>& P, double u0, double u1, double v0, double v1,
             std::array<double, 2>* split, LinearModel* model = nullptr) {
  if (model) model->valid = false;
  SymbolScope<T> symbols;  // the surface's symbols stay its own
  T u = parameter<T>(u0, u1, 0), v = parameter<T>(v0, v1, 1);
  auto sp = surface.at(u, v);
  geo::bind_globals(ev, in, sp, u, v, {0, 0, 0});
  symbols.inputs_ready();
  if (ev.try_run() != tape::EvalStatus::kOk) return unbounded_box(u0, u1, v0, v1, split);
  Box b;
  double wu = 0.0, wv = 0.0;
  for (int k = 0; k < 3; ++k) {
    const T& p = ev.reg(P[k]);
    Interval r = range_of(p);
    b.lo[k] = r.lo;
    b.hi[k] = r.hi;
    b.discontinuous |= r.discontinuous();
    b.maybe_nan |= r.maybe_nan();
    if constexpr (std::is_same_v<T, ReducedAffine>) {
      wu += std::fabs(p.xu);
      wv += std::fabs(p.xv);
      if (model) {
        model->x0[k] = p.x0;
        model->xu[k] = p.xu;
        model->xv[k] = p.xv;
        model->err[k] = p.err;
      }
    } else if constexpr (std::is_same_v<T, Affine>) {
      wu += std::fabs(p.coef(kSymbolU));
      wv += std::fabs(p.coef(kSymbolV));
      if (model) {
        // Every symbol but e_u and e_v counts as error.
        double rest = 0.0;
        for (int i = 0; i < p.n; ++i)
          if (p.id[i] != kSymbolU && p.id[i] != kSymbolV) rest += std::fabs(p.c[i]);
        model->x0[k] = p.x0;
        model->xu[k] = p.coef(kSymbolU);
        model->xv[k] = p.coef(kSymbolV);
        model->err[k] = fp::sum_up(rest);
      }
    }
  }
  if constexpr (!std::is_same_v<T, Interval>) {
    if (model) model->valid = !b.unbounded() && !b.discontinuous && !b.maybe_nan;
  }
  if (split) {
    // Where the width comes from: the coefficients of e_u and e_v. When most
    // of it is in error terms that name no parameter (intervals, or wide
    // trigonometric ranges), split the longer side of the cell instead, so
    // that both parameters keep being split.
    double rest = 0.0;
    for (int k = 0; k < 3; ++k) rest += 0.5 * (b.hi[k] - b.lo[k]);
    rest -= wu + wv;
    if (std::is_same_v<T, Interval> || !(rest <= wu + wv)) {
      wu = u1 - u0;
      wv = v1 - v0;
    }
    (*split)[0] = wu;
    (*split)[1] = wv;
  }
  return b;
}
}  // namespace

Box Intersector::bound(double u0, double u1, double v0, double v1, std::array<double, 2>* split,
                       LinearModel* model) {
  switch (s_.domain) {
    case BoundsDomain::kAffine:
      return eval_box(impl_->af, impl_->bound_in, impl_->cell_surface, *impl_->bound_P, u0, u1, v0,
                      v1, split, model);
    case BoundsDomain::kInterval:
      return eval_box(impl_->iv, impl_->bound_in, impl_->cell_surface, *impl_->bound_P, u0, u1, v0,
                      v1, split, model);
    default:
      return eval_box(impl_->ra, impl_->bound_in, impl_->cell_surface, *impl_->bound_P, u0, u1, v0,
                      v1, split, model);
  }
}

tape::Evaluator<Dual>& Intersector::bind_point(double u, double v) {
  tape::Evaluator<Dual>& ev = impl_->dual;
  Dual du = Dual::variable(u, 0), dv = Dual::variable(v, 1);
  auto sp = impl_->cell_surface.at(du, dv);
  geo::bind_globals(ev, impl_->dual_in, sp, du, dv, {0, 0, 0});
  return ev;
}

Vec3<double> Intersector::point_of(const tape::Evaluator<Dual>& ev) const {
  const auto& P = *impl_->dual_P;
  return {ev.reg(P[0]).v, ev.reg(P[1]).v, ev.reg(P[2]).v};
}

std::optional<Vec3<double>> Intersector::try_point(double u, double v) {
  tape::Evaluator<Dual>& ev = bind_point(u, v);
  if (ev.try_run() != tape::EvalStatus::kOk) return std::nullopt;
  return point_of(ev);
}

namespace {
/// The sampling tests (jump_seen, wall_normal) look at kGridSide x
/// kGridSide points of the surface over the cell, corners included: enough
/// to put samples on both sides of a jump through it.
constexpr int kGridSide = 5;
constexpr int kGridPoints = kGridSide * kGridSide;
using GridPoints = std::array<Vec3<double>, kGridPoints>;
/// Which side of the jump each grid point lies on (wall_normal).
using GridSides = std::array<bool, kGridPoints>;

/// Lloyd iterations of wall_normal's 2-means split: 25 points settle in few.
constexpr int kTwoMeansIterations = 8;
/// A wall normal shorter than this fraction of |tangent| |jump| comes from
/// nearly parallel vectors: no direction.
constexpr double kDegenerateWallNormal = 1e-9;
/// jump_seen: a true jump spreads the samples over at least a quarter of
/// the box (less twice the tolerance).
constexpr double kJumpBoxPerSpread = 4.0;
constexpr double kJumpBoxPerTolerance = 2.0;

/// The parameters of grid point (i, j) of the cell.
std::array<double, 2> grid_uv(double u0, double u1, double v0, double v1, int i, int j) {
  return {u0 + (u1 - u0) * i / (kGridSide - 1), v0 + (v1 - v0) * j / (kGridSide - 1)};
}

/// The surface at the cell's grid points (row j, column i at j * kGridSide
/// + i), with the cell's widths as du and dv; false, at the first one that
/// runs over budget or is not finite.
bool sample_grid(Intersector& is, double u0, double u1, double v0, double v1, GridPoints& p) {
  for (int j = 0; j < kGridSide; ++j)
    for (int i = 0; i < kGridSide; ++i) {
      auto q = grid_uv(u0, u1, v0, v1, i, j);
      auto sample = is.try_point(q[0], q[1]);
      if (!sample) return false;
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite((*sample)[k])) return false;
      p[j * kGridSide + i] = *sample;
    }
  return true;
}

/// Splits the points in two by 2-means (the two sides of a jump), seeded
/// with the extremes along the axis of largest spread; `centre_a` and
/// `centre_b` are the sides' centres. False when a side comes out empty.
bool split_two_means(const GridPoints& p, GridSides& side, Vec3<double>& centre_a,
                     Vec3<double>& centre_b) {
  int axis = 0;
  double best = -1;
  std::array<int, 3> lo_i{}, hi_i{};
  for (int k = 0; k < 3; ++k) {
    for (int n = 0; n < kGridPoints; ++n) {
      if (p[n][k] < p[lo_i[k]][k]) lo_i[k] = n;
      if (p[n][k] > p[hi_i[k]][k]) hi_i[k] = n;
    }
    double extent = p[hi_i[k]][k] - p[lo_i[k]][k];
    if (extent > best) best = extent, axis = k;
  }
  centre_a = p[lo_i[axis]];
  centre_b = p[hi_i[axis]];
  for (int it = 0; it < kTwoMeansIterations; ++it) {
    Vec3<double> sum_a, sum_b;
    int count_a = 0, count_b = 0;
    for (int n = 0; n < kGridPoints; ++n) {
      side[n] = length_squared(p[n] - centre_b) < length_squared(p[n] - centre_a);
      if (side[n]) {
        sum_b = sum_b + p[n];
        ++count_b;
      } else {
        sum_a = sum_a + p[n];
        ++count_a;
      }
    }
    if (count_a == 0 || count_b == 0) return false;
    centre_a = sum_a / double(count_a);
    centre_b = sum_b / double(count_b);
  }
  return true;
}

/// Calls f(i0, j0, i1, j1) for each pair of grid neighbours (right, then
/// below) on different sides of the jump, in grid order.
template <class F>
void for_each_straddling_pair(const GridSides& side, F&& f) {
  for (int j = 0; j < kGridSide; ++j)
    for (int i = 0; i < kGridSide; ++i) {
      bool here = side[j * kGridSide + i];
      if (i + 1 < kGridSide && side[j * kGridSide + i + 1] != here) f(i, j, i + 1, j);
      if (j + 1 < kGridSide && side[(j + 1) * kGridSide + i] != here) f(i, j, i, j + 1);
    }
}

/// The direction, as an angle in the plane of (u lu, v lv), of the curve
/// that separates the two sides: the principal direction of the midpoints
/// of the grid neighbours on different sides. False with fewer than two.
bool separating_angle(const GridSides& side, double u0, double u1, double v0, double v1, double lu,
                      double lv, double& theta) {
  std::array<std::array<double, 2>, 2 * kGridSide*(kGridSide - 1)> mid;
  int mids = 0;
  for_each_straddling_pair(side, [&](int i0, int j0, int i1, int j1) {
    auto a = grid_uv(u0, u1, v0, v1, i0, j0), b = grid_uv(u0, u1, v0, v1, i1, j1);
    mid[mids++] = {0.5 * (a[0] + b[0]) * lu, 0.5 * (a[1] + b[1]) * lv};
  });
  if (mids < 2) return false;
  double mean_x = 0, mean_y = 0;
  for (int k = 0; k < mids; ++k) mean_x += mid[k][0], mean_y += mid[k][1];
  mean_x /= mids, mean_y /= mids;
  double sxx = 0, syy = 0, sxy = 0;
  for (int k = 0; k < mids; ++k) {
    sxx += (mid[k][0] - mean_x) * (mid[k][0] - mean_x);
    syy += (mid[k][1] - mean_y) * (mid[k][1] - mean_y);
    sxy += (mid[k][0] - mean_x) * (mid[k][1] - mean_y);
  }
  // Principal eigenvector of [[sxx, sxy], [sxy, syy]].
  theta = 0.5 * std::atan2(2 * sxy, sxx - syy);
  return true;
}
}  // namespace

std::optional<Vec3<double>> Intersector::wall_normal(double u0, double u1, double v0, double v1) {
  auto plane = wall_plane(u0, u1, v0, v1);
  if (!plane) return std::nullopt;
  return plane->second;
}

std::optional<std::pair<Vec3<double>, Vec3<double>>> Intersector::wall_plane(double u0, double u1,
                                                                             double v0, double v1) {
  // The surface over the cell, split in two by 2-means (the two sides of the
  // jump). The wall joins the sides: it contains the jump between their
  // centres and the world tangent of the curve in parameter space that
  // separates them (fitted through the midpoints of the sample pairs that
  // straddle it). Its normal is tangent x jump.
  GridPoints p;
  GridSides side{};
  Vec3<double> centre_a, centre_b;
  if (!sample_grid(*this, u0, u1, v0, v1, p)) return std::nullopt;
  if (!split_two_means(p, side, centre_a, centre_b)) return std::nullopt;
  Vec3<double> jump = centre_b - centre_a;
  // The base surface's tangents at the centre map parameter directions to
  // world ones; the fit works in their lengths' units.
  auto sp = geo::evaluate(impl_->shape, 0.5 * (u0 + u1), 0.5 * (v0 + v1));
  double lu = length(sp.dPdu), lv = length(sp.dPdv);
  if (!(lu > 0) || !(lv > 0)) return std::nullopt;
  double theta;
  if (!separating_angle(side, u0, u1, v0, v1, lu, lv, theta)) return std::nullopt;
  double a = std::cos(theta) / lu, b = std::sin(theta) / lv;
  Vec3<double> tangent = a * sp.dPdu + b * sp.dPdv;
  Vec3<double> n = cross(tangent, jump);
  double len = length(n);
  if (!(len > kDegenerateWallNormal * length(tangent) * length(jump)) || !std::isfinite(len))
    return std::nullopt;
  // A point of the wall: the mean of the midpoints of the grid neighbours
  // on its two sides.
  Vec3<double> sum;
  int pairs = 0;
  for_each_straddling_pair(side, [&](int i0, int j0, int i1, int j1) {
    sum = sum + 0.5 * (p[j0 * kGridSide + i0] + p[j1 * kGridSide + i1]);
    ++pairs;
  });
  if (pairs == 0) return std::nullopt;
  return std::make_pair(sum / double(pairs), n / len);
}

bool Intersector::nan_at(double u0, double u1, double v0, double v1) {
  // At the centre, bound as Newton binds a point.
  auto p = try_point(0.5 * (u0 + u1), 0.5 * (v0 + v1));
  if (!p) return false;  // a budget overrun says nothing of NaN: keep the hit
  return std::isnan(p->x) || std::isnan(p->y) || std::isnan(p->z);
}

double Intersector::sample_spread(double u0, double u1, double v0, double v1) {
  // The spread is the cell's alone (its grid of surface points), while many
  // rays ask about the same flagged cells: it is kept per cell, and since it
  // is a pure function of the cell, keeping it changes no decision.
  Impl& im = *impl_;
  const SpreadKey key{u0, u1, v0, v1, im.prim};
  if (auto it = im.spreads.find(key); it != im.spreads.end()) return it->second;
  GridPoints p;
  double spread = -1.0;  // over budget or not finite somewhere: cannot tell
  if (sample_grid(*this, u0, u1, v0, v1, p)) {
    Vec3<double> lo(fp::kInf), hi(-fp::kInf);
    for (const Vec3<double>& q : p)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], q[k]);
        hi[k] = std::max(hi[k], q[k]);
      }
    spread = 0.0;
    for (int k = 0; k < 3; ++k) spread = std::max(spread, hi[k] - lo[k]);
  }
  if (im.spreads.size() >= kMaxSpreads) im.spreads.clear();
  im.spreads.emplace(key, spread);
  return spread;
}

bool Intersector::jump_seen(double u0, double u1, double v0, double v1, double box_size,
                            double tolerance) {
  const double spread = sample_spread(u0, u1, v0, v1);
  // Cannot tell: keep the wall.
  if (spread < 0) return true;
  return box_size <= kJumpBoxPerSpread * spread + kJumpBoxPerTolerance * tolerance;
}

namespace {
/// A leaf where Newton fails is split on until its box is this many times
/// smaller than the tolerance (traverse).
constexpr double kFinerLeaves = 8.0;
/// Newton's iterations before a leaf's hit counts as not converged.
constexpr int kNewtonIterations = 12;
/// Converged: the residual |F|_1 within kNewtonResidual (1 + |P|_inf), the
/// last step in (u, v) below kNewtonStep.
constexpr double kNewtonResidual = 1e-11;
constexpr double kNewtonStep = 1e-10;
/// A converged (u, v) this far outside [0, 1]^2 still counts as inside.
constexpr double kDomainSlack = 1e-9;
/// A refined hit's error bound: the last residual, times a safety factor,
/// plus the rounding of P relative to its size.
constexpr double kResidualSafety = 4;
constexpr double kRelativeRounding = 1e-12;

double det3(const double a[3][3]) {
  return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
         a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
         a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

/// x = J^-1 f by Cramer's rule; false when J is singular or not finite.
bool solve3(const double j[3][3], const double f[3], double x[3]) {
  double det = det3(j);
  if (!std::isfinite(det) || det == 0.0) return false;
  for (int c = 0; c < 3; ++c) {
    double m[3][3];
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < 3; ++q) m[r][q] = q == c ? f[r] : j[r][q];
    x[c] = det3(m) / det;
  }
  return true;
}
}  // namespace

/// Newton on F(u, v, t) = P(u, v) - (o + t d) from the cell's centre; the hit
/// is kept only if it converges inside the (slightly grown) cell.
bool Intersector::refine(const Ray& ray, double u0, double u1, double v0, double v1, Hit& h,
                         double start_u, double start_v) {
  const auto& P = *impl_->dual_P;
  double u = std::isnan(start_u) ? 0.5 * (u0 + u1) : start_u;
  double v = std::isnan(start_v) ? 0.5 * (v0 + v1) : start_v;
  double t = h.t;
  bool converged = false;
  double last_residual = 0.0, last_scale = 0.0;
  for (int it = 0; it < kNewtonIterations; ++it) {
    tape::Evaluator<Dual>& ev = bind_point(u, v);
    if (ev.try_run() != tape::EvalStatus::kOk) return false;
    double f[3], j[3][3];
    double scale = 0.0;
    for (int k = 0; k < 3; ++k) {
      const Dual& p = ev.reg(P[k]);
      f[k] = p.v - (ray.o[k] + t * ray.d[k]);
      j[k][0] = p.du;
      j[k][1] = p.dv;
      j[k][2] = -ray.d[k];
      scale = std::max(scale, std::fabs(p.v));
    }
    double step[3];
    if (!solve3(j, f, step)) return false;
    u -= step[0];
    v -= step[1];
    t -= step[2];
    if (!std::isfinite(u) || !std::isfinite(v) || !std::isfinite(t)) return false;
    double residual = std::fabs(f[0]) + std::fabs(f[1]) + std::fabs(f[2]);
    last_residual = residual;
    last_scale = scale;
    if (residual <= kNewtonResidual * (1.0 + scale) &&
        std::fabs(step[0]) + std::fabs(step[1]) < kNewtonStep) {
      converged = true;
      break;
    }
  }
  // A converged point is a true intersection. It may lie in a neighbouring
  // cell (boxes overlap): keeping it is still sound, because traversal goes
  // on with tmax = t and any closer hit lies in a cell whose box starts
  // before t. Outside the parameter domain it is no hit of this surface.
  if (!converged) return false;
  if (u < -kDomainSlack || u > 1 + kDomainSlack || v < -kDomainSlack || v > 1 + kDomainSlack)
    return false;
  if (t < ray.tmin || t > ray.tmax) return false;
  h.u = u;
  h.v = v;
  h.t = t;
  h.refined = true;
  h.error = kResidualSafety * last_residual + kRelativeRounding * (1.0 + last_scale);
  return true;
}

namespace {
/// The flat-cell rule applies to cells within this many leaf sizes
/// (tolerance_px footprints), about two levels above the leaves. Larger
/// cells pass it less often, and those the cache holds must be evaluated
/// again for their model: 2, 8, 16, 32 and 128 all cost more instructions on
/// wave and ufo than 4 (docs/results/performance.md).
constexpr double kFlatCellLeaves = 4.0;
/// The rule needs a well-conditioned system: |det| at least this fraction
/// of the product of the column lengths (the ray not within about 1e-6
/// radians of the parallelogram's plane, the tangents not parallel)...
constexpr double kFlatMinSine = 1e-6;
/// ...so that the solution's rounding, below 1e6 ulps of its inputs, is far
/// inside this relative margin added to every bound.
constexpr double kFlatMargin = 1e-8;

enum class FlatCell { kUnknown, kMiss, kHit };
struct FlatSolution {
  double eu, ev, t;  ///< where the ray meets the parallelogram
  double dt;         ///< every root in the cell lies within t +- dt
};

/// The flat-cell rule (docs/render.md). The cell's displaced surface is
/// x0 + xu e_u + xv e_v + e(e_u, e_v) with |e| <= err per axis, e continuous
/// (no flag). A root of o + t d = P solves A y = o - x0 - e with A = [xu xv
/// -d] and y = (e_u, e_v, t), so every root lies in y* +- |A^-1| err, y* =
/// A^-1 (o - x0). Outside [-1, 1]^2 or [tmin, tmax] there: no root in the
/// cell (kMiss). Strictly inside, y -> y* - A^-1 e(y) maps that box into
/// itself, so a root exists (Brouwer); with the box's extent along the ray
/// within the tolerance, the cell needs no more splitting (kHit).
FlatCell flat_cell(const Ray& r, double dir_length, const LinearModel& m, double tolerance,
                   FlatSolution& out) {
  const Vec3<double> c0 = m.xu, c1 = m.xv, c2 = -r.d;
  Vec3<double> r0 = cross(c1, c2), r1 = cross(c2, c0), r2 = cross(c0, c1);
  double det = dot(c0, r0);
  double scale = length(c0) * length(c1) * dir_length;
  if (!(std::fabs(det) > kFlatMinSine * scale) || !std::isfinite(det)) return FlatCell::kUnknown;
  const Vec3<double> b = r.o - m.x0;
  const Vec3<double>* rows[3] = {&r0, &r1, &r2};
  double y[3], delta[3];
  for (int i = 0; i < 3; ++i) {
    Vec3<double> inv = *rows[i] / det;  // row i of A^-1
    y[i] = dot(inv, b);
    double spread = 0.0, size = 0.0;
    for (int k = 0; k < 3; ++k) {
      spread += std::fabs(inv[k]) * m.err[k];
      size += std::fabs(inv[k]) * (std::fabs(r.o[k]) + std::fabs(m.x0[k]) + m.err[k]);
    }
    delta[i] = spread + kFlatMargin * (std::fabs(y[i]) + size);
  }
  if (!std::isfinite(y[0]) || !std::isfinite(y[1]) || !std::isfinite(y[2]))
    return FlatCell::kUnknown;
  for (int i = 0; i < 2; ++i)
    if (y[i] + delta[i] < -1.0 || y[i] - delta[i] > 1.0) return FlatCell::kMiss;
  if (y[2] + delta[2] < r.tmin || y[2] - delta[2] > r.tmax) return FlatCell::kMiss;
  for (int i = 0; i < 2; ++i)
    if (!(std::fabs(y[i]) + delta[i] < 1.0)) return FlatCell::kUnknown;
  if (!(y[2] - delta[2] >= r.tmin && y[2] + delta[2] <= r.tmax)) return FlatCell::kUnknown;
  double along = 2.0 * delta[2] * dir_length;
  double footprint = r.footprint0 + r.footprint1 * std::max(y[2] - delta[2], 0.0);
  if (!(along <= tolerance * footprint)) return FlatCell::kUnknown;
  out = {y[0], y[1], y[2], delta[2]};
  return FlatCell::kHit;
}

/// 8 binary splits: cells of 1/16 of the domain in each parameter. Deeper,
/// the cells under an unbounded region multiply by 2 a level for every ray.
constexpr int kUnboundedDepth = 8;
/// The wall rule: a flagged box "stopped shrinking" when, two binary splits
/// (one of each parameter) below its grandparent, its largest extent is
/// still above this fraction of the grandparent's.
constexpr double kStillShrinkRatio = 0.9;
}  // namespace

std::optional<Hit> Intersector::traverse(const Ray& ray, IntersectStats& stats, bool any) {
  Ray r = ray;
  BoxCache* cache = impl_->cache;
  constexpr std::uint32_t kNone = BoxCache::kNone;
  if (cache) cache->begin_ray();
  // Every decision below reads the cell's node (float box, flags, split), be
  // it fetched from the cache or just evaluated: the image does not depend
  // on the cache.
  const SlabRay slab_ray(r);
  const double dir_length = length(r.d);  // hit errors are along the ray
  auto load_cell = [&](Cell& c, double u0, double u1, double v0, double v1, const CacheNode& n) {
    c.u0 = u0;
    c.u1 = u1;
    c.v0 = v0;
    c.v1 = v1;
    c.box.lo = {n.lo[0], n.lo[1], n.lo[2]};
    c.box.hi = {n.hi[0], n.hi[1], n.hi[2]};
    c.box.discontinuous = n.discontinuous();
    c.box.maybe_nan = n.maybe_nan();
    c.split_u = n.split_u();
    ++stats.boxes_tested;
    return slab_ends(slab_ray, r.tmin, r.tmax, n.lo, n.hi, c.t0, c.t1);
  };
  // Best first: the cells that may hold a hit, in a heap on where the ray
  // enters their box. Under boxes that enter before the ray starts (t0 at
  // tmin), depth-first order loses front to back; the heap keeps it, and
  // the first cell past the closest hit ends the traversal.
  std::vector<Pending>& heap = impl_->heap;
  std::vector<Cell>& cells = impl_->cells;
  std::vector<LinearModel>& models = impl_->models;
  heap.clear();
  cells.clear();
  std::int32_t models_used = 0;
  auto farther = [](const Pending& a, const Pending& b) { return a.t0 > b.t0; };
  auto push = [&](const Cell& c) {
    heap.push_back({c.t0, std::uint32_t(cells.size())});
    cells.push_back(c);
    std::push_heap(heap.begin(), heap.end(), farther);
  };
  // A slot of the model arena; its contents are the next evaluation's.
  auto new_model = [&]() {
    if (models_used == std::int32_t(models.size())) models.emplace_back();
    return models_used++;
  };
  std::optional<Hit> best;
  double best_limit = r.tmax;
  Cell root;
  CacheNode root_node;
  if (cache && impl_->root != kNone) {
    root_node = cache->node(impl_->root);
    ++stats.cache_hits;
  } else {
    root_node = node(0, 1, 0, 1);
    ++stats.range_evals;
    ++stats.cache_misses;
    if (cache) impl_->root = cache->make_root(root_node);
  }
  root.node = cache ? impl_->root : kNone;
  if (!load_cell(root, 0, 1, 0, 1, root_node)) return std::nullopt;
  root.parent_size = root.grand_size = fp::kInf;
  root.parent_flagged = false;
  root.depth = 0;
  root.model = kNoModel;
  // A leaf's hit against the best so far. A refined hit is exact; an
  // unrefined one is the box's entry, and the surface it stands for lies
  // somewhere up to `limit` (the box's exit). A refined hit before that
  // replaces it; pruning keeps every cell that could hold a hit before the
  // current limit.
  auto take_hit = [&](const Hit& h, double limit) {
    bool take = false;
    if (!best) {
      take = h.t <= r.tmax;
    } else if (h.refined) {
      take = best->refined ? h.t < best->t : h.t <= best_limit;
    } else {
      take = best->refined ? limit < best->t : h.t < best->t;
    }
    if (take) {
      best = h;
      best_limit = limit;
      if (!s_.all_hits) r.tmax = limit;
    }
    return take;
  };
  // The nearer child of a split, when no cell in the heap is nearer, is
  // taken next without a trip through the heap (most steps of a descent).
  Cell c = root;
  bool have_next = true;
  while (true) {
    if (!have_next) {
      if (heap.empty()) break;
      std::pop_heap(heap.begin(), heap.end(), farther);
      c = cells[heap.back().cell];
      heap.pop_back();
    }
    have_next = false;
    if (c.t0 > r.tmax) break;  // this cell and every one left lie beyond the closest hit
    double size = c.box.unbounded() ? fp::kInf : c.box.size();
    // A cell still unbounded (or NaN) after kUnboundedDepth splits says
    // nothing about where the surface is (normalize of a zero vector, an
    // overflow, a NaN): it is left out as unresolved, counted, never a hit.
    if (size == fp::kInf && c.depth >= kUnboundedDepth) {
      ++stats.unresolved;
      continue;
    }
    double footprint = r.footprint0 + r.footprint1 * std::max(c.t0, 0.0);
    const double tolerance = s_.tolerance_px * footprint;  // in object units, at this cell
    // The flat-cell rule: near the leaves, a cell whose linear model puts
    // every root within the tolerance along the ray needs no more splits;
    // one whose model puts none in the ray's range holds no hit. Cells read
    // from the cache have no model: they are evaluated again (the decision
    // is the cell's, not the cache's).
    if (s_.domain != BoundsDomain::kInterval && !c.box.discontinuous && !c.box.maybe_nan &&
        size <= kFlatCellLeaves * tolerance) {
      if (c.model == kNoModel || !models[c.model].valid) {
        if (c.model == kNoModel) c.model = new_model();
        node(c.u0, c.u1, c.v0, c.v1, &models[c.model]);
        ++stats.range_evals;
        ++stats.flat_evals;
      }
      const LinearModel& model = models[c.model];
      FlatSolution fs;
      FlatCell verdict =
          model.valid ? flat_cell(r, dir_length, model, s_.tolerance_px, fs) : FlatCell::kUnknown;
      if (verdict != FlatCell::kUnknown) stats.count_leaf(c.depth, s_.max_depth);
      if (verdict == FlatCell::kMiss) {
        ++stats.flat_misses;
        continue;
      }
      if (verdict == FlatCell::kHit) {
        ++stats.flat_hits;
        Hit h;
        h.t = std::max(fs.t - fs.dt, r.tmin);
        h.error = 2.0 * fs.dt * dir_length;  // until Newton refines it
        double hu = 0.5 * (c.u1 - c.u0), hv = 0.5 * (c.v1 - c.v0);
        h.u = 0.5 * (c.u0 + c.u1) + hu * fs.eu;
        h.v = 0.5 * (c.v0 + c.v1) + hv * fs.ev;
        h.first_error = h.error;
        Hit start = h;
        start.t = fs.t;
        // Newton's root counts only inside the window, where the cell's
        // roots are: one behind it could lie past a root of this cell.
        if (refine(r, c.u0, c.u1, c.v0, c.v1, start, h.u, h.v) &&
            std::fabs(start.t - fs.t) <= fs.dt) {
          h = start;
          h.first_error = h.error + 2.0 * fs.dt * dir_length;
        }
        double limit = h.refined ? h.t : std::min(fs.t + fs.dt, r.tmax);
        if (take_hit(h, limit)) {
          if (any) return best;
        }
        continue;
      }
    }
    bool small = size <= tolerance;
    // Discontinuity rule: a flagged box that stopped shrinking (by 10% over
    // two binary splits, one split of each parameter) is a wall, once its
    // thinnest extent is within the tolerance. The jump keeps the largest
    // extent fixed; the others shrink as the cell does, and until they are
    // small the box's entry can lie far in front of the wall (with interval
    // bounds the nail's shaft came out as the square prism of coarse boxes).
    bool wall = c.box.discontinuous && c.parent_flagged &&
                size > kStillShrinkRatio * c.grand_size && c.box.thickness() <= tolerance;
    // A flag can be spurious: mod() jumps at every period, yet a function of
    // it may be continuous (the spike field's radius), and its bound then
    // stays far wider than the surface however small the cell. A wall is
    // kept only when points of the surface sampled in the cell spread over
    // a good part of the box (a true jump puts samples on both sides);
    // otherwise the cell's hit must come from Newton, or there is none.
    bool spurious = false;
    if (!small && c.box.discontinuous && (wall || c.depth >= s_.max_depth) &&
        !jump_seen(c.u0, c.u1, c.v0, c.v1, size, tolerance)) {
      spurious = true;
      wall = false;
    }
    // A flagged cell whose box stopped shrinking but for a true jump (its
    // last two splits took at most the tolerance off it, and samples of the
    // surface lie on both sides) is decided by sampling the ray across it:
    // its children would only repeat the question. Along a jump the
    // axis-aligned boxes stay as tall as the jump however thin the cells,
    // and a ray passing near one (ufo's dome edge) met hundreds of them at
    // the depth limit. Where the sampling cannot tell, the cell is split.
    if (!small && !wall && !spurious && c.box.discontinuous && c.parent_flagged &&
        size < fp::kInf && c.depth < s_.max_depth && c.grand_size - size <= tolerance &&
        jump_seen(c.u0, c.u1, c.v0, c.v1, size, tolerance)) {
      Hit h;
      WallCrossing crossing = sample_jump_cell(r, {c.u0, c.u1, c.v0, c.v1}, c.t0,
                                               std::min(c.t1, r.tmax), size, tolerance, h);
      if (crossing != WallCrossing::kUnknown) ++stats.sampled_flagged;
      if (crossing == WallCrossing::kNone) continue;
      if (crossing == WallCrossing::kCrossed) {
        stats.count_leaf(c.depth, s_.max_depth);
        take_hit(h, h.t);
        if (any && best) return best;
        continue;
      }
    }
    if (small || wall || spurious || c.depth >= s_.max_depth) {
      Hit h;
      h.t = std::max(c.t0, r.tmin);
      h.u = 0.5 * (c.u0 + c.u1);
      h.v = 0.5 * (c.v0 + c.v1);
      h.wall = wall && !small;
      h.error = kBoxDiagonalPerSide * size;  // until Newton refines it
      h.first_error = h.error;
      double entry = h.t;
      // A leaf's Newton root counts only within the cell's own stretch of
      // the ray: one further on is another cell's, which the traversal
      // reaches itself, while this cell, where Newton went elsewhere, may
      // still hold the surface in front of it (its error bound would have to
      // span the whole way from the cell's entry).
      if (!h.wall) {
        Hit n = h;
        if (refine(r, c.u0, c.u1, c.v0, c.v1, n) && n.t <= c.t1) {
          h = n;
          h.first_error = h.error + std::max(0.0, h.t - entry) * dir_length;
        }
      }
      // A leaf where Newton fails is a box the ray enters, not yet a point
      // of the surface: a ray that passes a silhouette within the tolerance
      // enters it too, and meets the surface only further on. Such a leaf is
      // split on, down to 1/kFinerLeaves of the tolerance: a ray that misses
      // the surface by more than that finds no box, one that meets it finds
      // Newton's point in a smaller cell, and what remains is a box that
      // much smaller (docs/render.md, "Traversal and stopping rules").
      // (A small cell is neither a wall's nor a spurious one's; a flagged
      // one keeps the wall rules.)
      const bool finer = small && !h.refined && !c.box.discontinuous && c.depth < s_.max_depth &&
                         size > tolerance / kFinerLeaves;
      if (!finer) {
        stats.count_leaf(c.depth, s_.max_depth);
        // A leaf without Newton's root (a wall's never has one) is sampled
        // across its box: the ray's crossing of the surface there, when one
        // is seen, is the hit, a point of the surface as a refined hit is
        // (the box's bound stays its error). A ray on one side of the surface
        // all along (steps within the tolerance) holds no hit in the box and
        // goes on to where it does meet a surface: past a wall's box, or the
        // near miss of a leaf over a bump's crest or beside a silhouette. A
        // spurious wall's cell may still hold the surface (a steep one, as
        // at the foot of ufo's dome, where sqrt's slope is unbounded), but
        // only a crossing seen keeps it. Elsewhere, where the sampling cannot
        // tell, the box's entry stays the hit.
        if (!h.refined) {
          h.cell = {c.u0, c.u1, c.v0, c.v1};
          WallCrossing crossing = wall_crossing(r, h, std::min(c.t1, r.tmax));
          if (crossing == WallCrossing::kCrossed) {
            h.refined = true;
          } else if (spurious) {
            ++stats.spurious_walls;
            continue;
          } else if (crossing == WallCrossing::kNone) {
            ++(h.wall ? stats.uncrossed_walls : stats.near_misses);
            continue;
          }
        }
        // Where the shader is NaN there is no surface: a leaf that may be NaN,
        // where Newton failed and the surface at its centre is NaN, is a hole,
        // as the tessellation's dropped triangles are (the bound of sqrt of a
        // negative range holds only its defined part, and the box's entry
        // would show that part as a flat, undisplaced surface).
        if (!h.refined && c.box.maybe_nan && !h.wall && nan_at(c.u0, c.u1, c.v0, c.v1)) {
          ++stats.nan_cells;
          continue;
        }
        double limit = h.refined ? h.t : std::min(c.t1, r.tmax);
        take_hit(h, limit);
        if (any && best) return best;
        continue;
      }
      ++stats.finer_leaves;
    }
    // Split along the parameter whose coefficients widen the box most.
    bool split_u = c.split_u;
    double mid_u = 0.5 * (c.u0 + c.u1), mid_v = 0.5 * (c.v0 + c.v1);
    // The first child is the low half, the second the high half.
    double low_u1 = split_u ? mid_u : c.u1, low_v1 = split_u ? c.v1 : mid_v;
    double high_u0 = split_u ? mid_u : c.u0, high_v0 = split_u ? c.v0 : mid_v;
    CacheNode low_node, high_node;
    // The flat-cell rule's models, when the children are evaluated here.
    std::int32_t low_model = kNoModel, high_model = kNoModel;
    std::uint32_t children = c.node != kNone ? cache->children(c.node) : kNone;
    if (children != kNone) {
      low_node = cache->node(children);
      high_node = cache->node(children + 1);
      stats.cache_hits += 2;
    } else {
      low_model = new_model();
      high_model = new_model();
      low_node = node(c.u0, low_u1, c.v0, low_v1, &models[low_model]);
      high_node = node(high_u0, c.u1, high_v0, c.v1, &models[high_model]);
      stats.range_evals += 2;
      stats.cache_misses += 2;
      // A cell within a few leaf sizes of its leaves is seldom shared by the
      // next ray: a bounded kClock pool does not store its children.
      if (c.node != kNone && !(size <= cache->admit_leaves() * tolerance)) {
        // The current ray's blocks are never evicted, so the handles on the
        // heap stay valid; checked all the same.
        if (cache->make_room()) {
          for (const Pending& p : heap) {
            Cell& pending = cells[p.cell];
            if (pending.node != kNone && !cache->live(pending.node)) pending.node = kNone;
          }
          if (!cache->live(c.node)) c.node = kNone;
        }
        if (c.node != kNone) children = cache->attach(c.node, low_node, high_node);
      }
    }
    Cell low, high;
    bool ray_meets_low = load_cell(low, c.u0, low_u1, c.v0, low_v1, low_node);
    bool ray_meets_high = load_cell(high, high_u0, c.u1, high_v0, c.v1, high_node);
    low.model = low_model;  // none when the node came from the cache
    high.model = high_model;
    low.node = children;
    high.node = children == kNone ? kNone : children + 1;
    for (Cell* child : {&low, &high}) {
      child->parent_size = size;
      child->grand_size = c.parent_size;
      child->parent_flagged = c.box.discontinuous;
      child->depth = c.depth + 1;
    }
    if (ray_meets_low && ray_meets_high) {
      Cell& nearer = low.t0 <= high.t0 ? low : high;
      push(&nearer == &low ? high : low);
      c = nearer;
    } else if (ray_meets_low || ray_meets_high) {
      c = ray_meets_low ? low : high;
    } else {
      continue;
    }
    // The heap's front is its nearest cell.
    if (heap.empty() || c.t0 <= heap.front().t0) {
      have_next = true;
    } else {
      push(c);
    }
  }
  // A wall the ray was not seen to cross in its box: its hit is where the
  // ray meets the wall's fitted plane, when that lies within the box along
  // the ray (its entry otherwise). Either keeps the box's bound.
  if (best && best->wall && !best->refined && !any) {
    if (auto plane = wall_plane(best->cell[0], best->cell[1], best->cell[2], best->cell[3])) {
      double along = dot(r.d, plane->second);
      double t = dot(plane->first - r.o, plane->second) / along;
      if (std::isfinite(t) && t >= best->t && t <= best_limit) best->t = t;
    }
  }
  if (best) best->limit = best->refined ? best->t : std::max(best->t, best_limit);
  return best;
}

namespace {
/// wall_crossing samples the ray across the wall's box at steps of at most
/// the tolerance (at least kWallMinSamples of them, at most
/// kWallMaxSamples), then bisects the first step whose ends lie on
/// different sides of the surface...
constexpr int kWallMinSamples = 8;
constexpr int kWallMaxSamples = 64;
/// ...down to this fraction of the pixel footprint along the ray.
constexpr double kWallPrecision = 1e-3;
constexpr int kWallMaxBisections = 60;
}  // namespace

WallCrossing Intersector::wall_crossing(const Ray& r, Hit& h, double limit, bool fine_only,
                                        bool* through_jump, std::array<double, 3>* nearest) {
  const std::array<double, 4>& c = h.cell;
  const std::array<double, 2> guess = {0.5 * (c[0] + c[1]), 0.5 * (c[2] + c[3])};
  const double dir_length = length(r.d);
  auto footprint_at = [&](double t) { return r.footprint0 + r.footprint1 * std::max(t, 0.0); };
  // The side of the displaced surface a point of the ray lies on: the sign
  // of its height over the base surface (along the base normal, at its
  // foot) less the displaced surface's height there. A jump in the height
  // is where the ray passes through the wall. 0: cannot tell (off the
  // domain, over budget, not finite, or a displacement with a tangential
  // part beyond the tolerance, for which the foot's height says nothing).
  double height_at = 0.0;       // the displaced surface's height at side()'s foot
  double nearest_g = fp::kInf;  // the sample nearest the surface, for `nearest`
  auto side = [&](double t, std::array<double, 3>& uvl) {
    if (!geo::base_foot(impl_->shape, r.o + r.d * t, uvl, guess)) return 0;
    if (!(uvl[0] >= 0.0 && uvl[0] <= 1.0 && uvl[1] >= 0.0 && uvl[1] <= 1.0)) return 0;
    auto q = try_point(uvl[0], uvl[1]);
    if (!q) return 0;
    geo::SurfacePoint<double> sp =
        geo::evaluate(impl_->shape, uvl[0], uvl[1], geo::SurfaceNeeds{true, true, false, false});
    Vec3<double> disp = *q - sp.P;
    double height = dot(disp, sp.N);
    if (!(length(disp - sp.N * height) <= s_.tolerance_px * footprint_at(t))) return 0;
    double g = uvl[2] - height;
    if (!std::isfinite(g)) return 0;
    height_at = height;
    if (nearest && std::fabs(g) < nearest_g) {
      nearest_g = std::fabs(g);
      *nearest = {t, uvl[0], uvl[1]};
    }
    return g > 0.0 ? 1 : -1;
  };
  double lo = h.t, hi = limit;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) return WallCrossing::kUnknown;
  double steps = std::ceil((hi - lo) * dir_length / (s_.tolerance_px * footprint_at(lo)));
  if (fine_only && !(steps <= kWallMaxSamples)) return WallCrossing::kUnknown;
  const int samples = int(std::clamp(steps, double(kWallMinSamples), double(kWallMaxSamples)));
  std::array<double, 3> uvl_lo, uvl_hi;
  const int start = side(lo, uvl_lo);
  if (start == 0) return WallCrossing::kUnknown;
  double height_lo = height_at, height_hi = height_at;
  bool found = false;
  const double entry = lo, step = (hi - lo) / samples;
  for (int k = 1; k <= samples && !found; ++k) {
    double t = k == samples ? limit : entry + step * k;
    int s = side(t, uvl_hi);
    if (s == 0) return WallCrossing::kUnknown;
    if (s != start) {
      hi = t;
      height_hi = height_at;
      found = true;
    } else {
      lo = t;
      height_lo = height_at;
    }
  }
  // No crossing seen: no hit in the box, when the steps were within the
  // tolerance; with coarser steps (a chord of more than kWallMaxSamples
  // tolerances) a thin sliver could lie between two, and the caller keeps
  // its old rule.
  if (!found) return steps <= kWallMaxSamples ? WallCrossing::kNone : WallCrossing::kUnknown;
  for (int it = 0; it < kWallMaxBisections; ++it) {
    if ((hi - lo) * dir_length <= kWallPrecision * footprint_at(lo)) break;
    double mid = 0.5 * (lo + hi);
    std::array<double, 3> uvl;
    int s = side(mid, uvl);
    if (s == 0) return WallCrossing::kUnknown;
    if (s == start) {
      lo = mid;
      height_lo = height_at;
    } else {
      hi = mid;
      height_hi = height_at;
      uvl_hi = uvl;
    }
  }
  // The surface's height across the bracket, a thousandth of a footprint
  // long, changes by more than the tolerance only at a jump: the ray passed
  // through the wall there, not the surface on either side.
  if (through_jump)
    *through_jump = !(std::fabs(height_hi - height_lo) <= s_.tolerance_px * footprint_at(lo));
  // The first point found past the crossing: on the surface's far side by
  // less than the precision, within the box along the ray.
  h.t = hi;
  h.u = uvl_hi[0];
  h.v = uvl_hi[1];
  return WallCrossing::kCrossed;
}

WallCrossing Intersector::sample_jump_cell(const Ray& r, const std::array<double, 4>& cell,
                                           double t0, double t1, double box_size, double tolerance,
                                           Hit& h) {
  const double dir_length = length(r.d);
  h = Hit{};
  h.t = std::max(t0, r.tmin);
  h.u = 0.5 * (cell[0] + cell[1]);
  h.v = 0.5 * (cell[2] + cell[3]);
  h.error = kBoxDiagonalPerSide * box_size;
  h.first_error = h.error;
  h.cell = cell;
  const double entry = h.t;
  bool through_jump = true;
  std::array<double, 3> nearest{};
  WallCrossing crossing = wall_crossing(r, h, t1, true, &through_jump, &nearest);
  if (crossing == WallCrossing::kNone) {
    // The ray may clip a corner of the surface between two samples (the
    // edge of a jump's high side, a sliver under a step long): Newton from
    // the sample nearest the surface finds such a root within the box.
    Hit n = h;
    n.t = nearest[0];
    if (!refine(r, cell[0], cell[1], cell[2], cell[3], n, nearest[1], nearest[2]) || n.t > t1)
      return crossing;
    n.first_error = n.error + std::max(0.0, n.t - entry) * dir_length;
    h = n;
    return WallCrossing::kCrossed;
  }
  if (crossing != WallCrossing::kCrossed) return crossing;
  h.refined = true;
  h.wall = through_jump;
  if (!through_jump) {
    // Past a crossing of the surface itself, Newton from the crossing puts
    // the hit on the surface; a root more than a step away is another one.
    // Without it (at a jump's foot Newton may go to the other side) the
    // crossing is the hit: the ray's height over the surface changes sign
    // within the bracket (a thousandth of a footprint), where the surface's
    // height changes by at most the tolerance and its tangential part is
    // within it, so the surface lies within two tolerances and the bracket.
    // Either way the first point where the ray meets the surface may lie
    // anywhere from the box's entry (a sliver thinner than a step), as for a
    // leaf's Newton root.
    Hit n = h;
    if (refine(r, cell[0], cell[1], cell[2], cell[3], n, h.u, h.v) &&
        std::fabs(n.t - h.t) * dir_length <= tolerance) {
      h = n;
    } else {
      h.error = std::min(h.error, 2.0 * tolerance + kWallPrecision * tolerance / s_.tolerance_px);
    }
    h.first_error = h.error + std::max(0.0, h.t - entry) * dir_length;
    return crossing;
  }
  // Through the wall: its normal (wall_normal) is fitted over a cell about
  // the tolerance across around the crossing, where the jump is the only
  // feature, as the wall rule's thin cells are; this one may be far larger.
  auto sp = geo::evaluate(impl_->shape, h.u, h.v);
  double lu = length(sp.dPdu), lv = length(sp.dPdv);
  double hu = 0.5 * (cell[1] - cell[0]), hv = 0.5 * (cell[3] - cell[2]);
  if (lu > 0) hu = std::min(hu, 0.5 * tolerance / lu);
  if (lv > 0) hv = std::min(hv, 0.5 * tolerance / lv);
  double cu = std::clamp(h.u, hu, 1.0 - hu), cv = std::clamp(h.v, hv, 1.0 - hv);
  h.cell = {cu - hu, cu + hu, cv - hv, cv + hv};
  return crossing;
}

std::optional<Hit> Intersector::closest(const Ray& ray, IntersectStats& stats) {
  return traverse(ray, stats, false);
}

bool Intersector::occluded(const Ray& ray, IntersectStats& stats) {
  return traverse(ray, stats, true).has_value();
}

}  // namespace relief::render
