// check_shaders: a shader that does not compile is reported with its
// object's JSON path, line, column and the rendered diagnostic; so are a
// shader in the wrong slot, a parameter it does not declare or of the wrong
// type, and a runaway loop (issue 14).
#include "proto/scene_shaders.h"

#include <gtest/gtest.h>

#include "proto/test_scenes.h"
#include "shaders/tape/eval.h"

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

/// A one-object scene whose displacement and surface slots name `disp` and
/// `surf` (keys of shaders d, s, w; "" for none) with the given params.
Scene scene_with(const std::string& disp, const std::string& disp_params, const std::string& surf,
                 const std::string& surf_params) {
  auto slot = [](const std::string& name, const std::string& params) {
    return name.empty() ? std::string()
                        : R"({"shader": ")" + name + R"(", "params": {)" + params + "}}";
  };
  std::string obj = R"({"shape": {"type": "sphere", "radius": 1})";
  if (!disp.empty()) obj += R"(, "displacement": )" + slot(disp, disp_params);
  if (!surf.empty()) obj += R"(, "surface": )" + slot(surf, surf_params);
  obj += "}";
  std::string text = R"({
    "camera": {"eye": [0, -3, 2], "look_at": [0, 0, 0], "up": [0, 0, 1], "width": 8, "height": 8},
    "shaders": {
      "d": {"source": "displacement d(float Km = 0.1; color tint = 1; string mode = \"a\") { P += Km * N; }"},
      "s": {"source": "surface s(float Kd = 1) { Ci = Kd * Cs; Oi = Os; }"},
      "w": {"source": "displacement w(float Km = 0.1) {\n  float x = 0;\n  while (1 > 0) {\n    x += 1;\n  }\n  P += Km * x * N;\n}"},
      "a": {"source": "displacement a(float w[3] = {1, 2, 3}; point p[2] = {(0, 0, 0), (1, 1, 1)}; float j = 0) { P += w[j * u] * p[1] * N; }"},
      "n": {"source": "displacement n(float Km = 0.01) {\n  float x = 0; float i = 0;\n  for (i = 0; i < 100000; i += 1) { x += 1e-6; }\n  P += Km * x * N;\n}"}
    },
    "lights": [{"type": "distant", "from": [1, -1, 2], "to": [0, 0, 0]}],
    "objects": [)" + obj +
                     "]}";
  std::vector<Error> errs;
  auto s = parse_scene(text, "", errs);
  EXPECT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  return s ? *s : Scene{};
}

/// "path: message" of each error check_shaders finds.
std::vector<std::string> shader_errors(const Scene& s) {
  std::vector<std::string> out;
  for (const ShaderError& e : check_shaders(s)) out.push_back(e.path + ": " + e.message);
  return out;
}

TEST(SceneShaders, ParametersMustMatchTheirDeclaredTypes) {
  // A string for a float parameter segfaulted the coordinator and relief
  // render (the lowering read a number that was not there).
  EXPECT_EQ(shader_errors(scene_with("d", R"("Km": "x")", "", "")),
            (std::vector<std::string>{"objects[0].displacement.params.Km: parameter 'Km' is a "
                                      "float: give a number, not a string"}));
  EXPECT_EQ(shader_errors(scene_with("d", R"("Km": [1, 2, 3])", "", "")),
            (std::vector<std::string>{"objects[0].displacement.params.Km: parameter 'Km' is a "
                                      "float: give a number, not 3 numbers"}));
  EXPECT_EQ(shader_errors(scene_with("d", R"("tint": "red")", "", "")),
            (std::vector<std::string>{"objects[0].displacement.params.tint: parameter 'tint' is a "
                                      "color: give 3 numbers (or one, for all three), not a "
                                      "string"}));
  EXPECT_EQ(shader_errors(scene_with("d", R"("mode": 2)", "", "")),
            (std::vector<std::string>{"objects[0].displacement.params.mode: parameter 'mode' is a "
                                      "string: give a string, not a number"}));
  EXPECT_EQ(shader_errors(scene_with("", "", "s", R"("Kx": 1)")),
            (std::vector<std::string>{"objects[0].surface.params.Kx: shader 's' has no parameter "
                                      "'Kx' (its parameters: Kd)"}));
  // What fits compiles: a triple from one number or three, a string.
  EXPECT_TRUE(
      shader_errors(scene_with("d", R"("Km": 0.2, "tint": 0.5, "mode": "b")", "s", R"("Kd": 0.5)"))
          .empty());
  EXPECT_TRUE(shader_errors(scene_with("d", R"("tint": [1, 0, 0])", "", "")).empty());
}

