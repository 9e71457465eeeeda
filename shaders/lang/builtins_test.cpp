// The built-in table: ids, names, signatures and the required coverage.
#include "shaders/lang/builtins.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

namespace relief::lang {
namespace {

TEST(Builtins, TableFollowsIdOrderAndNamesAreUnique) {
  auto all = all_builtins();
  ASSERT_EQ(all.size(), static_cast<std::size_t>(BuiltinId::kCount));
  std::set<std::string_view> names;
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(static_cast<std::size_t>(all[i].id), i);
    EXPECT_TRUE(names.insert(all[i].name).second) << all[i].name;
    EXPECT_FALSE(all[i].overloads.empty()) << all[i].name;
    EXPECT_EQ(&builtin(all[i].id), &all[i]);
    EXPECT_EQ(find_builtin(all[i].name), &all[i]);
  }
  EXPECT_EQ(find_builtin("nope"), nullptr);
}

TEST(Builtins, StableIds) {
  // Tapes and the lowering switch on these numbers: they must not move.
  EXPECT_EQ(static_cast<int>(BuiltinId::kSqrt), 0);
  EXPECT_EQ(static_cast<int>(BuiltinId::kSpline), 26);
  EXPECT_EQ(static_cast<int>(BuiltinId::kNoise), 52);
  EXPECT_EQ(static_cast<int>(BuiltinId::kPhong), 59);
}

TEST(Builtins, RequiredFunctionsExist) {
  for (const char* name : {"sqrt",
                           "inversesqrt",
                           "pow",
                           "exp",
                           "log",
                           "sin",
                           "cos",
                           "tan",
                           "asin",
                           "acos",
                           "atan",
                           "radians",
                           "degrees",
                           "abs",
                           "sign",
                           "min",
                           "max",
                           "floor",
                           "ceil",
                           "round",
                           "mod",
                           "step",
                           "smoothstep",
                           "clamp",
                           "mix",
                           "dot",
                           "cross",
                           "length",
                           "normalize",
                           "distance",
                           "faceforward",
                           "reflect",
                           "noise",
                           "snoise",
                           "pnoise",
                           "cellnoise",
                           "Du",
                           "Dv",
                           "Deriv",
                           "area",
                           "calculatenormal",
                           "transform",
                           "vtransform",
                           "ntransform",
                           "spline",
                           "filterstep",
                           "ambient",
                           "diffuse",
                           "specular",
                           "phong",
                           "xcomp",
                           "ycomp",
                           "zcomp",
                           "comp",
                           "setxcomp",
                           "setycomp",
                           "setzcomp",
                           "setcomp"}) {
    EXPECT_TRUE(find_builtin(name)) << name;
  }
}

std::vector<std::string> signatures(std::string_view name) {
  std::vector<std::string> out;
  for (const BuiltinOverload& o : find_builtin(name)->overloads) out.push_back(o.signature(name));
  return out;
}

TEST(Builtins, Signatures) {
  EXPECT_EQ(signatures("atan"),
            (std::vector<std::string>{"float atan(float)", "float atan(float, float)"}));
  EXPECT_EQ(signatures("log"),
            (std::vector<std::string>{"float log(float)", "float log(float, float)"}));
  EXPECT_EQ(signatures("faceforward")[0], "point faceforward(point, vector, [vector])");
  EXPECT_EQ(signatures("setxcomp")[1], "void setxcomp(output vector, float)");
  EXPECT_EQ(signatures("transform"),
            (std::vector<std::string>{"point transform(string space, point)",
                                      "vector transform(string space, vector)",
                                      "normal transform(string space, normal)",
                                      "point transform(string space, string space, point)",
                                      "vector transform(string space, string space, vector)",
                                      "normal transform(string space, string space, normal)"}));
  EXPECT_EQ(signatures("spline")[4], "color spline(float, color, color, color, color...)");
  EXPECT_EQ(signatures("spline")[5],
            "float spline(string basis, float, float, float, float, float...)");
  EXPECT_EQ(signatures("min").size(), 5u);
  EXPECT_EQ(signatures("noise").size(), 16u);
  EXPECT_EQ(signatures("ambient"), std::vector<std::string>{"color ambient()"});
}

TEST(Builtins, OptionalAndVariadicCounts) {
  const BuiltinOverload& ff = find_builtin("faceforward")->overloads[0];
  EXPECT_EQ(ff.min_args, 2u);
  EXPECT_EQ(ff.params.size(), 3u);
  EXPECT_FALSE(ff.variadic);
  const BuiltinOverload& sp = find_builtin("spline")->overloads[0];
  EXPECT_TRUE(sp.variadic);
  EXPECT_EQ(sp.min_args, 5u);  // the value and at least four knots
}

TEST(Builtins, Flags) {
  EXPECT_TRUE(find_builtin("step")->flags & kDiscontinuous);
  EXPECT_TRUE(find_builtin("cellnoise")->flags & kDiscontinuous);
  EXPECT_FALSE(find_builtin("smoothstep")->flags & kDiscontinuous);
  EXPECT_TRUE(find_builtin("calculatenormal")->flags & kDerivative);
  EXPECT_TRUE(find_builtin("diffuse")->flags & kSurfaceOnly);
  EXPECT_FALSE(find_builtin("setxcomp")->flags & kPure);
  EXPECT_TRUE(find_builtin("sin")->flags & kPure);
}

TEST(Builtins, SpaceNames) {
  std::set<std::string_view> spaces(coordinate_spaces().begin(), coordinate_spaces().end());
  EXPECT_EQ(spaces, (std::set<std::string_view>{"object", "shader", "world", "camera", "current"}));
  EXPECT_EQ(spline_bases().size(), 5u);
}

}  // namespace
}  // namespace relief::lang

namespace relief::lang {
namespace {

TEST(Builtins, EveryBuiltinIsDocumented) {
  std::ifstream in(std::string(RELIEF_SOURCE_DIR) + "/docs/shading-language.md");
  ASSERT_TRUE(in) << "docs/shading-language.md";
  std::stringstream text;
  text << in.rdbuf();
  for (const Builtin& b : all_builtins()) {
    EXPECT_NE(text.str().find("`" + std::string(b.name) + "`"), std::string::npos) << b.name;
  }
}

}  // namespace
}  // namespace relief::lang
