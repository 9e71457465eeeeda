// Defence in depth (issue 14): the renderer refuses, or renders safely,
// the inputs the coordinator refuses, when they reach it without passing
// the scene loader (a Scene built in code, as a bug or a hostile job spec
// could hand it over): parameters of the wrong type, shaders in the wrong
// slot, runaway loops, a camera or a displacement far past Embree's valid
// ray range, and a set-up cancelled while it runs.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>

#include "proto/test_scenes.h"
#include "worker/render.h"

namespace relief::render {
namespace {

using scene::test_scenes::small_scene;

/// The message a Renderer's construction throws for `s`; "" when none.
std::string construction_error(const scene::Scene& s) {
  RenderOptions ro;
  ro.threads = 1;
  try {
    Renderer r(s, ro);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(RenderInput, AStringForAFloatParameterIsRefusedNotACrash) {
  scene::Scene s = small_scene("displacement d(float Km = 0.1) { P += Km * N; }");
  s.objects[0].displacement.params["Km"].text = "x";  // a string, no number
  const std::string e = construction_error(s);
  EXPECT_NE(e.find("objects[0].displacement.params.Km"), std::string::npos) << e;
  EXPECT_NE(e.find("is a float"), std::string::npos) << e;
  s.objects[0].displacement.params["Km"].v = {1, 2, 3};
  EXPECT_NE(construction_error(s).find("not 3 numbers"), std::string::npos);
  s.objects[0].displacement.params.clear();
  s.objects[0].displacement.params["nope"].v = {1};
  EXPECT_NE(construction_error(s).find("has no parameter 'nope'"), std::string::npos);
}

TEST(RenderInput, AShaderInTheWrongSlotIsRefusedNotACrash) {
  scene::Scene s = small_scene("surface d() { Ci = Cs; Oi = Os; }");
  EXPECT_NE(construction_error(s).find("the displacement slot takes a displacement shader"),
            std::string::npos);
  scene::Scene t = small_scene("displacement d() { P += 0.1 * N; }");
  t.objects[0].surface = t.objects[0].displacement;
  EXPECT_NE(construction_error(t).find("the surface slot takes a surface shader"),
            std::string::npos);
}

TEST(RenderInput, ARunawayLoopFailsTheSetUpAtOnce) {
  // Before: up to 5,461 world-box cells at the whole budget each.
  scene::Scene s =
      small_scene("displacement d() { float x = 0; while (1 > 0) { x += 1; } P += x * N; }");
  EXPECT_NE(construction_error(s).find("runs past the instruction budget"), std::string::npos);
  scene::Scene surf = small_scene("displacement d() { P += 0.1 * N; }");
  surf.shaders["s"] = {
      "s", "s.sl", "surface s() { float x = 0; while (x >= 0) { x += 1; } Ci = x * Cs; Oi = Os; }"};
  surf.objects[0].surface.shader = "s";
  EXPECT_NE(construction_error(surf).find("runs past the instruction budget"), std::string::npos);
}

/// Renders `s` on one thread; the image's alpha summed.
double alpha_sum(const scene::Scene& s) {
  RenderOptions ro;
  ro.threads = 1;
  RenderStats st;
  Image img = render(s, ro, st);
  double a = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) a += img.at(x, y)[Image::kAlpha];
  return a;
}

TEST(RenderInput, RaysPastEmbreesRangeMissInsteadOfAborting) {
  // An eye at 3e18: Embree's ray.valid() assertion aborted the worker.
  scene::Scene s = small_scene("displacement d() { P += 0.1 * N; }");
  s.camera.eye = {3e18, 0, 0};
  s.camera.look_at = {0, 0, 0};
  EXPECT_EQ(alpha_sum(s), 0.0);
  s.camera.eye = {std::nan(""), 0, 0};
  EXPECT_EQ(alpha_sum(s), 0.0);
  // Hits pushed out to 1e30: their shadow rays start out of range.
  scene::Scene far = small_scene("displacement d() { P += 1e30 * N; }");
  EXPECT_GE(alpha_sum(far), 0.0);  // rendered, whatever it shows
}

TEST(RenderInput, ARaisedSetUpCancelStopsTheConstruction) {
  scene::Scene s = small_scene("displacement d() { P += 0.1 * N; }");
  std::atomic<bool> cancel{true};
  RenderOptions ro;
  ro.threads = 1;
  ro.setup_cancel = &cancel;
  EXPECT_THROW(Renderer(s, ro), Cancelled);
  cancel = false;
  EXPECT_NO_THROW(Renderer(s, ro));
}

}  // namespace
}  // namespace relief::render
