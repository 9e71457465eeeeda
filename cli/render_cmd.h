// `relief render SCENE.json -o OUT.exr [...]`: a local render.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>

namespace relief::cli {

struct RenderToolOptions {
  std::string scene, out, png, stats;
  std::optional<std::string> bounds, geometry, crop;
  std::optional<double> tolerance;
  std::optional<int> spp, tessellation;
  /// --frame N: the scene at frame N (keyframes and `time`); default its start frame.
  std::optional<int> frame;
  std::optional<std::string> cache, cache_policy, ray_order;
  int threads = 0;
  bool quiet = false;
  bool all_hits = false;
};

int render_command(const RenderToolOptions& o, std::ostream& out, std::ostream& err);

}  // namespace relief::cli
