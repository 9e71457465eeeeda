#include "worker/intersect.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "shaders/range/range.h"

namespace relief::render {

bool Box::unbounded() const {
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(lo[k]) || !std::isfinite(hi[k])) return true;
  return false;
}

double Box::size() const {
  double s = 0.0;
  for (int k = 0; k < 3; ++k) s = std::max(s, hi[k] - lo[k]);
  return s;
}

double Box::thickness() const {
  double s = fp::kInf;
  for (int k = 0; k < 3; ++k) s = std::min(s, hi[k] - lo[k]);
  return s;
}

bool slab(const Ray& r, const Box& b, double& t0, double& t1) {
  double lo = r.tmin, hi = r.tmax;
  for (int k = 0; k < 3; ++k) {
    double o = r.o[k], d = r.d[k];
    if (d == 0.0) {
      if (o < b.lo[k] || o > b.hi[k]) return false;
      continue;
    }
    // (box - o) / d, each end rounded outward; then widened by a relative
    // 2^-40 so that rounding in the ray itself cannot lose a grazing box.
    double a = (b.lo[k] - o) / d, c = (b.hi[k] - o) / d;
    double near = std::min(a, c), far = std::max(a, c);
    near = near - (std::fabs(near) * 0x1p-40 + 0x1p-1000);
    far = far + (std::fabs(far) * 0x1p-40 + 0x1p-1000);
    lo = std::max(lo, near);
    hi = std::min(hi, far);
    if (lo > hi) return false;
  }
  t0 = lo;
  t1 = hi;
  return true;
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
};
}  // namespace

struct Intersector::Impl {
  tape::Evaluator<ReducedAffine> ra;
  tape::Evaluator<Affine> af;
  tape::Evaluator<Interval> iv;
  /// The bounding tape (P only) in Dual: Newton and the surface samples
  /// need P and its parameter derivatives, never N (the shading normal is
  /// the renderer's, from the hit tape).
  tape::Evaluator<Dual> dual;
  geo::GlobalInputs bound_in, dual_in;   ///< resolved once: binding is per cell
  const std::vector<tape::Reg>* dual_P;  ///< P's registers in `dual`, resolved once
  std::vector<Cell> stack;               ///< traversal scratch, reused by every ray
  BoxCache* cache = nullptr;             ///< the thread's pool (not owned)
  std::uint32_t root = BoxCache::kNone;  ///< this object's root node in it
  Impl(const shading::CompiledShader& sh)
      : ra(sh.bound),
        af(sh.bound),
        iv(sh.bound),
        dual(sh.bound),
        bound_in(sh.bound),
        dual_in(sh.bound),
        dual_P(sh.bound.find_output("P")) {}
};

Intersector::Intersector(const DisplacedSurface& s) : impl_(new Impl(*s.shader)), s_(s) {}
Intersector::~Intersector() { delete impl_; }

void Intersector::set_cache(BoxCache* cache) {
  impl_->cache = cache && cache->enabled() ? cache : nullptr;
  impl_->root = BoxCache::kNone;
}

CacheNode Intersector::node(double u0, double u1, double v0, double v1) {
  std::array<double, 2> w{};
  Box b = bound(u0, u1, v0, v1, &w);
  return cache_node(b.lo.data(), b.hi.data(), b.discontinuous, w[0] >= w[1], b.maybe_nan);
}

namespace {
template <class T>
Box eval_box(tape::Evaluator<T>& ev, const geo::GlobalInputs& in, const shading::CompiledShader& sh,
             const geo::ShapeParams& shape, double u0, double u1, double v0, double v1,
             std::array<double, 2>* split) {
  T u = parameter<T>(u0, u1, 0), v = parameter<T>(v0, v1, 1);
  auto sp = geo::evaluate(shape, u, v);
  geo::bind_globals(ev, in, sp, u, v, u1 - u0, v1 - v0, {0, 0, 0});
  Box b;
  if (ev.try_run() != tape::EvalStatus::kOk) {
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = -fp::kInf;
      b.hi[k] = fp::kInf;
    }
    b.discontinuous = true;
    if (split) *split = {u1 - u0, v1 - v0};  // the longer side
    return b;
  }
  const auto& P = *sh.bound.find_output("P");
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
    } else if constexpr (std::is_same_v<T, Affine>) {
      wu += std::fabs(p.coef(kSymbolU));
      wv += std::fabs(p.coef(kSymbolV));
    }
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

