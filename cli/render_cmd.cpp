#include "cli/render_cmd.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "proto/scene.h"
#include "worker/render.h"

namespace relief::cli {

int render_command(const RenderToolOptions& o, std::ostream& out, std::ostream& err) {
  std::vector<scene::Error> errors;
  auto s = scene::load_scene(o.scene, errors);
  if (!s) {
    for (const auto& e : errors) err << o.scene << ": " << e.to_string() << "\n";
    return 1;
  }
  render::RenderOptions ro;
  std::optional<render::Region> crop;
  render::ProgressCallback progress;
  if (o.bounds) {
    if (*o.bounds != "affine" && *o.bounds != "reduced-affine" && *o.bounds != "interval") {
      err << "error: --bounds must be affine, reduced-affine or interval\n";
      return 2;
    }
    ro.bounds = o.bounds;
  }
  if (o.geometry) {
    if (*o.geometry != "direct" && *o.geometry != "tessellate") {
      err << "error: --geometry must be direct or tessellate\n";
      return 2;
    }
    s->render.geometry = *o.geometry;
  }
  if (o.tessellation) s->render.tessellation = *o.tessellation;
  if (o.tolerance) {
    if (!(*o.tolerance > 0)) {
      err << "error: --tolerance must be > 0\n";
      return 2;
    }
    ro.tolerance_px = o.tolerance;
  }
  if (o.spp) {
    if (*o.spp < 1 || *o.spp > 1024) {
      err << "error: --spp must be 1 .. 1024\n";
      return 2;
    }
    ro.spp = o.spp;
  }
  if (o.cache) {
    if (*o.cache == "unlimited") {
      s->render.cache_bytes = -1;
    } else {
      char* end = nullptr;
      long long b = std::strtoll(o.cache->c_str(), &end, 10);
      if (end == o.cache->c_str() || *end || b < 0) {
        err << "error: --cache wants a byte count or unlimited\n";
        return 2;
      }
      s->render.cache_bytes = b;
    }
  }
  if (o.cache_policy) {
    if (*o.cache_policy != "paper" && *o.cache_policy != "clock") {
      err << "error: --cache-policy must be paper or clock\n";
      return 2;
    }
    s->render.cache_policy = *o.cache_policy;
  }
  if (o.ray_order) {
    if (*o.ray_order != "scanline" && *o.ray_order != "morton" && *o.ray_order != "hilbert") {
      err << "error: --ray-order must be scanline, morton or hilbert\n";
      return 2;
    }
    s->render.ray_order = *o.ray_order;
  }
  if (o.crop) {
    std::array<int, 4> c{};
    std::stringstream ss(*o.crop);
    std::string item;
    int n = 0;
    while (std::getline(ss, item, ',') && n < 4) c[n++] = std::atoi(item.c_str());
    if (n != 4) {
      err << "error: --crop wants X0,Y0,X1,Y1\n";
      return 2;
    }
    crop = c;
  }
  ro.threads = o.threads;
  ro.all_hits = o.all_hits;
  // A progress bar on a terminal: tiles, rays/s and the time left.
  auto t0 = std::chrono::steady_clock::now();
  std::mutex mu;
  if (!o.quiet && isatty(fileno(stderr))) {
    progress = [&](int done, int total, std::uint64_t rays) {
      std::lock_guard<std::mutex> lock(mu);
      double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      double eta = done > 0 ? el * (total - done) / done : 0;
      int bar = 30 * done / std::max(total, 1);
      std::fprintf(stderr, "\r[%.*s%*s] %d/%d tiles  %.0f rays/s  ETA %.0f s ", bar,
                   "==============================", 30 - bar, "", done, total,
                   el > 0 ? rays / el : 0.0, eta);
      if (done == total) std::fprintf(stderr, "\n");
    };
  }
  render::RenderStats st;
  render::Image img;
  try {
    img = render::render(*s, ro, st, crop, progress);
    render::write_exr(img, o.out);
    if (!o.png.empty()) render::write_png(img, o.png);
  } catch (const std::exception& e) {
    err << e.what() << "\n";
    return 1;
  }
  if (!o.stats.empty()) {
    nlohmann::json j = {{"time_s", st.time_s},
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
                          {"policy", s->render.cache_policy},
                          {"ray_order", s->render.ray_order}}},
                        {"geometry_bytes", st.geometry_bytes},
                        {"unresolved_cells", st.unresolved_cells},
                        {"warnings", st.warnings}};
    std::ofstream(o.stats) << j.dump(2) << "\n";
  }
  for (const std::string& w : st.warnings) err << "warning: " << w << "\n";
  if (st.unresolved_cells > 0) {
    // Said even with -q: the image has holes where the shader's value is
    // undefined (NaN, overflow, normalize of zero).
    err << "warning: " << st.unresolved_cells
        << " cells stayed unbounded or NaN however far they were split (a displacement that "
           "overflows, divides by zero or takes sqrt/log of a negative); they are left out of "
           "the image\n";
  }
  if (!o.quiet) {
    out << "wrote " << o.out << (o.png.empty() ? "" : " and " + o.png) << ": " << img.width << "x"
        << img.height << ", " << st.rays << " rays, " << st.range_evals << " range evaluations, "
        << st.time_s << " s\n";
  }
  return 0;
}

}  // namespace relief::cli
