// Scene format v1: the example scenes load, and every validation error names
// its JSON path.
#include "proto/scene.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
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
  for (const char* name : {"wave", "nail", "ufo", "multi", "spikes", "mesh"}) {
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
        j["objects"][0]["surface"]["params"] = {{"Kd", J::array()}};
      },
      "objects[0].surface.params.Kd: must be a number, a string, or an array of numbers");
  expect_error([](J& j) { j.erase("objects"); }, "objects: is required");
  expect_error([](J& j) { j["outputs"] = {"rgba", "alpha"}; }, "outputs[1]: must be one of");
}

TEST(Scene, ObjectAttributesReachItsShaderReferences) {
  nlohmann::json scene = nlohmann::json::parse(kMinimal);
  scene["objects"][0]["attributes"] = {
      {"user:layer", 2}, {"user:tag", "rock"}, {"user:tint", {1, 0.5, 0}}};
  std::vector<Error> errs;
  auto s = parse_scene(scene.dump(), "", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  const Object& o = s->objects[0];
  EXPECT_EQ(o.attributes.at("user:layer").v, std::vector<double>{2});
  EXPECT_EQ(o.attributes.at("user:tag").text, "rock");
  EXPECT_EQ(o.attributes.at("user:tint").v.size(), 3u);
  EXPECT_EQ(o.surface.attributes.size(), 3u);  // what attribute() sees
  EXPECT_EQ(o.surface.attributes.at("user:tag").text, "rock");
  using J = nlohmann::json;
  expect_error(
      [](J& j) {
        j["objects"][0]["attributes"] = {{"layer", 1}};
      },
      "objects[0].attributes.layer: an attribute is named category:name");
  expect_error(
      [](J& j) {
        j["objects"][0]["attributes"] = {{"user:", 1}};
      },
      "objects[0].attributes.user:: an attribute is named category:name");
  expect_error(
      [](J& j) {
        j["objects"][0]["attributes"] = {{"user:x", {{"a", 1}}}};
      },
      "objects[0].attributes.user:x: must be a number, a string");
  expect_error([](J& j) { j["objects"][0]["attributes"] = 5; },
               "objects[0].attributes: must be an object");
  expect_error(
      [](J& j) {
        for (int i = 0; i <= 256; ++i)
          j["objects"][0]["attributes"]["user:a" + std::to_string(i)] = i;
      },
      "objects[0].attributes: at most 256 attributes");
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

// Every error of some badly broken scenes, in the order they are collected:
// the loader's messages and their order are a contract (the coordinator and
// the CLI print them as they come).
const char* kBroken = R"({
  "camera": {"eye": [0, 0, "x"], "look_at": [0, 0, 1, 2], "up": [0, 1, 0], "fov_deg": 200,
             "width": 0, "height": 20000, "spp": 1.5, "zoom": 2},
  "render": {"tolerance_px": -1, "bounds": "taylor", "geometry": 3, "tessellation": 0,
             "cache_bytes": "lots", "cache_policy": "lru", "ray_order": "zigzag", "tile": 5000,
             "shadows": "yes", "extra": 1},
  "shaders": {"a": {"path": "x.sl", "source": "y"}, "b": {}, "c": {"path": "m.sl"},
              "d": {"source": 5, "what": 1}, "e": 7, "ok": {"source": "surface ok() {}"}},
  "lights": [{"type": "distant", "from": [1, 1, 1], "to": [1, 1, 1]},
             {"type": "laser", "intensity": -1, "color": [1, 2], "glow": 1}, 5, {}],
  "objects": [
    {"name": 5, "shape": {"type": "patch", "P": [[0, 0, 0], [1, 0, "a"], [0, 1, 0]]}},
    {"shape": {"type": "patch", "P": [[0, 0, 0], [1, 0, "a"], [0, 1, 0], [1, 1]]},
     "transform": {"scale": [0, 1, 0], "rotate": [1, 2, "x", 4], "translate": [1], "skew": 1}},
    {"shape": {"type": "sphere", "radius": 0, "thetamax": 400, "zmin": 2, "zmax": 1, "height": 1}},
    {"shape": {"type": "disk", "height": "h", "zmin": 0},
     "surface": {"shader": "zz", "params": {"a": [], "b": true, "c": [1, "x", 3], "d": "s",
                                            "e": 1}, "junk": 1},
     "displacement": {"params": 3}},
    {"shape": {"type": "cylinder", "radius": 2, "zmin": -3}, "transform": {"rotate": [1, 2, 3]},
     "surface": 4, "displacement": {"shader": "ok"}},
    {"shape": 3}, {"shape": {"type": "torus"}}, {}, "x"
  ],
  "outputs": ["rgba", 3, "alpha"],
  "bogus": 1
})";