Box Intersector::bound(double u0, double u1, double v0, double v1, std::array<double, 2>* split) {
  switch (s_.domain) {
    case BoundsDomain::kAffine:
      return eval_box(impl_->af, impl_->bound_in, *s_.shader, s_.shape, u0, u1, v0, v1, split);
    case BoundsDomain::kInterval:
      return eval_box(impl_->iv, impl_->bound_in, *s_.shader, s_.shape, u0, u1, v0, v1, split);
    default:
      return eval_box(impl_->ra, impl_->bound_in, *s_.shader, s_.shape, u0, u1, v0, v1, split);
  }
}

tape::Evaluator<Dual>& Intersector::bind_point(double u, double v, double du_width,
                                               double dv_width) {
  tape::Evaluator<Dual>& ev = impl_->dual;
  Dual du = Dual::variable(u, 0), dv = Dual::variable(v, 1);
  auto sp = geo::evaluate(s_.shape, du, dv);
  geo::bind_globals(ev, impl_->dual_in, sp, du, dv, du_width, dv_width, {0, 0, 0});
  return ev;
}

std::array<double, 3> Intersector::point_of(const tape::Evaluator<Dual>& ev) const {
  const auto& P = *impl_->dual_P;
  return {ev.reg(P[0]).v, ev.reg(P[1]).v, ev.reg(P[2]).v};
}

std::optional<std::array<double, 3>> Intersector::try_point(double u, double v, double du_width,
                                                            double dv_width) {
  tape::Evaluator<Dual>& ev = bind_point(u, v, du_width, dv_width);
  if (ev.try_run() != tape::EvalStatus::kOk) return std::nullopt;
  return point_of(ev);
}

std::array<double, 3> Intersector::point(double u, double v, double du_width, double dv_width) {
  tape::Evaluator<Dual>& ev = bind_point(u, v, du_width, dv_width);
  ev.run();
  return point_of(ev);
}

