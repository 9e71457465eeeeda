// check_shaders: a shader that does not compile is reported with its
// object's JSON path, line, column and the rendered diagnostic.
#include "proto/scene_shaders.h"

#include <gtest/gtest.h>

#include "proto/test_scenes.h"

namespace relief::scene {
namespace {

using scene::test_scenes::small_scene;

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
