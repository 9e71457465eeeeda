// Scenes for unit tests (header-only, for the test binaries of proto/ and
// worker/): a small displaced sphere with one distant and one ambient light,
// whose displacement shader is given as source text.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "proto/scene.h"

namespace relief::scene::test_scenes {

/// A 48 x 40 image of a unit sphere displaced by `displacement` (inline RSL
/// source, JSON-escaped), tiles of 8 pixels.
inline Scene small_scene(const char* displacement) {
  std::string text = std::string(R"({
    "camera": {"eye": [0, -3, 2], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40,
               "width": 48, "height": 40, "spp": 1},
    "render": {"tile": 8},
    "shaders": {"d": {"source": ")") +
                     displacement + R"("}},
    "lights": [{"type": "distant", "from": [1, -1, 2], "to": [0, 0, 0]}, {"type": "ambient", "intensity": 0.1}],
    "objects": [{"shape": {"type": "sphere", "radius": 1}, "displacement": {"shader": "d"}}]
  })";
  std::vector<Error> errs;
  auto s = parse_scene(text, "", errs);
  EXPECT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  return s ? *s : Scene{};
}

}  // namespace relief::scene::test_scenes
