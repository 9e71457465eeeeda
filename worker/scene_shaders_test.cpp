// Every example scene's shaders compile with the parameters the scene gives.
#include <gtest/gtest.h>

#include "proto/scene.h"
#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"

namespace relief {
namespace {

TEST(Scenes, ShadersCompileWithTheirParameters) {
  for (const char* name : {"wave", "nail", "ufo", "multi", "spikes"}) {
    std::vector<scene::Error> errs;
    auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/" + name + ".json", errs);
    ASSERT_TRUE(s) << name;
    for (const scene::Object& o : s->objects) {
      for (const scene::ShaderRef* ref : {&o.displacement, &o.surface}) {
        if (ref->shader.empty()) continue;
        const scene::ShaderSource& src = s->shaders.at(ref->shader);
        shading::CompileOptions co;
        co.lights = static_cast<int>(s->lights.size());
        for (const auto& [k, v] : ref->params) co.params[k] = shading::ParamValue{v.v, v.text};
        lang::Diagnostics d;
        auto sh = shading::compile_shader(src.file, src.source, lang::stock_library(), d, co);
        EXPECT_TRUE(sh) << name << " " << ref->shader << ": " << d.to_string();
      }
    }
  }
}

}  // namespace
}  // namespace relief
