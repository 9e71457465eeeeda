// Direct ray intersection of a displaced surface, without tessellation: the
// parameter domain is subdivided hierarchically, each cell bounded by a box
// from the bounding tape in a range domain, visited front to back and pruned
// beyond the closest hit (Heidrich & Seidel 1998, with Newton refinement of
// the final hit and splits along the parameter that widens the box most).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <utility>

#include "shaders/compile/compile.h"
#include "shaders/range/vec3.h"
#include "shaders/tape/eval.h"
#include "worker/cache.h"
#include "worker/shape.h"

namespace relief::render {

enum class BoundsDomain { kReducedAffine, kAffine, kInterval };

/// No end: a ray that runs until it hits something (well past any scene).
inline constexpr double kUnlimitedT = 1e300;
/// A box's diagonal is at most sqrt(3) times its largest extent: an
/// unrefined leaf's error bound, and the shadow offset's share of it.
inline constexpr double kBoxDiagonalPerSide = std::numbers::sqrt3;

struct Ray {
  Vec3<double> o, d;  ///< origin and direction (need not be unit)
  double tmin = 0.0, tmax = kUnlimitedT;
  /// World-space width of one pixel footprint at parameter t: f0 + f1 * t.
  /// Secondary rays carry the footprint of the primary ray that spawned them.
  double footprint0 = 0.0, footprint1 = 1e-3;
};

struct Hit {
  double t = 0.0;
  double u = 0.0, v = 0.0;
  /// A point where the ray crosses the surface: Newton converged inside the
  /// leaf cell, or (on a wall) the crossing was bracketed (wall_crossing).
  bool refined = false;
  bool wall = false;             ///< reported by the discontinuity rule
  std::array<double, 4> cell{};  ///< a wall's cell: u0, u1, v0, v1
  /// Bound on the distance from the reported point to the true surface
  /// (object space): the Newton residual when refined, the leaf box's
  /// diagonal otherwise.
  double error = 0.0;
  /// Bound on the distance from the reported point to the first point where
  /// the ray meets the surface (object space; the `err` channel): `error`
  /// plus how far behind that first point the reported one may lie. A leaf's
  /// Newton root may be the back of a feature smaller than the leaf, with
  /// the front between the box's entry and the root; the flat-cell rule's
  /// roots all lie within its window along the ray.
  double first_error = 0.0;
  /// Where the hit's window ends along the ray: t for a refined hit; for an
  /// unrefined one, the exit of its box, before which a refined hit of
  /// another primitive or object wins over it (the scene BVH's rule too).
  double limit = 0.0;
  unsigned prim = 0;     ///< tessellated meshes: the triangle
  float b1 = 0, b2 = 0;  ///< and its barycentric coordinates
};

struct IntersectStats {
  std::uint64_t range_evals = 0;
  std::uint64_t boxes_tested = 0;
  /// Cells left out because their box stayed unbounded (see traverse).
  std::uint64_t unresolved = 0;
  /// Flagged cells whose samples showed no jump and Newton no hit: dropped.
  std::uint64_t spurious_walls = 0;
  /// Wall leaves the ray passes on one side of the surface: dropped.
  std::uint64_t uncrossed_walls = 0;
  /// Leaves where Newton failed whose box the ray passes on one side of the
  /// surface all along (sampled): near misses, no hit.
  std::uint64_t near_misses = 0;
  /// Leaves where Newton failed, split on below the tolerance.
  std::uint64_t finer_leaves = 0;
  /// Flagged cells above the leaves decided by sampling the ray across
  /// their box (crossed: the hit; not crossed: dropped), not split on.
  std::uint64_t sampled_flagged = 0;
  /// Leaves dropped because the shader is NaN there (holes, see traverse).
  std::uint64_t nan_cells = 0;
  std::uint64_t cache_hits = 0;    ///< cell boxes read from the box cache
  std::uint64_t cache_misses = 0;  ///< cell boxes evaluated (every one, with no cache)
  /// The flat-cell rule: cells it ended with a hit, cells it showed to hold
  /// no hit, and cells evaluated again for their model (cached nodes keep
  /// only the box).
  std::uint64_t flat_hits = 0, flat_misses = 0, flat_evals = 0;
  /// Where subdivision stopped: cells ended by the flat-cell rule or as
  /// leaves (hit, dropped or crossed), their depths' sum and maximum, and
  /// those that reached the depth limit (DisplacedSurface::max_depth).
  std::uint64_t leaves = 0, leaf_depth_sum = 0, max_depth_leaves = 0;
  int leaf_depth_max = 0;
  void count_leaf(int depth, int max_depth) {
    ++leaves;
    leaf_depth_sum += static_cast<std::uint64_t>(depth);
    leaf_depth_max = std::max(leaf_depth_max, depth);
    if (depth >= max_depth) ++max_depth_leaves;
  }
};

struct DisplacedSurface {
  geo::ShapeParams shape;
  const shading::CompiledShader* shader = nullptr;  ///< bound and hit tapes
  double tolerance_px = 0.5;
  int max_depth = 40;
  BoundsDomain domain = BoundsDomain::kReducedAffine;
  /// A study mode (the paper's Fig. 7): visit every cell that may hold a hit
  /// instead of pruning beyond the closest one. The work grows; the hit can
  /// differ slightly where Newton converges, from a cell closest-hit order
  /// would have pruned, to a point just before the pruned limit.
  bool all_hits = false;
};

/// An axis-aligned box, rounded outward, with the range flags of its cell.
struct Box {
  Vec3<double> lo, hi;
  bool discontinuous = false;
  bool maybe_nan = false;  ///< the shader may be NaN somewhere in the cell
  bool unbounded() const;
  double size() const;       ///< largest extent
  double thickness() const;  ///< smallest extent
};

/// Conservative slab test: the parameter interval where the ray may be in
/// the box, widened so that a ray grazing the box is never lost.
bool slab(const Ray& r, const Box& b, double& t0, double& t1);
/// A ray as the slab test reads it, with its direction's reciprocals
/// computed once (the traversal tests many boxes per ray).
struct SlabRay {
  explicit SlabRay(const Ray& r);
  Vec3<double> o, d, inv;
  /// Per axis: which end of a box the ray meets first, or how it is tested.
  enum Mode : unsigned char { kPositive, kNegative, kParallel, kDivide };
  std::array<Mode, 3> mode;
};
/// The same test over [tmin, tmax].
bool slab(const SlabRay& r, double tmin, double tmax, const Box& b, double& t0, double& t1);

/// The reduced-affine form of the displaced P over a cell, per axis:
/// P(e_u, e_v) = x0 + xu e_u + xv e_v + [-err, err] for e_u, e_v in [-1, 1].
/// A parallelogram with a thickness: what the flat-cell rule intersects.
struct LinearModel {
  Vec3<double> x0, xu, xv, err;
  bool valid = false;
};

enum class WallCrossing { kCrossed, kNone, kUnknown };

/// Per-thread intersector: owns the evaluators (no allocation per ray).
class Intersector {
 public:
  explicit Intersector(const DisplacedSurface& s);
  ~Intersector();
  Intersector(const Intersector&) = delete;
  Intersector& operator=(const Intersector&) = delete;

