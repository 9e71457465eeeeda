// `relief render` (render_cmd.h): the flags onto the scene's settings and the
// RenderOptions, one render, the EXR and PNG, the --stats JSON and what the
// user is told on stderr and stdout.
#include "cli/render_cmd.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "image/image.h"
#include "proto/scene.h"
#include "worker/render.h"
#include "worker/texture.h"

namespace relief::cli {
namespace {

/// The exit status of a flag that is not valid.
constexpr int kExitUsage = 2;
/// The exit status of a scene that does not load or a render that fails.
constexpr int kExitFailure = 1;
/// The highest --spp (the scene format's limit).
constexpr int kMaxSpp = 1024;

/// What the flags ask for beyond the scene's own settings.
struct RenderRequest {
  render::RenderOptions options;
  std::optional<render::Region> crop;
};

bool one_of(const std::string& value, std::initializer_list<const char*> choices) {
  for (const char* c : choices)
    if (value == c) return true;
  return false;
}

/// --bounds, --geometry, --tessellation, --tolerance and --spp; false (with
/// the message on `err`) at the first that is not valid.
bool apply_sampling_flags(const RenderToolOptions& o, scene::Scene& s, RenderRequest& req,
                          std::ostream& err) {
  if (o.bounds) {
    if (!one_of(*o.bounds, {"affine", "reduced-affine", "interval"})) {
      err << "error: --bounds must be affine, reduced-affine or interval\n";
      return false;
    }
    req.options.bounds = o.bounds;
  }
  if (o.geometry) {
    if (!one_of(*o.geometry, {"direct", "tessellate"})) {
      err << "error: --geometry must be direct or tessellate\n";
      return false;
    }
    s.render.geometry = *o.geometry;
  }
  if (o.tessellation) s.render.tessellation = *o.tessellation;
  if (o.tolerance) {
    if (!(*o.tolerance > 0)) {
      err << "error: --tolerance must be > 0\n";
      return false;
    }
    req.options.tolerance_px = o.tolerance;
  }
  if (o.spp) {
    if (*o.spp < 1 || *o.spp > kMaxSpp) {
      err << "error: --spp must be 1 .. 1024\n";
      return false;
    }
    req.options.spp = o.spp;
  }
  return true;
}

/// --cache, --cache-policy and --ray-order onto the scene's settings.
bool apply_cache_flags(const RenderToolOptions& o, scene::Scene& s, std::ostream& err) {
  if (o.cache) {
    if (*o.cache == "unlimited") {
      s.render.cache_bytes = -1;
    } else {
      char* end = nullptr;
      long long b = std::strtoll(o.cache->c_str(), &end, 10);
      if (end == o.cache->c_str() || *end || b < 0) {
        err << "error: --cache wants a byte count or unlimited\n";
        return false;
      }
      s.render.cache_bytes = b;
    }
  }
  if (o.cache_policy) {
    if (!one_of(*o.cache_policy, {"paper", "clock"})) {
      err << "error: --cache-policy must be paper or clock\n";
      return false;
    }
    s.render.cache_policy = *o.cache_policy;
  }
  if (o.ray_order) {
    if (!one_of(*o.ray_order, {"scanline", "morton", "hilbert"})) {
      err << "error: --ray-order must be scanline, morton or hilbert\n";
      return false;
    }
    s.render.ray_order = *o.ray_order;
  }
  return true;
}

/// --crop X0,Y0,X1,Y1 (whether it lies in the image is the renderer's check).
bool parse_crop(const std::string& text, render::Region& crop, std::ostream& err) {
  std::stringstream ss(text);
  std::string item;
  int n = 0;
  while (std::getline(ss, item, ',') && n < 4) crop[n++] = std::atoi(item.c_str());
  if (n != 4) {
    err << "error: --crop wants X0,Y0,X1,Y1\n";
    return false;
  }
  return true;
}

/// Every flag, in the order they are checked; false at the first that is
/// not valid.
bool apply_flags(const RenderToolOptions& o, scene::Scene& s, RenderRequest& req,
                 std::ostream& err) {
  if (!apply_sampling_flags(o, s, req, err) || !apply_cache_flags(o, s, err)) return false;
  if (o.crop) {
    render::Region crop{};
    if (!parse_crop(*o.crop, crop, err)) return false;
    req.crop = crop;
  }
  req.options.threads = o.threads;
  req.options.all_hits = o.all_hits;
  return true;
}

/// A progress bar on stderr: tiles, rays/s and the time left. Called from
/// the render threads.
class ProgressBar {
 public:
  void operator()(int done, int total, std::uint64_t rays) {
    std::lock_guard<std::mutex> lock(mu_);
    double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    double eta = done > 0 ? el * (total - done) / done : 0;
    int bar = kWidth * done / std::max(total, 1);
    std::fprintf(stderr, "\r[%.*s%*s] %d/%d tiles  %.0f rays/s  ETA %.0f s ", bar,
                 "==============================", kWidth - bar, "", done, total,
                 el > 0 ? rays / el : 0.0, eta);
    if (done == total) std::fprintf(stderr, "\n");
  }