std::optional<std::array<double, 3>> Intersector::wall_normal(double u0, double u1, double v0,
                                                              double v1) {
  // 5 x 5 points of the surface over the cell, split in two by 2-means (the
  // two sides of the jump). The wall joins the sides: it contains the jump J
  // between their centres and the world tangent T of the curve in parameter
  // space that separates them (fitted through the midpoints of the sample
  // pairs that straddle it). Its normal is T x J.
  constexpr int kN = 5;
  std::array<std::array<double, 3>, kN * kN> p;
  auto uv = [&](int i, int j) {
    return std::array<double, 2>{u0 + (u1 - u0) * i / (kN - 1), v0 + (v1 - v0) * j / (kN - 1)};
  };
  for (int j = 0; j < kN; ++j)
    for (int i = 0; i < kN; ++i) {
      auto q = uv(i, j);
      auto sample = try_point(q[0], q[1], u1 - u0, v1 - v0);
      if (!sample) return std::nullopt;
      p[j * kN + i] = *sample;
      for (double x : p[j * kN + i])
        if (!std::isfinite(x)) return std::nullopt;
    }
  auto dist2 = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    double s = 0;
    for (int k = 0; k < 3; ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
    return s;
  };
  // Seeds: the extremes along the axis of largest spread.
  int axis = 0;
  double best = -1;
  std::array<int, 3> lo_i{}, hi_i{};
  for (int k = 0; k < 3; ++k) {
    for (int n = 0; n < kN * kN; ++n) {
      if (p[n][k] < p[lo_i[k]][k]) lo_i[k] = n;
      if (p[n][k] > p[hi_i[k]][k]) hi_i[k] = n;
    }
    double e = p[hi_i[k]][k] - p[lo_i[k]][k];
    if (e > best) best = e, axis = k;
  }
  std::array<double, 3> ca = p[lo_i[axis]], cb = p[hi_i[axis]];
  std::array<bool, kN * kN> side{};
  for (int it = 0; it < 8; ++it) {
    std::array<double, 3> sa{}, sb{};
    int na = 0, nb = 0;
    for (int n = 0; n < kN * kN; ++n) {
      side[n] = dist2(p[n], cb) < dist2(p[n], ca);
      for (int k = 0; k < 3; ++k) (side[n] ? sb : sa)[k] += p[n][k];
      (side[n] ? nb : na)++;
    }
    if (na == 0 || nb == 0) return std::nullopt;
    for (int k = 0; k < 3; ++k) ca[k] = sa[k] / na, cb[k] = sb[k] / nb;
  }
  std::array<double, 3> J{cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]};
  // The base surface's tangents at the centre map parameter directions to
  // world ones; the fit works in their lengths' units.
  auto sp = geo::evaluate(s_.shape, 0.5 * (u0 + u1), 0.5 * (v0 + v1));
  double lu = std::sqrt(sp.dPdu.x * sp.dPdu.x + sp.dPdu.y * sp.dPdu.y + sp.dPdu.z * sp.dPdu.z);
  double lv = std::sqrt(sp.dPdv.x * sp.dPdv.x + sp.dPdv.y * sp.dPdv.y + sp.dPdv.z * sp.dPdv.z);
  if (!(lu > 0) || !(lv > 0)) return std::nullopt;
  // Midpoints of the straddling pairs, then their principal direction.
  std::array<std::array<double, 2>, 2 * kN*(kN - 1)> m;
  int nm = 0;
  auto straddle = [&](int i0, int j0, int i1, int j1) {
    if (side[j0 * kN + i0] == side[j1 * kN + i1]) return;
    auto a = uv(i0, j0), b = uv(i1, j1);
    m[nm++] = {0.5 * (a[0] + b[0]) * lu, 0.5 * (a[1] + b[1]) * lv};
  };
  for (int j = 0; j < kN; ++j)
    for (int i = 0; i < kN; ++i) {
      if (i + 1 < kN) straddle(i, j, i + 1, j);
      if (j + 1 < kN) straddle(i, j, i, j + 1);
    }
  if (nm < 2) return std::nullopt;
  double mx = 0, my = 0;
  for (int k = 0; k < nm; ++k) mx += m[k][0], my += m[k][1];
  mx /= nm, my /= nm;
  double sxx = 0, syy = 0, sxy = 0;
  for (int k = 0; k < nm; ++k) {
    sxx += (m[k][0] - mx) * (m[k][0] - mx);
    syy += (m[k][1] - my) * (m[k][1] - my);
    sxy += (m[k][0] - mx) * (m[k][1] - my);
  }
  // Principal eigenvector of [[sxx, sxy], [sxy, syy]].
  double theta = 0.5 * std::atan2(2 * sxy, sxx - syy);
  double a = std::cos(theta) / lu, b = std::sin(theta) / lv;
  std::array<double, 3> T{a * sp.dPdu.x + b * sp.dPdv.x, a * sp.dPdu.y + b * sp.dPdv.y,
                          a * sp.dPdu.z + b * sp.dPdv.z};
  std::array<double, 3> n{T[1] * J[2] - T[2] * J[1], T[2] * J[0] - T[0] * J[2],
                          T[0] * J[1] - T[1] * J[0]};
  double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  double tl = std::sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2]);
  double jl = std::sqrt(J[0] * J[0] + J[1] * J[1] + J[2] * J[2]);
  if (!(len > 1e-9 * tl * jl) || !std::isfinite(len)) return std::nullopt;
  return std::array<double, 3>{n[0] / len, n[1] / len, n[2] / len};
}

