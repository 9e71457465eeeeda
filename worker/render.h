// relief render: a scene in, an image out. Camera rays per pixel, the direct
// intersector per displaced object, surface shaders in double with lights
// and shadow rays, tiles in parallel (TBB). Every pixel is computed
// independently of threads and tile order, so the output is bit-identical
// for any --threads.
//
// Objects without displacement are intersected analytically (analytic.h).
// Not yet (issue 4): Embree as the scene BVH (objects are tested one by one
// against their root boxes), the tessellation baseline, the box cache
// (issue 5), a progress bar.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "proto/scene.h"

namespace relief::render {

struct RenderOptions {
  std::optional<std::string> bounds;  ///< overrides scene.render.bounds
  std::optional<double> tolerance_px;
  std::optional<int> spp;
  int threads = 0;  ///< 0: all cores
  /// Region X0,Y0,X1,Y1 (X1, Y1 exclusive); empty: the whole image.
  std::optional<std::array<int, 4>> crop;
  /// Called from the render threads as tiles finish (tiles done, total,
  /// rays so far); keep it cheap. Empty: no progress reports.
  std::function<void(int, int, std::uint64_t)> progress;
};

/// Channels R G B A Z N.X N.Y N.Z cost, row-major, top row first.
struct Image {
  int width = 0, height = 0;
  static constexpr int kChannels = 9;
  std::vector<float> pixels;  ///< width * height * kChannels
  float* at(int x, int y) { return &pixels[(static_cast<std::size_t>(y) * width + x) * kChannels]; }
  const float* at(int x, int y) const {
    return &pixels[(static_cast<std::size_t>(y) * width + x) * kChannels];
  }
};

struct RenderStats {
  double time_s = 0;
  std::uint64_t rays = 0, range_evals = 0, boxes_tested = 0;
  std::uint64_t peak_rss_bytes = 0;
  long long cache_limit_bytes = 0;
  std::uint64_t geometry_bytes = 0;
};

/// Renders; throws std::runtime_error with a readable message when a shader
/// does not compile or an option is invalid.
Image render(const scene::Scene& s, const RenderOptions& opt, RenderStats& stats);

/// EXR through OpenImageIO with the contract channel names.
void write_exr(const Image& img, const std::string& path);
/// A tone-mapped sRGB preview (PNG).
void write_png(const Image& img, const std::string& path);

}  // namespace relief::render