 private:
  static constexpr int kWidth = 30;  ///< characters; the "=" string above has as many
  std::mutex mu_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

/// The --stats JSON (its keys are a contract: docs/render.md).
nlohmann::json stats_json(const render::RenderStats& st, const scene::RenderSettings& settings) {
  return {{"time_s", st.time_s},
          {"rays", st.rays},
          {"range_evals", st.range_evals},
          {"boxes_tested", st.boxes_tested},
          {"peak_rss_bytes", st.peak_rss_bytes},
          {"cache",
           {{"limit_bytes", st.cache_limit_bytes},
            {"peak_bytes", st.cache_peak_bytes},
            {"hits", st.cache_hits},
            {"misses", st.cache_misses},
            {"evictions", st.cache_evictions},
            {"evals_saved", st.cache_evals_saved},
            {"sweeps", st.cache_sweeps},
            {"policy", settings.cache_policy},
            {"ray_order", settings.ray_order}}},
          {"geometry_bytes", st.geometry_bytes},
          {"unresolved_cells", st.unresolved_cells},
          {"leaves", st.leaves},
          {"leaf_depth_mean", st.leaves ? double(st.leaf_depth_sum) / double(st.leaves) : 0.0},
          {"leaf_depth_max", st.leaf_depth_max},
          {"max_depth_leaves", st.max_depth_leaves},
          {"finer_leaves", st.finer_leaves},
          {"near_misses", st.near_misses},
          {"uncrossed_walls", st.uncrossed_walls},
          {"sampled_flagged", st.sampled_flagged},
          {"spurious_walls", st.spurious_walls},
          {"err_max_px", st.err_max_px},
          {"err_mean_px", st.err_mean_px},
          {"err_pixels", st.err_pixels},
          {"warnings", st.warnings}};
}

/// Warnings on stderr, said even with -q: unresolved cells are holes in the
/// image where the shader's value is undefined (NaN, overflow, normalize of
/// zero).
void print_warnings(const render::RenderStats& st, std::ostream& err) {
  for (const std::string& w : st.warnings) err << "warning: " << w << "\n";
  if (st.unresolved_cells > 0) {
    err << "warning: " << st.unresolved_cells
        << " cells stayed unbounded or NaN however far they were split (a displacement that "
           "overflows, divides by zero or takes sqrt/log of a negative); they are left out of "
           "the image\n";
  }
}

}  // namespace

int render_command(const RenderToolOptions& o, std::ostream& out, std::ostream& err) {
  std::vector<scene::Error> errors;
  std::string text, dir;
  std::optional<scene::Scene> s;
  if (scene::read_scene_file(o.scene, text, dir, errors))
    s = scene::parse_scene_at(text, dir, o.frame, errors);
  if (!s) {
    for (const auto& e : errors) err << o.scene << ": " << e.to_string() << "\n";
    return kExitFailure;
  }
  s->texture_resolver = render::file_texture_resolver(*s);
  RenderRequest req;
  if (!apply_flags(o, *s, req, err)) return kExitUsage;
  ProgressBar bar;
  render::ProgressCallback progress;
  if (!o.quiet && isatty(fileno(stderr))) progress = std::ref(bar);

  render::RenderStats st;
  image::Image img;
  try {
    img = render::render(*s, req.options, st, req.crop, progress);
    image::write_exr(img, o.out);
    if (!o.png.empty()) image::write_png(img, o.png);
  } catch (const std::exception& e) {
    err << e.what() << "\n";
    return kExitFailure;
  }
  if (!o.stats.empty()) std::ofstream(o.stats) << stats_json(st, s->render).dump(2) << "\n";
  print_warnings(st, err);
  if (!o.quiet) {
    out << "wrote " << o.out << (o.png.empty() ? "" : " and " + o.png) << ": " << img.width << "x"
        << img.height << ", " << st.rays << " rays, " << st.range_evals << " range evaluations, "
        << st.time_s << " s\n";
  }
  return 0;
}

}  // namespace relief::cli