std::vector<std::string> all_errors(const std::string& text, const std::string& base_dir,
                                    const Limits& lim = {}) {
  std::vector<Error> errs;
  EXPECT_FALSE(parse_scene(text, base_dir, errs, lim));
  std::vector<std::string> out;
  for (const Error& e : errs) out.push_back(e.to_string());
  // RELIEF_PRINT_SCENE_ERRORS=1 prints them as the C++ the tests below hold.
  if (const char* p = std::getenv("RELIEF_PRINT_SCENE_ERRORS"); p && std::string(p) == "1") {
    std::printf("---\n");
    for (const std::string& e : out) std::printf("      %s,\n", nlohmann::json(e).dump().c_str());
  }
  return out;
}

TEST(Scene, ErrorsComeInTheirDocumentedOrder) {
  const std::vector<std::string> want = {
      "camera.eye[2]: must be a finite number",
      "camera.look_at: must be an array of 3 numbers",
      "camera.fov_deg: must be <= 179",
      "camera.width: must be >= 1",
      "camera.height: must be <= 16384 (limit)",
      "camera.spp: must be an integer",
      "camera.zoom: unknown field",
      "render.tolerance_px: must be > 0",
      "render.bounds: must be one of affine, interval, reduced-affine, not 'taylor'",
      "render.geometry: must be a string",
      "render.tessellation: must be >= 1",
      "render.cache_bytes: must be a byte count >= 0 or \"unlimited\"",
      "render.cache_policy: must be one of clock, paper, not 'lru'",
      "render.ray_order: must be one of hilbert, morton, scanline, not 'zigzag'",
      "render.tile: must be <= 1024 (limit)",
      "render.shadows: must be true or false",
      "render.extra: unknown field",
      "shaders.a: needs exactly one of \"path\" and \"source\"",
      "shaders.b: needs exactly one of \"path\" and \"source\"",
      "shaders.c.path: is not allowed here: a job carries every shader as \"source\"",
      "shaders.d.source: must be a string",
      "shaders.d.what: unknown field",
      "shaders.e: must be an object",
      "shaders.e: needs exactly one of \"path\" and \"source\"",
      "lights[0].to: must differ from from",
      "lights[1].type: must be one of ambient, distant, point, not 'laser'",
      "lights[1].intensity: must be >= 0",
      "lights[1].color: must be an array of 3 numbers",
      "lights[1].glow: unknown field",
      "lights[2]: must be an object",
      "lights[2].type: is required",
      "lights[3].type: is required",
      "objects[0].name: must be a string",
      "objects[0].shape.P: must be an array of 4 points, in the order (0,0) (1,0) (0,1) (1,1)",
      "objects[1].shape.P[1][2]: must be a finite number",
      "objects[1].shape.P[3]: must be an array of 3 numbers",
      "objects[1].transform.translate: must be an array of 3 numbers",
      "objects[1].transform.scale: must not be 0",
      "objects[1].transform.scale: must not be 0",
      "objects[1].transform.rotate: must be [degrees, axis x, axis y, axis z]",
      "objects[1].transform.skew: unknown field",
      "objects[2].shape.radius: must be > 0",
      "objects[2].shape.thetamax: must be <= 360",
      "objects[2].shape.zmax: must be > zmin",
      "objects[2].shape.height: unknown field",
      "objects[3].shape.height: must be a number",
      "objects[3].shape.zmin: unknown field",
      "objects[3].displacement.shader: is required",
      "objects[3].displacement.params: must be an object",
      "objects[3].surface.params.a: must be a number, a string, or an array of numbers or of "
      "arrays of 3 numbers",
      "objects[3].surface.params.b: must be a number, a string, or an array of numbers or of "
      "arrays of 3 numbers",
      "objects[3].surface.params.c[1]: must be a finite number",
      "objects[3].surface.junk: unknown field",
      "objects[3].surface.shader: unknown shader 'zz' (not in \"shaders\")",
      "objects[4].transform.rotate: must be [degrees, axis x, axis y, axis z]",
      "objects[4].surface: must be an object",
      "objects[4].surface.shader: is required",
      "objects[5].shape: must be an object",
      "objects[5].shape.type: is required",
      "objects[6].shape.type: must be one of cylinder, disk, mesh, patch, sphere, not 'torus'",
      "objects[7].shape: is required",
      "objects[8]: must be an object",
      "objects[8].shape: is required",
      "outputs[1]: must be one of rgba, z, n, cost, err",
      "outputs[2]: must be one of rgba, z, n, cost, err",
      "bogus: unknown field",
  };
  EXPECT_EQ(all_errors(kBroken, ""), want);
}