  /// Traversal reads and stores cell boxes in `cache` (a thread's pool,
  /// shared by its intersectors; not owned; nullptr: none). Whatever the
  /// cache holds, the traversal takes the same decisions: it always works on
  /// the cell's node (float box rounded outward, flags, split direction).
  void set_cache(BoxCache* cache);
  /// Works on `shape` from now on instead of the surface's own: a mesh's
  /// triangle `prim` (worker/mesh.h). Each triangle keeps its own root in
  /// the cache; selecting the one already selected costs little.
  void select(const geo::ShapeParams& shape, unsigned prim);
  /// The base surface in use: the surface's shape or the selected one.
  const geo::ShapeParams& shape() const;
  /// The box of the displaced surface over a cell (one range evaluation).
  Box bound(double u0, double u1, double v0, double v1, std::array<double, 2>* split = nullptr,
            LinearModel* model = nullptr);
  std::optional<Hit> closest(const Ray& ray, IntersectStats& stats);
  /// Any hit in (tmin, tmax): for shadow rays.
  bool occluded(const Ray& ray, IntersectStats& stats);
  /// The displaced point at (u, v): the bounding tape in Dual; nullopt when
  /// the shader ran past its instruction budget.
  std::optional<Vec3<double>> try_point(double u, double v);
  /// Whether the displaced point at the cell's centre is NaN.
  bool nan_at(double u0, double u1, double v0, double v1);
  /// Whether points of the surface sampled in the cell spread over enough
  /// of its box (of size `box_size`) to show a true jump.
  bool jump_seen(double u0, double u1, double v0, double v1, double box_size, double tolerance);
  /// The largest extent of the surface's points sampled on the cell's grid
  /// (what jump_seen compares); -1 when a sample runs over budget or is not
  /// finite. Kept per cell.
  double sample_spread(double u0, double u1, double v0, double v1);
  /// The normal (object space, either orientation) of the wall a jump makes
  /// across the cell, from surface samples on its two sides; none when the
  /// samples show no clear jump.
  std::optional<Vec3<double>> wall_normal(double u0, double u1, double v0, double v1);
  /// The wall's plane: a point of it (between the samples on its two sides)
  /// and its normal, as wall_normal fits them.
  std::optional<std::pair<Vec3<double>, Vec3<double>>> wall_plane(double u0, double u1, double v0,
                                                                  double v1);
  /// The cell's cache node: its bound rounded outward to float, with the
  /// discontinuity flag and the split direction (one range evaluation).
  CacheNode node(double u0, double u1, double v0, double v1, LinearModel* model = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::optional<Hit> traverse(const Ray& ray, IntersectStats& stats, bool any);
  /// The Dual evaluator with the globals of (u, v) bound, ready to run.
  tape::Evaluator<Dual>& bind_point(double u, double v);
  /// P from the Dual evaluator after a run.
  Vec3<double> point_of(const tape::Evaluator<Dual>& ev) const;
  /// A wall's hit (h.wall, h.cell) moved to where the ray crosses the
  /// displaced surface between h.t and `limit` (kCrossed); kNone when every
  /// sample, at steps within the tolerance, lies on one side; kUnknown when
  /// a sample cannot tell or the steps had to be coarser (h unchanged in
  /// both).
  /// With `fine_only`, a chord of more than kWallMaxSamples tolerance steps
  /// is not sampled (kUnknown). `through_jump`, when given, says whether a
  /// crossing found passed through a jump of the surface (a wall);
  /// `nearest`, when given, gets (t, u, v) of the sample nearest the surface.
  WallCrossing wall_crossing(const Ray& ray, Hit& h, double limit, bool fine_only = false,
                             bool* through_jump = nullptr,
                             std::array<double, 3>* nearest = nullptr);
  /// A flagged cell whose box stopped shrinking but for a jump, decided by
  /// sampling the ray over [t0, t1] (traverse): kCrossed with `h` the hit (a
  /// wall's when the ray crossed the jump, else Newton's point from the
  /// crossing), kNone when the ray stays on one side, kUnknown when the
  /// sampling cannot tell or the chord is over kWallMaxSamples steps.
  WallCrossing sample_jump_cell(const Ray& ray, const std::array<double, 4>& cell, double t0,
                                double t1, double box_size, double tolerance, Hit& h);
  /// Newton from (start_u, start_v) and h.t, the cell's centre when NaN.
  bool refine(const Ray& ray, double u0, double u1, double v0, double v1, Hit& h,
              double start_u = std::numeric_limits<double>::quiet_NaN(),
              double start_v = std::numeric_limits<double>::quiet_NaN());
  const DisplacedSurface& s_;
};

}  // namespace relief::render