bool Intersector::nan_at(double u0, double u1, double v0, double v1) {
  // At the centre, with the cell's widths as du and dv, as Newton binds them.
  auto p = try_point(0.5 * (u0 + u1), 0.5 * (v0 + v1), u1 - u0, v1 - v0);
  if (!p) return false;  // a budget overrun says nothing of NaN: keep the hit
  return std::isnan((*p)[0]) || std::isnan((*p)[1]) || std::isnan((*p)[2]);
}

bool Intersector::jump_seen(double u0, double u1, double v0, double v1, double box_size,
                            double tolerance) {
  // 5 x 5 points of the surface, corners included.
  constexpr int kN = 5;
  std::array<double, 3> lo{fp::kInf, fp::kInf, fp::kInf}, hi{-fp::kInf, -fp::kInf, -fp::kInf};
  for (int j = 0; j < kN; ++j)
    for (int i = 0; i < kN; ++i) {
      auto p =
          try_point(u0 + (u1 - u0) * i / (kN - 1), v0 + (v1 - v0) * j / (kN - 1), u1 - u0, v1 - v0);
      if (!p) return true;  // over budget, cannot tell: keep the wall
      for (int k = 0; k < 3; ++k) {
        if (!std::isfinite((*p)[k])) return true;
        lo[k] = std::min(lo[k], (*p)[k]);
        hi[k] = std::max(hi[k], (*p)[k]);
      }
    }
  double spread = 0.0;
  for (int k = 0; k < 3; ++k) spread = std::max(spread, hi[k] - lo[k]);
  return box_size <= 4.0 * spread + 2.0 * tolerance;
}

/// Newton on F(u, v, t) = P(u, v) - (o + t d) from the cell's centre; the hit
/// is kept only if it converges inside the (slightly grown) cell.
bool Intersector::refine(const Ray& ray, double u0, double u1, double v0, double v1, Hit& h) {
  tape::Evaluator<Dual>& ev = impl_->dual;
  const auto& P = *impl_->dual_P;
  double u = 0.5 * (u0 + u1), v = 0.5 * (v0 + v1), t = h.t;
  bool converged = false;
  double last_residual = 0.0, last_scale = 0.0;
  for (int it = 0; it < 12; ++it) {
    Dual du = Dual::variable(u, 0), dv = Dual::variable(v, 1);
    auto sp = geo::evaluate(s_.shape, du, dv);
    geo::bind_globals(ev, impl_->dual_in, sp, du, dv, u1 - u0, v1 - v0, {0, 0, 0});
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
    // Solve J x = f by Cramer's rule.
    auto det3 = [](double a[3][3]) {
      return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
             a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
             a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    };
    double det = det3(j);
    if (!std::isfinite(det) || det == 0.0) return false;
    double x[3];
    for (int c = 0; c < 3; ++c) {
      double m[3][3];
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 3; ++q) m[r][q] = q == c ? f[r] : j[r][q];
      x[c] = det3(m) / det;
    }
    u -= x[0];
    v -= x[1];
    t -= x[2];
    if (!std::isfinite(u) || !std::isfinite(v) || !std::isfinite(t)) return false;
    double err = std::fabs(f[0]) + std::fabs(f[1]) + std::fabs(f[2]);
    last_residual = err;
    last_scale = scale;
    if (err <= 1e-11 * (1.0 + scale) && std::fabs(x[0]) + std::fabs(x[1]) < 1e-10) {
      converged = true;
      break;
    }
  }
  // A converged point is a true intersection. It may lie in a neighbouring
  // cell (boxes overlap): keeping it is still sound, because traversal goes
  // on with tmax = t and any closer hit lies in a cell whose box starts
  // before t. Outside the parameter domain it is no hit of this surface.
  if (!converged) return false;
  if (u < -1e-9 || u > 1 + 1e-9 || v < -1e-9 || v > 1 + 1e-9) return false;
  if (t < ray.tmin || t > ray.tmax) return false;
  h.u = u;
  h.v = v;
  h.t = t;
  h.refined = true;
  h.error = 4 * last_residual + 1e-12 * (1.0 + last_scale);
  return true;
}