TEST(Scene, ErrorsWithAFolderAndTightLimitsComeInOrder) {
  Limits lim;
  lim.max_shader_bytes = 4;
  lim.max_pixels = 100;
  lim.max_lights = 1;
  const char* text = R"({
    "camera": {"width": 20, "height": 20, "look_at": [0, 0, 5], "up": [0, 0, 3]},
    "shaders": {"long": {"source": "surface s() {}"}, "gone": {"path": "no-such.sl"},
                "big": {"path": "scenes/wave.json"}},
    "lights": [{}, {}],
    "objects": [{"shape": {"type": "disk"}, "surface": {"shader": "long"}}]
  })";
  const std::vector<std::string> want = {
      "camera.width: width x height is over the limit of 100 pixels",
      "camera.look_at: must differ from eye",
      "camera.up: must not be parallel to the view direction",
      "shaders.big.path: shader file is over the limit of 4 bytes",
      "shaders.gone.path: cannot read '" RELIEF_SOURCE_DIR "/no-such.sl'",
      "shaders.long.source: is over the limit of 4 bytes",
      "lights: more than 1 lights",
      "objects[0].surface.shader: unknown shader 'long' (not in \"shaders\")",
  };
  EXPECT_EQ(all_errors(text, RELIEF_SOURCE_DIR, lim), want);
}

TEST(Scene, ErrorsOfWrongSectionKindsComeInOrder) {
  Limits lim;
  lim.max_objects = 0;
  EXPECT_EQ(all_errors("[1]", ""), (std::vector<std::string>{
                                       "must be an object",
                                       "camera: is required",
                                       "objects: is required",
                                   }));
  EXPECT_EQ(all_errors(R"({"camera": 1, "render": [], "shaders": [], "lights": {}, "objects": 2,
                          "outputs": "rgba"})",
                       ""),
            (std::vector<std::string>{
                "camera: must be an object",
                "render: must be an object",
                "shaders: must be an object",
                "lights: must be an array",
                "objects: must be an array",
                "outputs: must be an array",
            }));
  EXPECT_EQ(all_errors(R"({"camera": {}, "objects": [{}], "lights": [], "outputs": []})", "", lim),
            (std::vector<std::string>{
                "objects: more than 0 objects",
            }));
}

// ---- issue 14: input the farm must refuse before anything walks it ----

std::vector<std::string> strings_of(const std::vector<Error>& errs) {
  std::vector<std::string> out;
  for (const Error& e : errs) out.push_back(e.to_string());
  return out;
}

