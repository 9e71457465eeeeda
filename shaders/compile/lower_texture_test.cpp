// texture() through the compiler: its forms and options, the errors it
// gives, and the soundness of a textured displacement's bounding tape in
// every range domain against dense point sampling.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief::shading {
namespace {

std::shared_ptr<const texture::TextureMap> noise_map(int w, int h, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uni(0.0f, 1.0f);
  texture::Image img{w, h, channels, {}};
  for (int i = 0; i < w * h * channels; ++i) img.texels.push_back(uni(rng));
  return texture::TextureMap::build(std::move(img), "noise");
}

CompileOptions with_textures(std::shared_ptr<const texture::TextureMap> map,
                             std::vector<std::string>* asked = nullptr) {
  CompileOptions co;
  co.textures = [map, asked](const std::string& name, texture::Slot& slot, std::string& error) {
    if (asked) asked->push_back(name);
    if (name == "missing.tif") {
      error = "cannot read it";
      return false;
    }
    slot.map = map;
    return true;
  };
  return co;
}

std::optional<CompiledShader> compile(const std::string& src, const CompileOptions& co,
                                      std::string* errors = nullptr) {
  lang::Diagnostics d;
  auto s = compile_shader("t.sl", src, lang::stock_library(), d, co);
  if (errors) *errors = d.to_string();
  return s;
}

double eval_at(const tape::Tape& t, const char* out, int comp, double u, double v) {
  tape::Evaluator<double> ev(t);
  geo::ShapeParams shape;
  auto sp = geo::evaluate(shape, u, v);
  geo::bind_globals(ev, sp, u, v, {0, 0, 5});
  ev.run();
  return ev.reg((*t.find_output(out))[comp]);
}

TEST(Texture, FormsCompileAndRead) {
  auto map = noise_map(8, 4, 3, 1);
  std::vector<std::string> asked;
  auto co = with_textures(map, &asked);
  co.params["mapname"] = ParamValue{{}, "tex/a.tif"};
  auto s = compile(R"(surface t(string mapname = "") {
      float g = float texture(mapname[1], s, t, "blur", 0, "swrap", "clamp");
      color c = texture(mapname);
      Ci = c + g; Oi = 1; })",
                   co);
  ASSERT_TRUE(s);
  ASSERT_EQ(asked.size(), 2u);  // once per call
  EXPECT_EQ(asked[0], "tex/a.tif");
  EXPECT_EQ(asked[1], "tex/a.tif");
  // Ci = texture(mapname) + channel 1 read with s, t (the globals).
  double u = 0.3, v = 0.7;
  texture::LookupOptions o, clamp;
  clamp.swrap = texture::Wrap::kClamp;
  for (int c = 0; c < 3; ++c) {
    double want = float(float(map->sample(c, u, v, o)) + float(map->sample(1, u, v, clamp)));
    EXPECT_FLOAT_EQ(eval_at(s->shade, "Ci", c, u, v), want) << c;
  }
}

TEST(Texture, EmptyNameReadsZeroAndNoResolverReadsZero) {
  auto s = compile("displacement t(string m = \"\") { P += texture(m) * N; }", CompileOptions{});
  ASSERT_TRUE(s);
  auto s2 = compile("displacement t() { P += texture(\"a.tif\", u, v) * N; }", CompileOptions{});
  ASSERT_TRUE(s2);
  EXPECT_EQ(eval_at(s2->bound, "P", 2, 0.5, 0.5), 0.0);
}

TEST(Texture, TextureinfoAnswersChannelsAndTypeOfABoundTexture) {
  // P.z = found * 10 + channels; the type sets a float too when it is "texture".
  const char* src = R"(displacement t(string m = "") {
      float channels = -1, found = textureinfo(m, "channels", channels);
      string kind = "none";
      float typed = textureinfo(m, "type", kind);
      float res = 7, resolution = textureinfo(m, "resolution", res);
      P += (found * 10 + channels + (kind == "texture" ? 100 : 0) + typed * 1000 +
            resolution * 10000 + res * 0.5) * N; })";
  auto co = with_textures(noise_map(4, 4, 3, 2));
  co.params["m"] = ParamValue{{}, "tex/a.tif"};
  auto s = compile(src, co);
  ASSERT_TRUE(s);
  EXPECT_EQ(eval_at(s->bound, "P", 2, 0.5, 0.5), 10 + 3 + 100 + 1000 + 0 + 3.5);
  // A missing file, no name, or no resolver (shader check): 0, the outputs kept.
  for (const char* name : {"missing.tif", ""}) {
    co.params["m"] = ParamValue{{}, name};
    auto m = compile(src, co);
    ASSERT_TRUE(m) << name;
    EXPECT_EQ(eval_at(m->bound, "P", 2, 0.5, 0.5), -1 + 3.5) << name;
  }
  auto none = compile(src, CompileOptions{});
  ASSERT_TRUE(none);
  EXPECT_EQ(eval_at(none->bound, "P", 2, 0.5, 0.5), -1 + 3.5);
}

