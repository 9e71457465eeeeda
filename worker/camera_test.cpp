// The camera's raster convention and footprints, and the lights' typed form:
// what Camera::primary and SceneLights resolve once for every sample.
#include <gtest/gtest.h>

#include <cmath>

#include "worker/camera.h"
#include "worker/lights.h"

namespace relief::render {
namespace {

scene::Camera square_camera(int size) {
  scene::Camera cam;
  cam.eye = {0, 0, 5};
  cam.look_at = {0, 0, 0};
  cam.up = {0, 1, 0};
  cam.fov_deg = 90;
  cam.width = cam.height = size;
  return cam;
}

TEST(Camera, PixelCentresStraddleTheViewAxisAndUpIsRasterMinusY) {
  Camera camera(square_camera(2), 1);
  WorldRay top_left = camera.primary(0, 0, 0), bottom_right = camera.primary(1, 1, 0);
  EXPECT_EQ(top_left.origin.z, 5.0);
  EXPECT_LT(top_left.dir.x, 0);
  EXPECT_GT(top_left.dir.y, 0);
  EXPECT_GT(bottom_right.dir.x, 0);
  EXPECT_LT(bottom_right.dir.y, 0);
  EXPECT_DOUBLE_EQ(top_left.dir.x, -bottom_right.dir.x);
  EXPECT_DOUBLE_EQ(top_left.dir.z, -1.0);  // forward, unit, plus the raster offsets
}

TEST(Camera, FootprintIsOnePixelsAngleTimesTheDistance) {
  // 90 degrees over 2 pixels: one pixel spans 1 unit at unit distance.
  Camera camera(square_camera(2), 1);
  WorldRay r = camera.primary(0, 0, 0);
  EXPECT_EQ(r.footprint0, 0.0);
  EXPECT_DOUBLE_EQ(r.footprint1, std::sqrt(dot(r.dir, r.dir)));
  EXPECT_DOUBLE_EQ(camera.secondary_footprint(3.0), 3.0);
  EXPECT_DOUBLE_EQ(camera.depth(2.0, r.dir), 2.0);
}

TEST(Camera, SamplesSitAtTheCentresOfAGridOverThePixel) {
  Camera one(square_camera(4), 1), four(square_camera(4), 4);
  Vec3<double> centre = one.primary(1, 2, 0).dir, sum{0, 0, 0};
  for (int k = 0; k < 4; ++k) sum = sum + four.primary(1, 2, k).dir;
  EXPECT_NEAR(sum.x / 4, centre.x, 1e-12);
  EXPECT_NEAR(sum.y / 4, centre.y, 1e-12);
  EXPECT_NE(four.primary(1, 2, 0).dir.x, four.primary(1, 2, 1).dir.x);
  EXPECT_NE(four.primary(1, 2, 0).dir.y, four.primary(1, 2, 2).dir.y);
}

TEST(Lights, AmbientLightsSumAndTheOthersKeepTheSceneOrder) {
  std::vector<scene::Light> in(4);
  in[0].type = "ambient";
  in[0].intensity = 0.25;
  in[1].type = "point";
  in[1].from = {0, 2, 0};
  in[2].type = "ambient";
  in[2].color = {1, 0, 0};
  in[3].type = "distant";
  in[3].from = {0, 0, 1};
  in[3].to = {0, 0, 0};
  SceneLights lights(in);
  EXPECT_EQ(lights.ambient.x, 1.25);
  EXPECT_EQ(lights.ambient.y, 0.25);
  ASSERT_EQ(lights.direct.size(), 2u);
  EXPECT_EQ(lights.direct[0].kind, LightKind::kPoint);
  EXPECT_EQ(lights.direct[1].kind, LightKind::kDistant);
  EXPECT_EQ(lights.direct[1].toward({5, 5, 5}).z, 1.0);
}

TEST(Lights, APointLightFallsOffWithTheSquaredDistanceAndShadowsEndAtIt) {
  std::vector<scene::Light> in(1);
  in[0].type = "point";
  in[0].from = {0, 2, 0};
  in[0].intensity = 8;
  SceneLights lights(in);
  const Light& l = lights.direct[0];
  Vec3<double> L = l.toward({0, 0, 0});
  EXPECT_EQ(L.y, 2.0);
  EXPECT_EQ(l.color_for(L).x, 2.0);
  EXPECT_EQ(l.shadow_tmax(), 1.0);
  EXPECT_EQ(light_kind("spot"), LightKind::kDistant);  // validation admits no other kind
}

}  // namespace
}  // namespace relief::render