TEST(SceneHardening, DeepNestingIsRefusedByThePreScan) {
  // 70,000 levels inside an object: the coordinator's recursive dump and
  // copy overflowed the stack. The pre-scan stops at the limit.
  constexpr int kDeep = 70000;
  std::string text = "{\"x\": " + std::string(kDeep, '[') + std::string(kDeep, ']') + "}";
  std::vector<Error> errs;
  EXPECT_FALSE(check_json(text, errs));
  EXPECT_EQ(strings_of(errs),
            (std::vector<std::string>{
                "x[0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0]"
                "[0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0]"
                "[0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0]"
                "[0][0][0]: nested deeper than the limit of 64 arrays and objects",
            }));
  errs.clear();
  EXPECT_FALSE(parse_scene(text, "", errs));
  ASSERT_EQ(errs.size(), 1u);
  // The limit counts containers: 64 deep passes, 65 does not.
  Limits lim;
  std::string ok = std::string(lim.max_json_depth, '[') + std::string(lim.max_json_depth, ']');
  std::string over = "[" + ok + "]";
  errs.clear();
  EXPECT_TRUE(check_json(ok, errs, lim));
  EXPECT_FALSE(check_json(over, errs, lim));
}

TEST(SceneHardening, OverflowingNumbersAreAnErrorWithTheirPath) {
  std::string text = kMinimal;
  text.replace(text.find("\"fov_deg\": 40"), 13, "\"fov_deg\": 1e999");
  std::vector<Error> e2;
  EXPECT_FALSE(parse_scene(text, "", e2));
  EXPECT_EQ(strings_of(e2),
            (std::vector<std::string>{"camera.fov_deg: number out of range: 1e999"}));
  e2.clear();
  EXPECT_FALSE(check_json("[1, -2e400]", e2));
  EXPECT_EQ(strings_of(e2), (std::vector<std::string>{"[1]: number out of range: -2e400"}));
}

TEST(SceneHardening, DuplicateKeysAreRefused) {
  std::string text = kMinimal;
  text.replace(text.find("\"spp\": 1"), 8, "\"spp\": 1, \"width\": 8");
  std::vector<Error> errs;
  EXPECT_FALSE(parse_scene(text, "", errs));
  EXPECT_EQ(strings_of(errs), (std::vector<std::string>{"camera.width: duplicate key"}));
  errs.clear();
  EXPECT_FALSE(check_json(R"({"a": [{"k": 1, "k": 2}]})", errs));
  EXPECT_EQ(strings_of(errs), (std::vector<std::string>{"a[0].k: duplicate key"}));
  errs.clear();
  EXPECT_FALSE(check_json("{\"a\": ", errs));
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_NE(errs[0].message.find("malformed JSON"), std::string::npos);
}