TEST(Texture, Errors) {
  auto co = with_textures(noise_map(2, 2, 1, 2));
  std::string err;
  EXPECT_FALSE(compile("displacement t() { P += texture(\"missing.tif\") * N; }", co, &err));
  EXPECT_NE(err.find("t.sl:1:33: error: texture 'missing.tif': cannot read it"), std::string::npos)
      << err;
  EXPECT_FALSE(
      compile("displacement t() { P += texture(\"a\", s, t, \"bogus\", 1) * N; }", co, &err));
  EXPECT_NE(err.find("unknown texture option 'bogus'"), std::string::npos) << err;
  EXPECT_FALSE(compile("displacement t() { P += texture(\"a\", s, t, \"blur\") * N; }", co, &err));
  EXPECT_NE(err.find("no matching overload"), std::string::npos) << err;
  EXPECT_FALSE(
      compile("displacement t() { P += texture(\"a\", \"wrap\", \"twirl\") * N; }", co, &err));
  EXPECT_NE(err.find("unknown texture wrap mode 'twirl'"), std::string::npos) << err;
  EXPECT_FALSE(compile("displacement t() { P += texture(\"a\", \"blur\", u) * N; }", co, &err));
  EXPECT_NE(err.find("'blur' must be uniform"), std::string::npos) << err;
  EXPECT_FALSE(compile("displacement t() { P += texture(\"a\", \"blur\", \"x\") * N; }", co, &err));
  EXPECT_NE(err.find("cannot convert 'string' to 'float'"), std::string::npos) << err;
  EXPECT_FALSE(compile("displacement t() { P += texture(\"a\"[u]) * N; }", co, &err));
  EXPECT_NE(err.find("'channel' must be uniform"), std::string::npos) << err;
}

template <class T>
T parameter(double lo, double hi, int axis) {
  if constexpr (std::is_same_v<T, Interval>) {
    return Interval(lo, hi);
  } else if constexpr (std::is_same_v<T, ReducedAffine>) {
    return ReducedAffine::variable(lo, hi, axis);
  } else {
    return Affine::variable(lo, hi, axis == 0 ? kSymbolU : kSymbolV);
  }
}

template <class T>
void shader_soundness(unsigned seed) {
  auto map = noise_map(37, 23, 1, seed);
  auto co = with_textures(map);
  auto sh = compile(R"(displacement t(float Km = 0.2) {
      float h = texture("h.tif", s * 3 + 0.1 * t, t * 2 - u, "blur", 0.01);
      float g = texture("h.tif", s, t, "wrap", "black");
      P += Km * (h * h - g) * normalize(N); })",
                    co);
  ASSERT_TRUE(sh);
  geo::ShapeParams shape;
  tape::Evaluator<T> ev(sh->bound);
  tape::Evaluator<double> pt(sh->bound);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  long violations = 0, samples = 0;
  const char* e = std::getenv("RELIEF_LONG_TESTS");
  const int cells = (e && std::string(e) == "1") ? 20000 : 200;
  for (int i = 0; i < cells; ++i) {
    double w = std::pow(10.0, -5.0 * uni(rng));
    double u0 = uni(rng) * (1 - w), v0 = uni(rng) * (1 - w);
    T u = parameter<T>(u0, u0 + w, 0), v = parameter<T>(v0, v0 + w, 1);
    auto sp = geo::evaluate(shape, u, v);
    geo::bind_globals(ev, sp, u, v, {0, 0, 5});
    ev.run();
    Interval z = range_of(ev.reg((*sh->bound.find_output("P"))[2]));
    for (int a = 0; a < 7; ++a)
      for (int b = 0; b < 7; ++b) {
        double pu = u0 + w * a / 6, pv = v0 + w * b / 6;
        auto ps = geo::evaluate(shape, pu, pv);
        geo::bind_globals(pt, ps, pu, pv, {0, 0, 5});
        pt.run();
        double pz = pt.reg((*sh->bound.find_output("P"))[2]);
        ++samples;
        if (!z.contains(pz)) ++violations;
      }
  }
  EXPECT_EQ(violations, 0) << "of " << samples;
}

TEST(Texture, ShaderSoundnessInterval) { shader_soundness<Interval>(5); }
TEST(Texture, ShaderSoundnessReducedAffine) { shader_soundness<ReducedAffine>(6); }
TEST(Texture, ShaderSoundnessAffine) { shader_soundness<Affine>(7); }

}  // namespace
}  // namespace relief::shading