TEST(SceneShaders, ArrayParametersTakeJsonArrays) {
  EXPECT_TRUE(
      shader_errors(scene_with("a", R"("w": [4, 5, 6], "p": [[1, 0, 0], [0, 1, 0]])", "", ""))
          .empty());
  EXPECT_EQ(shader_errors(scene_with("a", R"("w": [4, 5])", "", "")),
            (std::vector<std::string>{"objects[0].displacement.params.w: parameter 'w' is a "
                                      "float[3]: give 3 numbers, not 2 numbers"}));
  EXPECT_EQ(shader_errors(scene_with("a", R"("p": [1, 2, 3])", "", "")),
            (std::vector<std::string>{"objects[0].displacement.params.p: parameter 'p' is a "
                                      "point[2]: give 2 arrays of 3 numbers, not 3 numbers"}));
  EXPECT_EQ(shader_errors(scene_with("a", R"("w": 1)", "", "")),
            (std::vector<std::string>{"objects[0].displacement.params.w: parameter 'w' is a "
                                      "float[3]: give 3 numbers, not a number"}));
  // An index out of bounds where the probe evaluates is refused, and said so.
  auto errs = check_shaders(scene_with("a", R"("j": 10)", "", ""));
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_NE(errs[0].message.find("array index 5 is out of bounds for 'w'"), std::string::npos)
      << errs[0].message;
}

TEST(SceneShaders, ShaderKindsMustMatchTheirSlots) {
  // A surface shader as displacement segfaulted every worker that leased it.
  auto errs = check_shaders(scene_with("s", "", "", ""));
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_EQ(errs[0].path, "objects[0].displacement.shader");
  EXPECT_EQ(errs[0].message,
            "'s' is a surface shader; the displacement slot takes a displacement shader");
  EXPECT_EQ(errs[0].line, 1);
  EXPECT_EQ(shader_errors(scene_with("", "", "d", "")),
            (std::vector<std::string>{"objects[0].surface.shader: 'd' is a displacement shader; "
                                      "the surface slot takes a surface shader"}));
}

TEST(SceneShaders, ARunawayLoopIsRefusedWithTheLineOfTheLoop) {
  auto errs = check_shaders(scene_with("w", "", "", ""));
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_EQ(errs[0].path, "objects[0].displacement");
  EXPECT_EQ(errs[0].line, 3);  // while (1 > 0) {
  EXPECT_EQ(errs[0].column, 3);
  EXPECT_NE(errs[0].message.find("runs past the instruction budget of 4000000"), std::string::npos)
      << errs[0].message;
  EXPECT_NE(errs[0].text.find("while (1 > 0)"), std::string::npos) << errs[0].text;
  // A legal loop of 10^5 iterations is no runaway.
  EXPECT_TRUE(shader_errors(scene_with("n", "", "", "")).empty());
}

TEST(SceneShaders, ARunawayLoopInsideAnotherIsTheOneNamed) {
  Scene s = scene_with("d", "", "", "");
  s.shaders["d"].source =
      "displacement d() {\n  float x = 0; float i = 0;\n  for (i = 0; i < 3; i += 1) {\n"
      "    while (x >= 0) { x += 1; }\n  }\n  P += x * N;\n}";
  auto errs = check_shaders(s);
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_EQ(errs[0].line, 4);
}

TEST(SceneShaders, ObjectsSharingAShaderAreProbedOnce) {
  // 2 objects with the same runaway shader and parameters: one probe, one
  // error (the first object's); a different parameter value probes again.
  Scene s = scene_with("w", "", "", "");
  s.objects.push_back(s.objects[0]);
  EXPECT_EQ(check_shaders(s).size(), 1u);
  s.objects[1].displacement.params["Km"].v = {0.2};
  EXPECT_EQ(check_shaders(s).size(), 2u);
}

// The shader global `time` (issue 17): the scene's frame / fps, folded in
// as a constant when the shader compiles.
TEST(SceneShaders, TimeIsTheScenesFrameOverFps) {
  std::string text = R"({
    "frames": {"start": 1, "end": 48, "fps": 8},
    "camera": {"eye": [0, -3, 2], "look_at": [0, 0, 0], "up": [0, 0, 1], "width": 8, "height": 8},
    "shaders": {"d": {"source": "displacement d() { P += time * normalize(N); }"},
                "s": {"source": "surface s() { Ci = color(time, 0, 0); Oi = 1; }"}},
    "objects": [{"shape": {"type": "sphere", "radius": 1}, "displacement": {"shader": "d"},
                 "surface": {"shader": "s"}}]})";
  for (int frame : {1, 12, 48}) {
    std::vector<Error> errs;
    auto s = parse_scene_at(text, "", frame, errs);
    ASSERT_TRUE(s) << errs[0].to_string();
    auto d = compile_ref(*s, s->objects[0].displacement, "", 0, identity4(),
                         lang::ShaderKind::kDisplacement);
    tape::Evaluator<double> ev(d.full);
    for (const char* n : {"P.x", "P.y", "N.x", "N.y"}) ev.set_input(n, 0.0);
    ev.set_input("P.z", 1.0);
    ev.set_input("N.z", 1.0);
    ev.run();
    EXPECT_DOUBLE_EQ(ev.reg((*d.full.find_output("P"))[2]), 1.0 + frame / 8.0) << frame;
    auto sh =
        compile_ref(*s, s->objects[0].surface, "", 0, identity4(), lang::ShaderKind::kSurface);
    tape::Evaluator<double> es(sh.shade);
    es.run();
    EXPECT_DOUBLE_EQ(es.reg((*sh.shade.find_output("Ci"))[0]), frame / 8.0) << frame;
  }
}

}  // namespace
}  // namespace relief::scene