TEST(SceneHardening, PositionsScalesAndValuesHaveDocumentedRanges) {
  using nlohmann::json;
  auto one = [](const std::function<void(json&)>& edit) { return strings_of(errors_after(edit)); };
  // 3e18 made Embree abort on ray.valid() in every worker.
  EXPECT_EQ(one([](json& j) {
              j["camera"]["eye"] = {3e18, 0, 5};
            }),
            (std::vector<std::string>{"camera.eye[0]: must be in [-1e+09, 1e+09] (limit)"}));
  EXPECT_EQ(one([](json& j) {
              j["camera"]["look_at"] = {0, -2e9, 0};
            }),
            (std::vector<std::string>{"camera.look_at[1]: must be in [-1e+09, 1e+09] (limit)"}));
  EXPECT_EQ(one([](json& j) {
              j["objects"][0]["transform"]["translate"] = {0, 0, 1e10};
            }),
            (std::vector<std::string>{
                "objects[0].transform.translate[2]: must be in [-1e+09, 1e+09] (limit)"}));
  EXPECT_EQ(one([](json& j) {
              j["objects"][0]["transform"]["scale"] = {1e7, 1, 1};
            }),
            (std::vector<std::string>{
                "objects[0].transform.scale[0]: must be in [-1e+06, 1e+06] (limit)"}));
  EXPECT_EQ(one([](json& j) {
              j["objects"][0]["transform"]["scale"] = {1, 1e-12, 1};
            }),
            (std::vector<std::string>{
                "objects[0].transform.scale[1]: must be at least 1e-09 in magnitude (limit)"}));
  EXPECT_EQ(one([](json& j) {
              j["objects"][0]["transform"]["rotate"] = {1e300, 0, 0, 1};
            }),
            (std::vector<std::string>{
                "objects[0].transform.rotate[0]: must be in [-1e+09, 1e+09] (limit)"}));
  EXPECT_EQ(one([](json& j) { j["objects"][0]["shape"]["radius"] = 1e20; }),
            (std::vector<std::string>{"objects[0].shape.radius: must be <= 1e+09"}));
  EXPECT_EQ(one([](json& j) {
              j["lights"] = {{{"type", "point"}, {"from", {0, 0, 1e12}}}};
            }),
            (std::vector<std::string>{"lights[0].from[2]: must be in [-1e+09, 1e+09] (limit)"}));
  EXPECT_EQ(one([](json& j) {
              j["lights"] = {{{"type", "ambient"}, {"color", {1e31, 0, 0}}}};
            }),
            (std::vector<std::string>{"lights[0].color[0]: must be in [-1e+30, 1e+30] (limit)"}));
  EXPECT_EQ(one([](json& j) { j["objects"][0]["surface"]["params"]["Kd"] = -1e31; }),
            (std::vector<std::string>{
                "objects[0].surface.params.Kd: must be in [-1e+30, 1e+30] (limit)"}));
  // The stress scene at 1e6 stays inside.
  std::vector<Error> errs;
  EXPECT_TRUE(load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/stress/offset-1e6.json", errs));
}

// ---- frames and keyframes (issue 17)

/// kMinimal with frames 1..24 and keyframed values, evaluated at `frame`.
std::optional<Scene> animated_at(std::optional<int> frame, std::vector<Error>& errs,
                                 const std::string& interp = "linear") {
  nlohmann::json j = nlohmann::json::parse(kMinimal);
  j["frames"] = {{"start", 1}, {"end", 24}, {"step", 1}, {"fps", 12}};
  j["camera"]["eye"] = {{"keys", {{1, {0, 0, 5}}, {11, {10, 0, 5}}}}, {"interp", interp}};
  j["objects"][0]["transform"] = {{"translate", {{"keys", {{1, {0, 0, 0}}, {3, {0, 2, 0}}}}}}};
  j["objects"][0]["surface"]["params"] = {{"Kd", {{"keys", {{1, 0.0}, {5, 1.0}, {9, 0.5}}}}}};
  return parse_scene_at(j.dump(), "", frame, errs);
}

TEST(SceneFrames, KeysInterpolateLinearlyAndClampOutsideTheirFrames) {
  std::vector<Error> errs;
  auto s = animated_at(6, errs);
  ASSERT_TRUE(s) << errs[0].to_string();
  ASSERT_TRUE(s->frames);
  EXPECT_EQ(s->frames->count(), 24);
  EXPECT_EQ(*s->frame, 6);
  EXPECT_DOUBLE_EQ(s->time, 6.0 / 12);
  EXPECT_DOUBLE_EQ(s->camera.eye[0], 5.0);                      // halfway from frame 1 to 11
  EXPECT_DOUBLE_EQ(s->objects[0].transform.translate[1], 2.0);  // past the last key
  EXPECT_DOUBLE_EQ(s->objects[0].surface.params.at("Kd").v[0], 0.875);  // 1 + (0.5 - 1) / 4
  auto first = animated_at(std::nullopt, errs);  // no frame asked: the start frame
  ASSERT_TRUE(first);
  EXPECT_EQ(*first->frame, 1);
  EXPECT_DOUBLE_EQ(first->camera.eye[0], 0.0);
  EXPECT_DOUBLE_EQ(first->objects[0].surface.params.at("Kd").v[0], 0.0);
}

TEST(SceneFrames, SmoothKeysEaseInAndOut) {
  std::vector<Error> errs;
  // t = 0.1 -> smoothstep 0.028; at the middle both agree.
  auto s = animated_at(2, errs, "smooth");
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->camera.eye[0], 10 * 0.028, 1e-12);
  auto mid = animated_at(6, errs, "smooth");
  ASSERT_TRUE(mid);
  EXPECT_DOUBLE_EQ(mid->camera.eye[0], 5.0);
}

