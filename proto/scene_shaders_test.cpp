// check_shaders: a shader that does not compile is reported with its
// object's JSON path, line, column and the rendered diagnostic.
#include "proto/scene_shaders.h"

#include <gtest/gtest.h>

namespace relief::scene {
namespace {

Scene small_scene(const char* displacement) {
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
  return *s;
}

TEST(SceneShaders, CheckShadersReportsLineAndColumn) {
  Scene s = small_scene("displacement d() {\\n  P += 0.1 * nosuch(P);\\n}");
  auto errs = check_shaders(s);
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_EQ(errs[0].path, "objects[0].displacement");
  EXPECT_EQ(errs[0].line, 2);
  EXPECT_GT(errs[0].column, 1);
  EXPECT_NE(errs[0].text.find("^"), std::string::npos);
  EXPECT_TRUE(check_shaders(small_scene("displacement d() { P += 0.1 * N; }")).empty());
}

}  // namespace
}  // namespace relief::scene
