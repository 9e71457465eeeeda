// relief render: a scene in, an image out. Camera rays per pixel, the direct
// intersector per displaced object, surface shaders in double with lights
// and shadow rays, tiles in parallel (TBB). Every pixel is computed
// independently of threads and tile order, so the output is bit-identical
// for any --threads.
//
// Objects without displacement are intersected analytically (analytic.h);
// Embree holds the scene BVH (embree_scene.h). A Renderer compiles a scene
// once and renders any number of regions of it: a farm worker keeps one per
// job, so its threads' state carries over from tile to tile.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "image/image.h"
#include "proto/scene.h"

namespace relief::render {

/// A region of the image: X0, Y0, X1, Y1 in pixels, X1 and Y1 exclusive.
using Region = std::array<int, 4>;
/// Called from the render threads as tiles finish (tiles done, total, rays
/// so far); keep it cheap.
using ProgressCallback = std::function<void(int, int, std::uint64_t)>;

/// How to render a scene, over its own settings. Where and with what
/// progress reports are arguments of each render call instead.
struct RenderOptions {
  std::optional<std::string> bounds;  ///< overrides scene.render.bounds
  std::optional<double> tolerance_px;
  std::optional<int> spp;
  int threads = 0;  ///< 0: all cores
  /// Study mode: no pruning beyond the closest hit (DisplacedSurface::all_hits).
  bool all_hits = false;
  /// Checked by the Renderer's construction (between shader compiles, world
  /// box cells and meshes): when it becomes true the construction stops and
  /// throws Cancelled. A farm worker raises it when the lease goes or the
  /// tile's wall-clock limit passes. nullptr: never cancelled.
  const std::atomic<bool>* setup_cancel = nullptr;
};

/// What render() returns: the image target's nine-channel image
/// (image/image.h, with the EXR and PNG writers), with the err plane when
/// the scene's outputs name "err".
using image::Image;

struct RenderStats {
  double time_s = 0;
  std::uint64_t rays = 0, range_evals = 0, boxes_tested = 0;
  std::uint64_t peak_rss_bytes = 0;
  long long cache_limit_bytes = 0;  ///< the whole process's budget; -1: unlimited
  /// The box caches (docs/cache.md): the sum of the threads' peaks (over
  /// the Renderer's life), and this call's hits, misses (= evaluated cell
  /// boxes), evicted nodes and range evaluations saved (= hits).
  std::uint64_t cache_peak_bytes = 0;
  std::uint64_t cache_hits = 0, cache_misses = 0, cache_evictions = 0, cache_evals_saved = 0;
  std::uint64_t cache_sweeps = 0;  ///< eviction passes
  std::uint64_t geometry_bytes = 0;
  /// Cells whose bound stayed unbounded or NaN however far they were split
  /// (a shader that overflows or divides by zero): left out, never hits.
  std::uint64_t unresolved_cells = 0;
  /// Where the traversal stopped subdividing (IntersectStats): the cells
  /// ended as leaves or by the flat-cell rule, their mean and largest depth,
  /// and how many reached the depth limit.
  std::uint64_t leaves = 0, leaf_depth_sum = 0, max_depth_leaves = 0;
  int leaf_depth_max = 0;
  /// What became of leaves where Newton failed (IntersectStats, the rules of
  /// docs/render.md): split on below the tolerance, found to be near misses,
  /// wall leaves the ray passes on one side, spurious flags dropped, and
  /// flagged cells decided by sampling above the leaves.
  std::uint64_t finer_leaves = 0, near_misses = 0, uncrossed_walls = 0, spurious_walls = 0,
                sampled_flagged = 0;
  /// The certified error (the err channel, docs/render.md) over this call's
  /// pixels whose first camera ray hit: the bound on the distance from the
  /// reported hit to the true surface, in pixel footprints, its maximum and
  /// mean. NaN when a hit pixel has no bound (a tessellated mesh's triangle);
  /// 0 with no hit pixel. Computed whether or not the scene asks for the
  /// channel.
  double err_max_px = 0, err_mean_px = 0;
  std::uint64_t err_pixels = 0;  ///< the hit pixels they are over
  /// Things the user should know about the scene (e.g. a displacement that
  /// may be NaN), found while preparing it.
  std::vector<std::string> warnings;
};

/// The largest magnitude of a traced ray's origin and direction components:
/// Embree's rays are float and invalid past about 1.8e18.
constexpr double kMaxRayCoordinate = 1e17;

struct Cancelled : std::runtime_error {
  Cancelled() : std::runtime_error("render cancelled") {}
};

/// A scene compiled for rendering: shaders, intersectors, the BVH (and the
/// tessellated meshes). Constructing it throws std::runtime_error when a
/// shader does not compile or is refused (scene::compile_ref: the wrong kind
/// for its slot, a bad parameter, a runaway loop), and Cancelled when
/// RenderOptions::setup_cancel is raised. Rays whose origin or direction is
/// not finite or past kMaxRayCoordinate are never traced (they miss).
/// render() may be called many times, not
/// concurrently; each call parallelizes over its region.
class Renderer {
 public:
  Renderer(const scene::Scene& s, const RenderOptions& opt);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders the region `crop` (nullopt: the whole image), reporting to
  /// `progress` (empty: no reports). Stats are added to `stats` for this call
  /// alone. When `cancel` becomes true the call stops early and throws
  /// Cancelled.
  Image render(const std::optional<Region>& crop, RenderStats& stats,
               const ProgressCallback& progress = {}, const std::atomic<bool>* cancel = nullptr);
  std::uint64_t geometry_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Renders once (a Renderer for one call), the region `crop` (nullopt: the
/// whole image) with reports to `progress`; throws std::runtime_error with a
/// readable message when a shader does not compile or an option is invalid.
Image render(const scene::Scene& s, const RenderOptions& opt, RenderStats& stats,
             const std::optional<Region>& crop = std::nullopt,
             const ProgressCallback& progress = {});

}  // namespace relief::render