TEST(SceneFrames, AStaticSceneHasNoFrameAndTimeZero) {
  std::vector<Error> errs;
  auto s = parse_scene(kMinimal, "", errs);
  ASSERT_TRUE(s);
  EXPECT_FALSE(s->frames);
  EXPECT_FALSE(s->frame);
  EXPECT_EQ(s->time, 0.0);
  auto at = parse_scene_at(kMinimal, "", 48, errs);  // --frame on a static scene: time only
  ASSERT_TRUE(at);
  EXPECT_DOUBLE_EQ(at->time, 2.0);
}

TEST(SceneFrames, BadFramesAndKeysNameTheirPath) {
  expect_error(
      [](nlohmann::json& j) {
        j["frames"] = {{"start", 5}, {"end", 1}};
      },
      "frames.end: must be >= start");
  expect_error([](nlohmann::json& j) { j["frames"] = {{"start", 1}}; }, "frames.end: is required");
  expect_error(
      [](nlohmann::json& j) {
        j["frames"] = {{"start", 1}, {"end", 2}, {"step", 0}};
      },
      "frames.step: must be >= 1");
  expect_error(
      [](nlohmann::json& j) {
        j["frames"] = {{"start", 1}, {"end", 2}, {"by", 1}};
      },
      "frames.by: unknown field");
  expect_error(
      [](nlohmann::json& j) {
        j["frames"] = {{"start", 1}, {"end", 2}};
        j["camera"]["eye"] = {{"keys", {{2, {0, 0, 5}}, {1, {1, 0, 5}}}}};
      },
      "camera.eye.keys[1]: frames must increase");
  expect_error(
      [](nlohmann::json& j) {
        j["frames"] = {{"start", 1}, {"end", 2}};
        j["camera"]["eye"] = {{"keys", {{1, {0, 0, 5}}, {2, 3}}}};
      },
      "camera.eye.keys[1]: must have a value of the same size");
  expect_error(
      [](nlohmann::json& j) {
        j["frames"] = {{"start", 1}, {"end", 2}};
        j["camera"]["eye"] = {{"keys", {{1, {0, 0, 5}}}}, {"interp", "cubic"}};
      },
      "camera.eye.interp: must be one of linear, smooth");
  // Keys without a frame to evaluate them at.
  expect_error(
      [](nlohmann::json& j) {
        j["camera"]["fov_deg"] = {{"keys", {{1, 30}}}};
      },
      "camera.fov_deg: a keyframed value needs a frame");
  // A keyframed value is checked as the plain value at its frame.
  expect_error(
      [](nlohmann::json& j) {
        j["frames"] = {{"start", 1}, {"end", 2}};
        j["camera"]["fov_deg"] = {{"keys", {{1, 200}}}};
      },
      "camera.fov_deg: must be <= 179");
  std::vector<Error> errs;
  EXPECT_FALSE(animated_at(25, errs));
  ASSERT_FALSE(errs.empty());
  EXPECT_NE(errs[0].to_string().find("frame 25 is not one of the scene's (1 to 24 step 1)"),
            std::string::npos)
      << errs[0].to_string();
}

TEST(SceneFrames, TheAnimatedExampleLoadsAtEveryFrame) {
  std::string text, dir;
  std::vector<Error> errs;
  ASSERT_TRUE(
      read_scene_file(std::string(RELIEF_SOURCE_DIR) + "/scenes/wave-anim.json", text, dir, errs));
  for (int f = 1; f <= 24; ++f) {
    auto s = parse_scene_at(text, dir, f, errs);
    ASSERT_TRUE(s) << f << ": " << errs[0].to_string();
    EXPECT_DOUBLE_EQ(s->time, f / 24.0);
  }
}

}  // namespace
}  // namespace relief::scene

