// relief shader check|eval|bounds as a user runs them (through the command
// functions, with real files).
#include "cli/shader_cmd.h"
#include "cli/render_cmd.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace relief::cli {
namespace {

std::string write_tmp(const std::string& name, const std::string& text) {
  auto dir = std::filesystem::temp_directory_path() / "relief_cli_test";
  std::filesystem::create_directories(dir);
  auto p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

std::string lib(const std::string& f) {
  return std::string(RELIEF_SOURCE_DIR) + "/shaders/lib/" + f;
}

TEST(ShaderCheck, GoodShaderReportsTapeLengths) {
  ShaderToolOptions o;
  o.file = lib("wave.sl");
  std::ostringstream out, err;
  EXPECT_EQ(shader_check(o, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("displacement wave"), std::string::npos);
  EXPECT_NE(out.str().find("bound (P)"), std::string::npos);
}

TEST(ShaderCheck, ErrorsHaveFileLineColumnAndCaret) {
  ShaderToolOptions o;
  o.file =
      write_tmp("bad.sl", "displacement bad(float Km = 1) {\n  P += Km * N;\n  float x = ;\n}\n");
  std::ostringstream out, err;
  EXPECT_EQ(shader_check(o, out, err), 1);
  EXPECT_NE(err.str().find("bad.sl:3:13: error: expected expression"), std::string::npos)
      << err.str();
  EXPECT_NE(err.str().find("  float x = ;\n            ^"), std::string::npos) << err.str();
}

TEST(ShaderCheck, LoweringErrorsPointAtTheCall) {
  ShaderToolOptions o;
  o.file = write_tmp("per.sl", "displacement per(float p = 2) {\n  P += pnoise(u, u) * N;\n}\n");
  std::ostringstream out, err;
  EXPECT_EQ(shader_check(o, out, err), 1);
  EXPECT_NE(err.str().find("per.sl:2:8: error: pnoise periods must be constants"),
            std::string::npos)
      << err.str();
}

TEST(ShaderCheck, JobHeadersBesideTheShaderCanBeIncluded) {
  write_tmp("mine.h", "float twice(float x) { return 2 * x; }\n");
  ShaderToolOptions o;
  o.file = write_tmp("inc.sl", "#include \"mine.h\"\ndisplacement inc() { P += twice(u) * N; }\n");
  std::ostringstream out, err;
  EXPECT_EQ(shader_check(o, out, err), 0) << err.str();
}

TEST(ShaderEval, PrintsDisplacedPAndNAsJson) {
  ShaderToolOptions o;
  o.file = lib("wave.sl");
  o.u = "0.3";
  o.v = "0.6";
  o.json = true;
  o.params = {"Km=0.1"};
  std::ostringstream out, err;
  ASSERT_EQ(shader_eval(o, out, err), 0) << err.str();
  auto j = nlohmann::json::parse(out.str());
  ASSERT_EQ(j["P"].size(), 3u);
  ASSERT_EQ(j["N"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["P"][0].get<double>(), 0.3);  // the wave moves P along N = z
  EXPECT_NE(j["P"][2].get<double>(), 0.0);
}

TEST(ShaderEval, ArrayParametersFromParamAndIndexErrors) {
  ShaderToolOptions o;
  o.file = write_tmp("arr.sl",
                     "displacement arr(float w[3] = {1, 2, 3}) {\n"
                     "  P += w[u * 3] * N;\n"
                     "}\n");
  o.u = "0.5";
  o.v = "0.5";
  o.json = true;
  o.params = {"w=10,20,30"};
  std::ostringstream out, err;
  ASSERT_EQ(shader_eval(o, out, err), 0) << err.str();
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(out.str())["P"][2].get<double>(), 20);
  o.params = {"w=10,20"};
  std::ostringstream out2, err2;
  EXPECT_EQ(shader_eval(o, out2, err2), 1);
  EXPECT_NE(
      err2.str().find("arr.sl:1:24: error: parameter 'w' is a float[3]: give 3 numbers, not 2"),
      std::string::npos)
      << err2.str();
  o.params = {};
  o.u = "1.2";  // u * 3 = 3.6: past the array
  std::ostringstream out3, err3;
  EXPECT_EQ(shader_eval(o, out3, err3), 1);
  EXPECT_NE(err3.str().find("array index 3.6 is out of bounds for 'w' at "), std::string::npos)
      << err3.str();
}

TEST(ShaderBounds, ContractJsonAndTheEvalPointsInside) {
  for (const char* dom : {"affine", "reduced-affine", "interval"}) {
    ShaderToolOptions o;
    o.file = lib("wave.sl");
    o.u = "0.3:0.32";
    o.v = "0.6:0.62";
    o.domain = dom;
    o.json = true;
    std::ostringstream out, err;
    ASSERT_EQ(shader_bounds(o, out, err), 0) << err.str();
    auto j = nlohmann::json::parse(out.str());
    for (const char* key : {"discontinuous", "maybe_nan", "tape_length", "ops"})
      EXPECT_TRUE(j.contains(key)) << key;
    for (double u : {0.3, 0.31, 0.32})
      for (double v : {0.6, 0.61, 0.62}) {
        ShaderToolOptions e = o;
        e.u = std::to_string(u);
        e.v = std::to_string(v);
        std::ostringstream eo, ee;
        ASSERT_EQ(shader_eval(e, eo, ee), 0);
        auto p = nlohmann::json::parse(eo.str())["P"];
        for (int k = 0; k < 3; ++k) {
          EXPECT_LE(j["P"]["min"][k].get<double>(), p[k].get<double>()) << dom;
          EXPECT_GE(j["P"]["max"][k].get<double>(), p[k].get<double>()) << dom;
        }
      }
  }
}

TEST(ShaderBounds, BadArgumentsAreUsageErrors) {
  ShaderToolOptions o;
  o.file = lib("wave.sl");
  o.u = "0.5:0.1";
  std::ostringstream out, err;
  EXPECT_EQ(shader_bounds(o, out, err), 2);
  o.u = "0:1";
  o.domain = "fuzzy";
  EXPECT_EQ(shader_bounds(o, out, err), 2);
  o.domain = "affine";
  o.shape = "torus";
  EXPECT_EQ(shader_bounds(o, out, err), 2);
}

TEST(RenderCommand, BadScenesAreRefusedWithTheirJsonPath) {
  RenderToolOptions o;
  o.scene = write_tmp(
      "bad.json",
      R"({"camera": {"width": -4}, "objects": [{"shape": {"type": "sphere", "radius": 0}}]})");
  o.out = write_tmp("never.exr", "");
  std::ostringstream out, err;
  EXPECT_EQ(render_command(o, out, err), 1);
  EXPECT_NE(err.str().find("camera.width: must be >= 1"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("objects[0].shape.radius: must be > 0"), std::string::npos) << err.str();
  o.scene = write_tmp("broken.json", "{\"camera\": ");
  std::ostringstream err2;
  EXPECT_EQ(render_command(o, out, err2), 1);
  EXPECT_NE(err2.str().find("malformed JSON"), std::string::npos);
}

TEST(RenderCommand, RendersAnExrAndStats) {
  RenderToolOptions o;
  o.scene = write_tmp("tiny.json",
                      R"({"camera": {"eye": [0, -4, 0], "look_at": [0, 0, 0], "up": [0, 0, 1],
      "width": 16, "height": 12}, "objects": [{"shape": {"type": "sphere"}}]})");
  o.out = std::filesystem::temp_directory_path().string() + "/relief_cli_tiny.exr";
  o.stats = std::filesystem::temp_directory_path().string() + "/relief_cli_tiny.json";
  o.quiet = true;
  std::ostringstream out, err;
  ASSERT_EQ(render_command(o, out, err), 0) << err.str();
  std::ifstream sj(o.stats);
  auto j = nlohmann::json::parse(sj);
  for (const char* k : {"time_s", "rays", "range_evals", "boxes_tested", "peak_rss_bytes", "cache",
                        "geometry_bytes"})
    EXPECT_TRUE(j.contains(k)) << k;
  for (const char* k : {"limit_bytes", "peak_bytes", "hits", "misses", "evictions"})
    EXPECT_TRUE(j["cache"].contains(k)) << k;
  EXPECT_TRUE(std::filesystem::file_size(o.out) > 0);
}

}  // namespace
}  // namespace relief::cli
