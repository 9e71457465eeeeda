// Every stock shader in shaders/lib checks cleanly, with the kind, parameters
// and globals its header comment promises.
#include <gtest/gtest.h>

#include "shaders/lang/stock_library.h"
#include "shaders/lang/test_support.h"

namespace relief::lang {
namespace {

TEST(StockShaders, AllArePresent) {
  for (const char* name : {"wave.sl", "nail.sl", "ufo.sl", "dented.sl", "threads.sl", "matte.sl",
                           "plastic.sl", "metal.sl", "wood.sl"}) {
    EXPECT_TRUE(stock_shaders().count(name)) << name;
  }
  EXPECT_TRUE(stock_library().count("relief.h"));
}

TEST(StockShaders, EachChecksWithoutErrorsOrWarnings) {
  for (const auto& [name, text] : stock_shaders()) {
    SCOPED_TRACE(name);
    EXPECT_EQ(text.rfind("/* " + name.substr(0, name.size() - 3) + ".sl: ", 0), 0u)
        << "header comment";
    auto run = testing::compile(text, stock_library(), {}, name);
    EXPECT_TRUE(run->ok()) << run->text();
    EXPECT_EQ(run->diags.all().size(), 0u) << run->text();
  }
}

std::unique_ptr<testing::Run> stock(const std::string& name) {
  return testing::compile(stock_shaders().at(name), stock_library(), {}, name);
}

TEST(StockShaders, DisplacementShadersWritePAndN) {
  for (const char* name : {"wave.sl", "nail.sl", "ufo.sl", "dented.sl", "threads.sl"}) {
    SCOPED_TRACE(name);
    auto run = stock(name);
    ASSERT_TRUE(run->ok());
    const ShaderInfo& info = run->program->info;
    EXPECT_EQ(info.kind, ShaderKind::kDisplacement);
    EXPECT_TRUE(info.writes.contains(GlobalId::kP));
    EXPECT_TRUE(info.writes.contains(GlobalId::kN));
    EXPECT_TRUE(info.reads.contains(GlobalId::kN));
    for (const ParamInfo& p : info.params) EXPECT_TRUE(p.default_value) << p.name;
  }
}

TEST(StockShaders, SurfaceShadersWriteCiAndOi) {
  for (const char* name : {"matte.sl", "plastic.sl", "metal.sl", "wood.sl"}) {
    SCOPED_TRACE(name);
    auto run = stock(name);
    ASSERT_TRUE(run->ok());
    const ShaderInfo& info = run->program->info;
    EXPECT_EQ(info.kind, ShaderKind::kSurface);
    EXPECT_TRUE(info.writes.contains(GlobalId::kCi));
    EXPECT_TRUE(info.writes.contains(GlobalId::kOi));
    EXPECT_FALSE(info.writes.contains(GlobalId::kP));
  }
}

TEST(StockShaders, WaveUsesTheIncludeAndItsParameters) {
  auto run = stock("wave.sl");
  ASSERT_TRUE(run->ok());
  const ShaderInfo& info = run->program->info;
  EXPECT_EQ(info.name, "wave");
  ASSERT_TRUE(info.find_param("Km"));
  EXPECT_DOUBLE_EQ(info.find_param("Km")->default_value->v[0], 0.05);
  ASSERT_EQ(info.functions.size(), 1u);
  EXPECT_EQ(info.functions[0]->name, "relief_radial_dist");
  EXPECT_EQ(run->program->sources.name(info.functions[0]->loc.file), "relief.h");
  EXPECT_TRUE(info.reads.contains(GlobalId::kS));
  EXPECT_TRUE(info.reads.contains(GlobalId::kT));
}

TEST(StockShaders, WoodTakesColorParameters) {
  auto run = stock("wood.sl");
  ASSERT_TRUE(run->ok());
  const ParamInfo* light = run->program->info.find_param("lightwood");
  ASSERT_TRUE(light);
  EXPECT_EQ(light->type, Type::kColor);
  EXPECT_EQ(to_string(*light->default_value), "(0.69, 0.44, 0.25)");
}

TEST(StockShaders, NailIsDiscontinuous) {
  // The nail's shaft is an if on the radius: its body holds a branch.
  auto run = stock("nail.sl");
  ASSERT_TRUE(run->ok());
  bool has_if = false;
  for (const StmtPtr& s : run->program->shader().body->stmts) has_if |= s->kind == StmtKind::kIf;
  EXPECT_TRUE(has_if);
}

TEST(StockShaders, JobFilesJoinTheIncludeSet) {
  VirtualFiles job = {{"mine.h", "float twice(float x) { return 2 * x; }\n"},
                      {"relief.h", "this would not parse"}};
  VirtualFiles all = include_set(job);
  EXPECT_EQ(all.at("relief.h"), stock_library().at("relief.h"));
  auto run = testing::compile(
      "#include \"mine.h\"\n#include \"relief.h\"\n"
      "displacement d() { P += twice(relief_pulse(0, 1, 0.1, u)) * N; }",
      all);
  EXPECT_TRUE(run->ok()) << run->text();
}

}  // namespace
}  // namespace relief::lang