namespace relief::scene {
namespace {

TEST(Scene, TexturesParseAndTheirErrorsNameTheirPath) {
  nlohmann::json j = nlohmann::json::parse(kMinimal);
  const std::string sha(64, 'a');
  j["textures"] = {{"t/h.tif", {{"wrap", "clamp"}}}, {"t/c.png", {{"blob", sha}, {"bytes", 12}}}};
  std::vector<Error> errs;
  auto s = parse_scene(j.dump(), "/some/dir", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  EXPECT_EQ(s->textures.at("t/h.tif").wrap, "clamp");
  EXPECT_EQ(s->textures.at("t/c.png").blob, sha);
  EXPECT_EQ(s->textures.at("t/c.png").bytes, 12u);
  EXPECT_EQ(s->base_dir, "/some/dir");
  expect_error([](nlohmann::json& k) { k["textures"] = 3; }, "textures: must be an object");
  expect_error(
      [](nlohmann::json& k) {
        k["textures"]["a.tif"] = {{"wrap", "mirror"}};
      },
      "textures.a.tif.wrap");
  expect_error(
      [](nlohmann::json& k) {
        k["textures"]["a.tif"] = {{"blob", "XYZ"}, {"bytes", 1}};
      },
      "textures.a.tif.blob: must be a SHA-256");
  expect_error(
      [&](nlohmann::json& k) {
        k["textures"]["a.tif"] = {{"blob", std::string(64, 'b')}};
      },
      "\"blob\" and \"bytes\" go together");
  expect_error(
      [](nlohmann::json& k) {
        k["textures"]["a.tif"] = {{"bogus", 1}};
      },
      "textures.a.tif.bogus: unknown field");
}

TEST(Scene, MeshShapesParseAndTheirErrorsNameTheirPath) {
  nlohmann::json j = nlohmann::json::parse(kMinimal);
  const std::string sha(64, 'c');
  j["objects"][0]["shape"] = {{"type", "mesh"},
                              {"file", "models/rock.obj"},
                              {"crease_angle", 60},
                              {"blob", sha},
                              {"bytes", 99}};
  std::vector<Error> errs;
  auto s = parse_scene(j.dump(), "/some/dir", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  const Shape& sh = s->objects[0].shape;
  EXPECT_EQ(sh.type, "mesh");
  EXPECT_EQ(sh.file, "models/rock.obj");
  EXPECT_EQ(sh.crease_angle, 60);
  EXPECT_EQ(sh.blob, sha);
  EXPECT_EQ(sh.bytes, 99u);
  auto mesh = [](nlohmann::json shape) {
    return [shape](nlohmann::json& k) { k["objects"][0]["shape"] = shape; };
  };
  expect_error(mesh({{"type", "mesh"}}), "objects[0].shape.file: is required");
  expect_error(mesh({{"type", "mesh"}, {"file", ""}}), "objects[0].shape.file: must not be empty");
  expect_error(mesh({{"type", "mesh"}, {"file", 3}}), "objects[0].shape.file: must be a string");
  expect_error(mesh({{"type", "mesh"}, {"file", std::string(2000, 'x') + ".obj"}}),
               "objects[0].shape.file: is longer than 1024");
  expect_error(mesh({{"type", "mesh"}, {"file", "a.obj"}, {"crease_angle", 200}}),
               "objects[0].shape.crease_angle: must be <= 180");
  expect_error(mesh({{"type", "mesh"}, {"file", "a.obj"}, {"blob", "XYZ"}, {"bytes", 1}}),
               "objects[0].shape.blob: must be a SHA-256");
  expect_error(mesh({{"type", "mesh"}, {"file", "a.obj"}, {"bytes", -1}, {"blob", sha}}),
               "objects[0].shape.bytes: must be an integer >= 0");
  expect_error(mesh({{"type", "mesh"}, {"file", "a.obj"}, {"blob", sha}}),
               "\"blob\" and \"bytes\" go together");
  expect_error(mesh({{"type", "mesh"}, {"file", "a.obj"}, {"radius", 2}}),
               "objects[0].shape.radius: unknown field");
}

}  // namespace
}  // namespace relief::scene
