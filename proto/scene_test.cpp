// Scene format v1: the example scenes load, and every validation error names
// its JSON path.
#include "proto/scene.h"

#include <gtest/gtest.h>

#include <functional>

#include <nlohmann/json.hpp>

namespace relief::scene {
namespace {

const char* kMinimal = R"({
  "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_deg": 40,
             "width": 64, "height": 48, "spp": 1},
  "shaders": {"m": {"source": "surface m() { Ci = Cs; }"}},
  "objects": [{"shape": {"type": "sphere", "radius": 1}, "surface": {"shader": "m"}}]
})";

/// Parses kMinimal with one edit applied; returns the errors.
std::vector<Error> errors_after(const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = nlohmann::json::parse(kMinimal);
  edit(j);
  std::vector<Error> errs;
  auto s = parse_scene(j.dump(), "", errs);
  EXPECT_EQ(s.has_value(), errs.empty());
  return errs;
}

void expect_error(const std::function<void(nlohmann::json&)>& edit, const std::string& want) {
  std::vector<Error> errs = errors_after(edit);
  std::string all;
  for (const Error& e : errs) all += e.to_string() + "\n";
  EXPECT_NE(all.find(want), std::string::npos) << "wanted '" << want << "', got:\n" << all;
}

TEST(Scene, ExampleScenesLoad) {
  for (const char* name : {"wave", "nail", "ufo", "multi", "spikes"}) {
    std::vector<Error> errs;
    auto s = load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/" + name + ".json", errs);
    ASSERT_TRUE(s) << name << ": " << (errs.empty() ? "" : errs[0].to_string());
    EXPECT_FALSE(s->objects.empty());
    for (const auto& [n, src] : s->shaders) EXPECT_FALSE(src.source.empty()) << n;
  }
}

TEST(Scene, MinimalSceneHasTheDocumentedDefaults) {
  std::vector<Error> errs;
  auto s = parse_scene(kMinimal, "", errs);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->render.tolerance_px, 0.5);
  EXPECT_EQ(s->render.bounds, "reduced-affine");
  EXPECT_EQ(s->render.tile, 32);
  EXPECT_EQ(s->objects[0].shape.zmin, -1);
  EXPECT_EQ(s->outputs.size(), 4u);
}

TEST(Scene, ValidationErrorsNameTheirPath) {
  using J = nlohmann::json;
  expect_error([](J& j) { j["objects"][0]["shape"]["radius"] = -1; },
               "objects[0].shape.radius: must be > 0");
  expect_error([](J& j) { j["objects"][0]["shape"]["type"] = "torus"; },
               "objects[0].shape.type: must be one of");
  expect_error([](J& j) { j["objects"][0]["surface"]["shader"] = "nope"; },
               "objects[0].surface.shader: unknown shader 'nope'");
  expect_error([](J& j) { j["camera"]["width"] = 100000; }, "camera.width: must be <= 16384");
  expect_error([](J& j) { j["camera"]["width"] = "wide"; }, "camera.width: must be an integer");
  expect_error([](J& j) { j["camera"]["spp"] = 0; }, "camera.spp: must be >= 1");
  expect_error([](J& j) { j["camera"]["spp"] = 5000; }, "camera.spp: must be <= 1024");
  expect_error([](J& j) { j["camera"]["fov_deg"] = 0; }, "camera.fov_deg: must be > 0");
  expect_error([](J& j) { j["camera"]["eye"] = {1, 2}; }, "camera.eye: must be an array of 3");
  expect_error([](J& j) { j["camera"]["look_at"] = {0, 0, 5}; }, "camera.look_at: must differ");
  expect_error([](J& j) { j["camera"]["up"] = {0, 0, 1}; }, "camera.up: must not be parallel");
  expect_error([](J& j) { j["render"]["tile"] = 2; }, "render.tile: must be >= 4");
  expect_error([](J& j) { j["render"]["bounds"] = "taylor"; }, "render.bounds: must be one of");
  expect_error([](J& j) { j["render"]["cache_bytes"] = -5; }, "render.cache_bytes: must be");
  expect_error([](J& j) { j["render"]["cache_policy"] = "lru"; }, "render.cache_policy");
  expect_error([](J& j) { j["render"]["ray_order"] = "zigzag"; }, "render.ray_order");
  expect_error([](J& j) { j["render"]["tolerance_px"] = 0; }, "render.tolerance_px: must be > 0");
  expect_error([](J& j) { j["render"]["colour"] = 1; }, "render.colour: unknown field");
  expect_error(
      [](J& j) {
        j["shaders"]["m"] = {{"path", "m.sl"}};
      },
      "shaders.m.path: is not allowed here");
  expect_error([](J& j) { j["shaders"]["m"] = J::object(); }, "shaders.m: needs exactly one of");
  expect_error([](J& j) { j["lights"] = {{{"type", "laser"}}}; }, "lights[0].type: must be one of");
  expect_error(
      [](J& j) {
        j["lights"] = {{{"type", "point"}, {"intensity", -1}}};
      },
      "lights[0].intensity: must be >= 0");
  expect_error(
      [](J& j) {
        j["objects"][0]["transform"] = {{"scale", {1, 0, 1}}};
      },
      "objects[0].transform.scale: must not be 0");
  expect_error(
      [](J& j) {
        j["objects"][0]["shape"] = {{"type", "patch"}};
      },
      "objects[0].shape.P: is required");
  expect_error(
      [](J& j) {
        j["objects"][0]["shape"] = {{"type", "sphere"}, {"zmin", 1}, {"zmax", 0}};
      },
      "objects[0].shape.zmax: must be > zmin");
  expect_error(
      [](J& j) {
        j["objects"][0]["surface"]["params"] = {{"Kd", {1, 2}}};
      },
      "objects[0].surface.params.Kd: must be a number, a string or an array of 3");
  expect_error([](J& j) { j.erase("objects"); }, "objects: is required");
  expect_error([](J& j) { j["outputs"] = {"rgba", "alpha"}; }, "outputs[1]: must be one of");
}

