// The image a render produces and a farm assembles: nine float channels per
// pixel (R G B A Z N.X N.Y N.Z cost), an optional tenth (err) kept as a plane
// of its own, and its writers. An EXR keeps every
// channel under the contract names (docs/http-api.md); a PNG is the
// tone-mapped sRGB preview. Nothing here knows about scenes or rendering, so
// the coordinator links it without the renderer.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace relief::image {

/// Channels R G B A Z N.X N.Y N.Z cost, row-major, top row first.
struct Image {
  int width = 0, height = 0;
  static constexpr int kChannels = 9;
  /// Where A, Z, N.X (then N.Y, N.Z) and cost sit in a pixel (R G B are 0-2).
  static constexpr int kAlpha = 3, kDepth = 4, kNormal = 5, kCost = 8;
  std::vector<float> pixels;  ///< width * height * kChannels
  /// The optional `err` channel (scene outputs "err"): per pixel, the
  /// certified bound on the distance from the reported hit to the true
  /// surface in pixel footprints (NaN where no bound is known, 0 where
  /// nothing is hit); row-major like `pixels`. Empty: the image has no err
  /// channel, and the nine contract channels stay exactly as they were.
  std::vector<float> err;
  bool has_err() const { return !err.empty(); }
  float* at(int x, int y) { return &pixels[(static_cast<std::size_t>(y) * width + x) * kChannels]; }
  const float* at(int x, int y) const {
    return &pixels[(static_cast<std::size_t>(y) * width + x) * kChannels];
  }
};

/// EXR through OpenImageIO with the contract channel names, and `err` last
/// when the image has it.
void write_exr(const Image& img, const std::string& path);
/// A tone-mapped sRGB preview (PNG).
void write_png(const Image& img, const std::string& path);

}  // namespace relief::image