namespace {
/// 8 binary splits: cells of 1/16 of the domain in each parameter. Deeper,
/// the cells under an unbounded region multiply by 2 a level for every ray.
constexpr int kUnboundedDepth = 8;
}  // namespace

std::optional<Hit> Intersector::traverse(const Ray& ray, IntersectStats& stats, bool any) {
  Ray r = ray;
  BoxCache* cache = impl_->cache;
  constexpr std::uint32_t kNone = BoxCache::kNone;
  if (cache) cache->begin_ray();
  // Every decision below reads the cell's node (float box, flags, split), be
  // it fetched from the cache or just evaluated: the image does not depend
  // on the cache.
  auto set = [&](Cell& c, double u0, double u1, double v0, double v1, const CacheNode& n) {
    c.u0 = u0;
    c.u1 = u1;
    c.v0 = v0;
    c.v1 = v1;
    for (int k = 0; k < 3; ++k) {
      c.box.lo[k] = n.lo[k];
      c.box.hi[k] = n.hi[k];
    }
    c.box.discontinuous = n.discontinuous();
    c.box.maybe_nan = n.maybe_nan();
    c.split_u = n.split_u();
    ++stats.boxes_tested;
    return slab(r, c.box, c.t0, c.t1);
  };
  std::vector<Cell>& stack = impl_->stack;  // front to back: the nearer child is pushed last
  stack.clear();
  std::optional<Hit> best;
  double best_limit = r.tmax;
  Cell root;
  CacheNode rn;
  if (cache && impl_->root != kNone) {
    rn = cache->node(impl_->root);
    ++stats.cache_hits;
  } else {
    rn = node(0, 1, 0, 1);
    ++stats.range_evals;
    ++stats.cache_misses;
    if (cache) impl_->root = cache->make_root(rn);
  }
  root.node = cache ? impl_->root : kNone;
  if (!set(root, 0, 1, 0, 1, rn)) return std::nullopt;
  root.parent_size = root.grand_size = fp::kInf;
  root.parent_flagged = false;
  root.depth = 0;
  stack.push_back(root);
  while (!stack.empty()) {
    Cell c = stack.back();
    stack.pop_back();
    if (c.t0 > r.tmax) continue;  // pruned beyond the closest hit
    double size = c.box.unbounded() ? fp::kInf : c.box.size();
    // A cell still unbounded (or NaN) after kUnboundedDepth splits says
    // nothing about where the surface is (normalize of a zero vector, an
    // overflow, a NaN): it is left out as unresolved, counted, never a hit.
    if (size == fp::kInf && c.depth >= kUnboundedDepth) {
      ++stats.unresolved;
      continue;
    }
    double footprint = r.footprint0 + r.footprint1 * std::max(c.t0, 0.0);
    bool small = size <= s_.tolerance_px * footprint;
    // Discontinuity rule: a flagged box that stopped shrinking (by 10% over
    // two binary splits, one split of each parameter) is a wall, once its
    // thinnest extent is within the tolerance. The jump keeps the largest
    // extent fixed; the others shrink as the cell does, and until they are
    // small the box's entry can lie far in front of the wall (with interval
    // bounds the nail's shaft came out as the square prism of coarse boxes).
    bool wall = c.box.discontinuous && c.parent_flagged && size > 0.9 * c.grand_size &&
                c.box.thickness() <= s_.tolerance_px * footprint;
    // A flag can be spurious: mod() jumps at every period, yet a function of
    // it may be continuous (the spike field's radius), and its bound then
    // stays far wider than the surface however small the cell. A wall is
    // kept only when points of the surface sampled in the cell spread over
    // a good part of the box (a true jump puts samples on both sides);
    // otherwise the cell's hit must come from Newton, or there is none.
    bool spurious = false;
    if (!small && c.box.discontinuous && (wall || c.depth >= s_.max_depth) &&
        !jump_seen(c.u0, c.u1, c.v0, c.v1, size, s_.tolerance_px * footprint)) {
      spurious = true;
      wall = false;
    }
    if (small || wall || spurious || c.depth >= s_.max_depth) {
      Hit h;
      h.t = std::max(c.t0, r.tmin);
      h.u = 0.5 * (c.u0 + c.u1);
      h.v = 0.5 * (c.v0 + c.v1);
      h.wall = wall && !small;
      if (h.wall) h.cell = {c.u0, c.u1, c.v0, c.v1};
      h.error = std::sqrt(3.0) * size;  // until Newton refines it
      if (!h.wall) refine(r, c.u0, c.u1, c.v0, c.v1, h);
      if (spurious && !h.refined) {
        ++stats.spurious_walls;
        continue;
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
      // A refined hit is exact; an unrefined one is the box's entry, and the
      // surface it stands for lies somewhere up to the box's exit. A refined
      // hit before that exit replaces it; pruning keeps every cell that could
      // hold a hit before the current limit.
      double limit = h.refined ? h.t : std::min(c.t1, r.tmax);
      bool take = false;
      if (!best) {
        take = h.t <= r.tmax;
      } else if (h.refined) {
        take = best->refined ? h.t < best->t : h.t <= best_limit;
      } else {
        take = best->refined ? c.t1 < best->t : h.t < best->t;
      }
      if (take) {
        best = h;
        best_limit = limit;
        if (!s_.all_hits) r.tmax = limit;
      }
      if (any && best) return best;
      continue;
    }
    // Split along the parameter whose coefficients widen the box most.
    bool split_u = c.split_u;
    double mu = 0.5 * (c.u0 + c.u1), mv = 0.5 * (c.v0 + c.v1);
    double au1 = split_u ? mu : c.u1, av1 = split_u ? c.v1 : mv;  // first child: low half
    double du0 = split_u ? mu : c.u0, dv0 = split_u ? c.v0 : mv;  // second: high half
    CacheNode na, nd;
    std::uint32_t first = c.node != kNone ? cache->children(c.node) : kNone;
    if (first != kNone) {
      na = cache->node(first);
      nd = cache->node(first + 1);
      stats.cache_hits += 2;
    } else {
      na = node(c.u0, au1, c.v0, av1);
      nd = node(du0, c.u1, dv0, c.v1);
      stats.range_evals += 2;
      stats.cache_misses += 2;
      // A cell within a few leaf sizes of its leaves is seldom shared by the
      // next ray: a bounded kClock pool does not store its children.
      if (c.node != kNone && !(size <= cache->admit_leaves() * s_.tolerance_px * footprint)) {
        // The current ray's blocks are never evicted, so the handles on the
        // stack stay valid; checked all the same.
        if (cache->make_room()) {
          for (Cell& s : stack)
            if (s.node != kNone && !cache->live(s.node)) s.node = kNone;
          if (!cache->live(c.node)) c.node = kNone;
        }
        if (c.node != kNone) first = cache->attach(c.node, na, nd);
      }
    }
    Cell a, d;
    bool ha = set(a, c.u0, au1, c.v0, av1, na);
    bool hd = set(d, du0, c.u1, dv0, c.v1, nd);
    a.node = first;
    d.node = first == kNone ? kNone : first + 1;
    for (Cell* k : {&a, &d}) {
      k->parent_size = size;
      k->grand_size = c.parent_size;
      k->parent_flagged = c.box.discontinuous;
      k->depth = c.depth + 1;
    }
    if (ha && hd) {
      if (a.t0 <= d.t0) {
        stack.push_back(d);
        stack.push_back(a);
      } else {
        stack.push_back(a);
        stack.push_back(d);
      }
    } else if (ha) {
      stack.push_back(a);
    } else if (hd) {
      stack.push_back(d);
    }
  }
  return best;
}

std::optional<Hit> Intersector::closest(const Ray& ray, IntersectStats& stats) {
  return traverse(ray, stats, false);
}

bool Intersector::occluded(const Ray& ray, IntersectStats& stats) {
  return traverse(ray, stats, true).has_value();
}

}  // namespace relief::render