TEST(Scene, CachePolicyAndRayOrderParse) {
  nlohmann::json j = nlohmann::json::parse(kMinimal);
  std::vector<Error> errs;
  auto d = parse_scene(j.dump(), "", errs);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->render.cache_policy, "clock");
  EXPECT_EQ(d->render.ray_order, "hilbert");
  j["render"] = {{"cache_policy", "paper"}, {"ray_order", "morton"}, {"cache_bytes", "unlimited"}};
  auto s = parse_scene(j.dump(), "", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  EXPECT_EQ(s->render.cache_policy, "paper");
  EXPECT_EQ(s->render.ray_order, "morton");
  EXPECT_EQ(s->render.cache_bytes, -1);
}

TEST(Scene, MalformedJsonIsAnError) {
  std::vector<Error> errs;
  EXPECT_FALSE(parse_scene("{\"camera\": ", "", errs));
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_NE(errs[0].message.find("malformed JSON"), std::string::npos);
}

TEST(Scene, MissingShaderFileIsAnError) {
  std::vector<Error> errs;
  std::string text = R"({"camera": {}, "shaders": {"w": {"path": "no-such.sl"}}, "objects": []})";
  EXPECT_FALSE(parse_scene(text, "/tmp", errs));
  ASSERT_FALSE(errs.empty());
  EXPECT_EQ(errs[0].path, "shaders.w.path");
  EXPECT_NE(errs[0].message.find("cannot read"), std::string::npos);
}

TEST(Scene, TooManyObjectsIsRefused) {
  Limits lim;
  lim.max_objects = 2;
  std::vector<Error> errs;
  std::string text =
      R"({"camera": {}, "objects": [{"shape": {"type": "disk"}}, {"shape": {"type": "disk"}},
                        {"shape": {"type": "disk"}}]})";
  EXPECT_FALSE(parse_scene(text, "", errs, lim));
  ASSERT_FALSE(errs.empty());
  EXPECT_EQ(errs[0].to_string(), "objects: more than 2 objects");
}

TEST(Scene, TransformMatrixScalesRotatesThenTranslates) {
  Transform t;
  t.scale = {2, 1, 1};
  t.rotate = {90, 0, 0, 1};
  t.translate = {10, 0, 0};
  auto m = t.matrix();
  // (1, 0, 0) -> scale (2, 0, 0) -> rotate (0, 2, 0) -> translate (10, 2, 0)
  EXPECT_NEAR(m[0] * 1 + m[3], 10, 1e-12);
  EXPECT_NEAR(m[4] * 1 + m[7], 2, 1e-12);
  EXPECT_NEAR(m[8] * 1 + m[11], 0, 1e-12);
}

}  // namespace
}  // namespace relief::scene
