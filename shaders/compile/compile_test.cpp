// The compiled stock shaders: soundness of their bounding tapes in every
// range domain against dense float sampling, derivatives, DCE, normals,
// specialization and budgets.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief::shading {
namespace {

CompiledShader compile_or_die(const std::string& name, const std::string& src,
                              const CompileOptions& co = {}) {
  lang::Diagnostics d;
  auto s = compile_shader(name, src, lang::stock_library(), d, co);
  EXPECT_TRUE(s.has_value()) << d.to_string();
  return s ? *s : CompiledShader{};
}

CompiledShader stock(const std::string& file) {
  const lang::VirtualFiles& lib = lang::stock_shaders();
  auto it = lib.find(file);
  EXPECT_NE(it, lib.end()) << file;
  return compile_or_die(file, it->second);
}

template <class T>
std::array<T, 3> displaced(tape::Evaluator<T>& ev, const tape::Tape& t, const geo::ShapeParams& sh,
                           double u0, double u1, double v0, double v1) {
  T u = parameter<T>(u0, u1, 0), v = parameter<T>(v0, v1, 1);
  auto sp = geo::evaluate(sh, u, v);
  geo::bind_globals(ev, sp, u, v, {0, 0, 0});
  ev.run();
  const auto& P = *t.find_output("P");
  return {ev.reg(P[0]), ev.reg(P[1]), ev.reg(P[2])};
}

struct StockCase {
  const char* file;
  geo::ShapeParams::Type shape;
};
const StockCase kStock[] = {{"wave.sl", geo::ShapeParams::Type::kPatch},
                            {"nail.sl", geo::ShapeParams::Type::kDisk},
                            {"ufo.sl", geo::ShapeParams::Type::kSphere},
                            {"dented.sl", geo::ShapeParams::Type::kSphere},
                            {"threads.sl", geo::ShapeParams::Type::kCylinder}};

template <class T>
long soundness(const StockCase& c, int cells, int grid, long& violations, std::string& first) {
  CompiledShader sh = stock(c.file);
  geo::ShapeParams shape;
  shape.type = c.shape;
  tape::Evaluator<T> ev(sh.bound);
  tape::Evaluator<double> pt(sh.bound);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  long samples = 0;
  for (int i = 0; i < cells; ++i) {
    double w = std::pow(10.0, -6.0 * uni(rng));  // widths from 1 down to 1e-6
    double u0 = uni(rng) * (1 - w), v0 = uni(rng) * (1 - w);
    auto box = displaced<T>(ev, sh.bound, shape, u0, u0 + w, v0, v0 + w);
    Interval r[3] = {range_of(box[0]), range_of(box[1]), range_of(box[2])};
    for (int a = 0; a < grid; ++a)
      for (int b = 0; b < grid; ++b) {
        double u = u0 + w * a / (grid - 1), v = v0 + w * b / (grid - 1);
        auto p = displaced<double>(pt, sh.bound, shape, u, u, v, v);
        for (int k = 0; k < 3; ++k) {
          ++samples;
          if (std::isnan(p[k]) && r[k].maybe_nan()) continue;
          if (!r[k].contains(p[k])) {
            if (!violations++) {
              char buf[256];
              std::snprintf(buf, sizeof buf,
                            "%s cell u[%.17g,+%g] v[%.17g] P[%d]=%.17g not in [%.17g,%.17g]",
                            c.file, u0, w, v0, k, p[k], r[k].lo, r[k].hi);
              first = buf;
            }
          }
        }
      }
  }
  return samples;
}

template <class T>
class StockSoundness : public ::testing::Test {};
using RangeDomains = ::testing::Types<Interval, ReducedAffine, Affine>;
TYPED_TEST_SUITE(StockSoundness, RangeDomains);

TYPED_TEST(StockSoundness, DenseSamplingLiesInsideTheBox) {
  for (const StockCase& c : kStock) {
    long violations = 0;
    std::string first;
    long n = soundness<TypeParam>(c, 24, 64, violations, first);
    EXPECT_EQ(violations, 0) << first;
    EXPECT_GT(n, 24 * 64 * 64 * 3 - 1);
  }
}

// Shaders beyond the stock library: varying branches, sawtooth mod, cell
// noise, splines, user functions with output parameters, loops with a
// data-dependent trip count, derivatives in P.
const char* kExtra[] = {
    R"(displacement bases(float Km = 0.1) {
         float a = spline("bspline", u, 0, 1, -0.5, 0.8, 0.2, 1);
         float b = spline("bezier", v, 0, 1, -1, 0.5, 0.9, 0, 1);
         color c = spline("hermite", u * v, color(0), color(1, 0, 2), color(1), color(-1, 0, 0));
         P += Km * (a + b + comp(c, 0) + comp(c, 2)) * N;
       })",
    R"(displacement rnd(float Km = 0.1) {
         color c = random();
         P += Km * (random() + 0.5 * comp(c, 1) - 0.25 * float random()) * N;
       })",
    R"(float ramp(float x, period) {
         float nedge = 0.3 / period;
         float integral(float t) { extern float nedge; return floor(t) + max(0, t - nedge); }
         return integral(x * 3) - integral(x);
       }
       displacement nest(float Km = 0.1) { float t = ramp(s, 2); P += Km * t * N; })",
    R"(displacement steps(float Km = 0.2) {
         float h = 0;
         if (u > 0.5) h = sin(10 * v); else h = mod(7 * u + v, 0.3);
         P += Km * h * normalize(N);
       })",
    R"(displacement cells(float Km = 0.1) {
         float c = cellnoise(point(8 * u, 8 * v, 0));
         P += Km * (c + smoothstep(0.2, 0.8, u) * noise(u * 5, v * 5)) * N;
       })",
    R"(void bump(output float h; float x) { h += 0.5 * x * x; }
       displacement splined(float Km = 0.3) {
         float h = spline(u, 0, 1, 0.2, 0.8, 0.1, 0.9);
         bump(h, v);
         P += Km * h * N + vector(0, 0, 0.1) * step(0.4, v);
       })",
    R"(displacement loopy(float Km = 0.1) {
         float x = 1 + u, n = 0;
         while (x > 0.05 && n < 20) { x *= 0.7; n += 1; }
         P += Km * (n + x) * N;
       })",
    R"(displacement derivs(float Km = 0.05) {
         float h = sin(20 * u) * v;
         P += Km * (h + 0.1 * Du(h)) * N;
       })",
    R"(displacement ridges(float Km = 0.1; float octaves = 4) {
         float sum = 0, f = 1, i;
         for (i = 0; i < octaves; i += 1) {
           float n = abs(snoise(point(u * f * 4, v * f * 4, 0.3)));
           if (n < 0.1) continue;
           sum += (1 - n) / f;
           f *= 2;
         }
         P += Km * sum * N;
       })",
};

template <class T>
void extra_soundness() {
  for (const char* src : kExtra) {
    CompiledShader sh = compile_or_die("extra.sl", src);
    geo::ShapeParams shape;
    tape::Evaluator<T> ev(sh.bound);
    tape::Evaluator<double> pt(sh.bound);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    long bad = 0;
    std::string first;
    for (int i = 0; i < 40; ++i) {
      double w = std::pow(10.0, -5.0 * uni(rng));
      double u0 = uni(rng) * (1 - w), v0 = uni(rng) * (1 - w);
      auto box = displaced<T>(ev, sh.bound, shape, u0, u0 + w, v0, v0 + w);
      for (int a = 0; a < 24; ++a)
        for (int b = 0; b < 24; ++b) {
          double u = u0 + w * a / 23, v = v0 + w * b / 23;
          auto p = displaced<double>(pt, sh.bound, shape, u, u, v, v);
          for (int k = 0; k < 3; ++k) {
            Interval r = range_of(box[k]);
            if (!r.contains(p[k]) && !(std::isnan(p[k]) && r.maybe_nan())) {
              if (!bad++) first = std::string(src).substr(0, 40) + " at u=" + std::to_string(u);
            }
          }
        }
    }
    EXPECT_EQ(bad, 0) << first;
  }
}

TYPED_TEST(StockSoundness, ShadersBeyondTheLibrary) { extra_soundness<TypeParam>(); }

TEST(Compile, RandomIsAFunctionOfTheSurfacePoint) {
  CompiledShader sh = compile_or_die("rnd.sl",
                                     "displacement d() { float a = random(); color c = random();\n"
                                     "  P += point(a, comp(c, 0), comp(c, 2)); }");
  tape::Evaluator<double> ev(sh.full);
  geo::ShapeParams patch;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  double sum = 0;
  int differ = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    double u = uni(rng), v = uni(rng);
    auto p = displaced(ev, sh.full, patch, u, u, v, v);
    auto again = displaced(ev, sh.full, patch, u, u, v, v);
    double a = p[0] - u, c0 = p[1] - v, c2 = p[2];
    EXPECT_EQ(a, again[0] - u);  // the same point gives the same value
    EXPECT_GE(a, 0.0);
    EXPECT_LE(a, 1.0);
    differ += a != c0 && c0 != c2;  // call sites and channels are independent
    sum += a;
  }
  EXPECT_GT(differ, n * 99 / 100);
  EXPECT_NEAR(sum / n, 0.5, 0.05);
}

TEST(Compile, SplineBasesMatchTheirMatrices) {
  // One segment each, against the RISpec basis matrices written out.
  CompiledShader sh = compile_or_die(
      "bases.sl",
      "displacement d() { P = point(spline(\"bspline\", u, 1, 5, -2, 3),\n"
      "  spline(\"bezier\", u, 1, 5, -2, 3), spline(\"hermite\", u, 1, 5, -2, 3)); }");
  tape::Evaluator<double> ev(sh.full);
  geo::ShapeParams patch;
  for (double x : {0.0, 0.1, 0.37, 0.5, 0.9, 1.0}) {
    auto p = displaced(ev, sh.full, patch, x, x, 0.5, 0.5);
    double b0 = (1 - x) * (1 - x) * (1 - x) / 6, b1 = (3 * x * x * x - 6 * x * x + 4) / 6;
    double b2 = (-3 * x * x * x + 3 * x * x + 3 * x + 1) / 6, b3 = x * x * x / 6;
    EXPECT_NEAR(p[0], b0 * 1 + b1 * 5 + b2 * -2 + b3 * 3, 1e-12) << x;
    double y = 1 - x;
    EXPECT_NEAR(p[1], y * y * y * 1 + 3 * y * y * x * 5 + 3 * y * x * x * -2 + x * x * x * 3,
                1e-12);
    // Hermite: points 1 and -2, tangents 5 and 3.
    double h00 = 2 * x * x * x - 3 * x * x + 1, h10 = x * x * x - 2 * x * x + x;
    double h01 = -2 * x * x * x + 3 * x * x, h11 = x * x * x - x * x;
    EXPECT_NEAR(p[2], h00 * 1 + h10 * 5 + h01 * -2 + h11 * 3, 1e-12);
  }
  lang::Diagnostics d;
  EXPECT_FALSE(compile_shader("b.sl",
                              "displacement d() { P += spline(\"bezier\", u, 0, 1, 2, 3, 4) * N; }",
                              lang::stock_library(), d));
  EXPECT_NE(d.to_string().find("a bezier spline needs 4 + 3n knots, not 5"), std::string::npos)
      << d.to_string();
}

TEST(Compile, ALocalMayShadowAGlobal) {
  // The local `t` hides the global t in its block only; the outer read sees
  // the global again.
  CompiledShader sh = compile_or_die(
      "shadow.sl",
      "displacement d() {\n  float k = t;\n  {\n    float t = 0.5;\n    k += t;\n  }\n"
      "  P += (k + t) * N;\n}");
  tape::Evaluator<double> ev(sh.full);
  geo::ShapeParams patch;
  auto P = displaced(ev, sh.full, patch, 0.3, 0.3, 0.2, 0.2);
  EXPECT_DOUBLE_EQ(P[2], 0.2 + 0.5 + 0.2);
}

TEST(Compile, NestedFunctionsReadTheirParentsVariables) {
  CompiledShader sh = compile_or_die(
      "nested.sl",
      "float b(float x, period) {\n  float nedge = 0.5 / period;\n"
      "  float integral(float t) {\n    extern float nedge;\n    return t - nedge;\n  }\n"
      "  return integral(x) * 2;\n}\n"
      "displacement d() { P += b(s, 4) * N; }\n");
  tape::Evaluator<double> ev(sh.full);
  geo::ShapeParams patch;
  auto P = displaced(ev, sh.full, patch, 0.75, 0.75, 0.2, 0.2);
  EXPECT_DOUBLE_EQ(P[2], (0.75 - 0.125) * 2);
}

TEST(Compile, BoundingTapeIsShorterAndGivesTheSameP) {
  CompiledShader sh = stock("wave.sl");
  EXPECT_LT(sh.bound.length(), sh.full.length());
  EXPECT_LT(sh.bound.length(), sh.hit.length());
  geo::ShapeParams shape;
  tape::Evaluator<double> a(sh.full), b(sh.bound);
  for (double u : {0.1, 0.37, 0.9})
    for (double v : {0.2, 0.55}) {
      auto pa = displaced<double>(a, sh.full, shape, u, u, v, v);
      auto pb = displaced<double>(b, sh.bound, shape, u, u, v, v);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(pa[k], pb[k]);
    }
}

TEST(Compile, UnitNormalDropsTheNormalizationOfTheUnchangedN) {
  const std::string src = "displacement d(float Km = 0.1) { P += Km * normalize(N); }";
  CompileOptions unit;
  unit.unit_normal = true;
  CompiledShader plain = compile_or_die("d.sl", src), lean = compile_or_die("d.sl", src, unit);
  // |N|^2 (3 squares, 2 sums), its inverse square root and 3 products.
  EXPECT_EQ(lean.bound.length() + 9, plain.bound.length());
  geo::ShapeParams sphere;
  sphere.type = geo::ShapeParams::Type::kSphere;
  tape::Evaluator<double> a(plain.bound), b(lean.bound);
  for (double u : {0.1, 0.6})
    for (double v : {0.3, 0.8}) {
      auto pa = displaced<double>(a, plain.bound, sphere, u, u, v, v);
      auto pb = displaced<double>(b, lean.bound, sphere, u, u, v, v);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(pa[k], pb[k], 1e-15);
    }
  // A changed N, or any other vector, is still normalized.
  for (const char* other : {"displacement d() { N = N * 2; P += normalize(N); }",
                            "displacement d() { P += normalize(N * 2); }",
                            "displacement d() { P += normalize(dPdu); }"}) {
    CompiledShader p = compile_or_die("d.sl", other), l = compile_or_die("d.sl", other, unit);
    EXPECT_EQ(p.bound.length(), l.bound.length()) << other;
  }
  // Only displacement shaders get a unit N from the shape.
  const std::string surface = "surface s() { Ci = xcomp(normalize(N)); }";
  EXPECT_EQ(compile_or_die("s.sl", surface).shade.length(),
            compile_or_die("s.sl", surface, unit).shade.length());
}

TEST(Compile, DualDerivativesMatchCentralDifferences) {
  for (const StockCase& c : kStock) {
    CompiledShader sh = stock(c.file);
    geo::ShapeParams shape;
    shape.type = c.shape;
    tape::Evaluator<Dual> d(sh.bound);
    tape::Evaluator<double> p(sh.bound);
    for (double u : {0.23, 0.61})
      for (double v : {0.31, 0.77}) {
        auto pd = displaced<Dual>(d, sh.bound, shape, u, u, v, v);
        const double h = 1e-6;
        auto pu1 = displaced<double>(p, sh.bound, shape, u + h, u + h, v, v);
        auto pu0 = displaced<double>(p, sh.bound, shape, u - h, u - h, v, v);
        auto pv1 = displaced<double>(p, sh.bound, shape, u, u, v + h, v + h);
        auto pv0 = displaced<double>(p, sh.bound, shape, u, u, v - h, v - h);
        for (int k = 0; k < 3; ++k) {
          double du = (pu1[k] - pu0[k]) / (2 * h), dv = (pv1[k] - pv0[k]) / (2 * h);
          EXPECT_NEAR(pd[k].du, du, 1e-4 * (1 + std::fabs(du))) << c.file << " P" << k;
          EXPECT_NEAR(pd[k].dv, dv, 1e-4 * (1 + std::fabs(dv))) << c.file << " P" << k;
        }
      }
  }
}

TEST(Compile, CalculatenormalOfUndisplacedShapesIsTheAnalyticNormal) {
  CompiledShader sh = compile_or_die("flat.sl", "displacement flat() { N = calculatenormal(P); }");
  for (auto type : {geo::ShapeParams::Type::kPatch, geo::ShapeParams::Type::kSphere,
                    geo::ShapeParams::Type::kDisk}) {
    geo::ShapeParams shape;
    shape.type = type;
    tape::Evaluator<Dual> ev(sh.hit);
    for (double u : {0.1, 0.4, 0.8})
      for (double v : {0.2, 0.5, 0.7}) {
        Dual du = Dual::variable(u, 0), dv = Dual::variable(v, 1);
        auto sp = geo::evaluate(shape, du, dv);
        geo::bind_globals(ev, sp, du, dv, {0, 0, 0});
        ev.run();
        const auto& N = *sh.hit.find_output("N");
        double n[3] = {ev.reg(N[0]).v, ev.reg(N[1]).v, ev.reg(N[2]).v};
        double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double want[3] = {sp.N.x.v, sp.N.y.v, sp.N.z.v};
        double wl = std::sqrt(want[0] * want[0] + want[1] * want[1] + want[2] * want[2]);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(n[k] / len, want[k] / wl, 1e-12) << int(type);
      }
  }
}

TEST(Compile, ParametersAreFoldedIntoTheTape) {
  CompileOptions co;
  co.params["Km"] = ParamValue{{0.0}, {}};
  CompiledShader flat = stock("wave.sl");
  lang::Diagnostics d;
  auto zero =
      compile_shader("wave.sl", lang::stock_shaders().at("wave.sl"), lang::stock_library(), d, co);
  ASSERT_TRUE(zero);
  // Km = 0: the displacement folds away, P is the input.
  EXPECT_LT(zero->bound.length(), flat.bound.length());
  geo::ShapeParams shape;
  tape::Evaluator<double> ev(zero->bound);
  auto p = displaced<double>(ev, zero->bound, shape, 0.3, 0.3, 0.6, 0.6);
  EXPECT_DOUBLE_EQ(p[2], 0.0);
}

TEST(Compile, AttributeReadsTheObjectsUserAttributes) {
  const char* src = R"(displacement a() {
      float layer = -1, found = attribute("user:layer", layer);
      color tint = 0; float ft = attribute("user:tint", tint);
      string tag = "x"; float fs = attribute("user:tag", tag);
      float wrong = 5, fw = attribute("user:tag", wrong);   /* a string into a float */
      float none = 9, fn = attribute("user:nothing", none);
      P += (found + layer * 10 + ft * 100 + comp(tint, 1) * 1000 + fs * 10000 +
            (tag == "rock" ? 100000 : 0) + fw + wrong + fn + none) * N; })";
  CompileOptions co;
  co.attributes["user:layer"] = ParamValue{{2.0}, {}};
  co.attributes["user:tint"] = ParamValue{{1.0, 0.5, 0.0}, {}};
  co.attributes["user:tag"] = ParamValue{{}, "rock"};
  lang::Diagnostics d;
  auto sh = compile_shader("a.sl", src, lang::stock_library(), d, co);
  ASSERT_TRUE(sh) << d.to_string();
  geo::ShapeParams shape;
  tape::Evaluator<double> ev(sh->bound);
  auto p = displaced<double>(ev, sh->bound, shape, 0.5, 0.5, 0.5, 0.5);
  EXPECT_DOUBLE_EQ(p[2], 1 + 20 + 100 + 500 + 10000 + 100000 + 0 + 5 + 0 + 9);
  // Without attributes every call answers 0 and leaves its output alone.
  auto bare = compile_shader("a.sl", src, lang::stock_library(), d, CompileOptions{});
  ASSERT_TRUE(bare);
  tape::Evaluator<double> eb(bare->bound);
  auto q = displaced<double>(eb, bare->bound, shape, 0.5, 0.5, 0.5, 0.5);
  EXPECT_DOUBLE_EQ(q[2], -10 + 5 + 9);
}

TEST(Compile, ALoopOverStringsRunsAtCompileTime) {
  // MOSAICdisplace.sl's form: a counter indexes a string array, and the body
  // runs for the names that are set; break and continue still count.
  const char* src = R"(displacement m(string names[4] = {"a", "", "c", "d"}) {
      uniform float i; string name = ""; float sum = 0;
      for (i = 0; i < 4; i += 1) {
        name = names[i];
        if (name == "") continue;
        if (name == "d") break;
        sum += (name == "a" ? 1 : 10) * (i + 1);
      }
      P += sum * N; })";
  CompiledShader sh = compile_or_die("m.sl", src);
  geo::ShapeParams shape;
  tape::Evaluator<double> ev(sh.bound);
  auto p = displaced<double>(ev, sh.bound, shape, 0.5, 0.5, 0.5, 0.5);
  EXPECT_DOUBLE_EQ(p[2], 1 * 1 + 10 * 3);
  // One that runs at compile time must stay decidable: a break on a varying
  // condition makes the next test unknown.
  lang::Diagnostics d;
  auto bad = compile_shader("b.sl", R"(displacement b(string names[3] = {"a", "b", "c"}) {
      float i; string name = "";
      for (i = 0; i < 3; i += 1) { name = names[i]; if (u > 0.5) break; }
      P += i * N; })",
                            lang::stock_library(), d);
  EXPECT_FALSE(bad);
  EXPECT_NE(d.to_string().find("b.sl:3:7: error: this loop gives a string a value, so it runs at "
                               "compile time, but whether it goes on is not known then"),
            std::string::npos)
      << d.to_string();
  // A string set through an output argument counts too.
  CompileOptions co;
  co.attributes["user:tag"] = ParamValue{{}, "rock"};
  lang::Diagnostics da;
  auto out = compile_shader("o.sl", R"(displacement o() {
      float i, n = 0; string tag = "";
      for (i = 0; i < 3; i += 1) { n += attribute("user:tag", tag) * (tag == "rock" ? 1 : 0); }
      P += n * N; })",
                            lang::stock_library(), da, co);
  ASSERT_TRUE(out) << da.to_string();
  tape::Evaluator<double> eo(out->bound);
  EXPECT_DOUBLE_EQ(displaced<double>(eo, out->bound, shape, 0.5, 0.5, 0.5, 0.5)[2], 3.0);
  // A loop whose first test is varying stays a tape loop, as before: it may
  // read strings that do not change (a constant index, a local string).
  CompiledShader kept = compile_or_die("k.sl", R"(displacement k(string names[2] = {"a", "b"}) {
      float i = 0, acc = 0;
      while (i < u * 4) { string sp = "shader"; acc += names[0] == "a" ? 1 : 0; i += 1; }
      P += acc * N; })");
  tape::Evaluator<double> ek(kept.bound);
  auto q = displaced<double>(ek, kept.bound, shape, 0.6, 0.6, 0.5, 0.5);
  EXPECT_DOUBLE_EQ(q[2], 3.0);  // i = 0, 1, 2 < 2.4
}

TEST(Compile, RunawayLoopIsABudgetErrorNamingTheShader) {
  CompiledShader sh = compile_or_die(
      "spin.sl", "displacement spin() { float x = 1; while (x > 0) { x = x + 1; } P += x * N; }");
  tape::EvalOptions eo;
  eo.instruction_budget = 100000;
  eo.shader_name = "spin";
  tape::Evaluator<double> ev(sh.bound, eo);
  geo::ShapeParams shape;
  EXPECT_THROW(displaced<double>(ev, sh.bound, shape, 0.5, 0.5, 0.5, 0.5), tape::EvalError);
  // Under ranges an undecidable loop is merged and capped instead: no hang.
  CompiledShader sh2 = compile_or_die(
      "halve.sl",
      "displacement halve() { float x = u; while (x > 0.01) { x = x * 0.5; } P += x * N; }");
  tape::Evaluator<ReducedAffine> ri(sh2.bound);
  auto box = displaced<ReducedAffine>(ri, sh2.bound, shape, 0.2, 0.9, 0.1, 0.2);
  Interval z = range_of(box[2]);
  EXPECT_TRUE(z.discontinuous());
  // Every exit value 0.2/2^k .. 0.9/2^k at or below 0.01 is held, and the
  // last undecided states are merged whole: [0.2/128, 0.9/32].
  EXPECT_LE(z.lo, 0.2 / 128);
  EXPECT_GE(z.hi, 0.01);
  EXPECT_LE(z.hi, 0.9 / 32 + 1e-9);
}

TEST(Compile, BreakContinueAndReturnLowerToFlags) {
  const char* src = R"(
float first_above(float x, limit) {
  float i;
  for (i = 0; i < 100; i += 1) {
    if (i * x > limit) return i;
  }
  return -1;
}
displacement flow(float lim = 3) {
  float acc = 0, k;
  for (k = 0; k < 10; k += 1) {
    if (k == 2) continue;
    if (k > 5) break;
    acc += k;
  }
  P += (acc + first_above(u + 1, lim)) * N;
}
)";
  CompiledShader sh = compile_or_die("flow.sl", src);
  tape::Evaluator<double> ev(sh.bound);
  geo::ShapeParams shape;
  for (double u : {0.1, 0.5}) {
    auto p = displaced<double>(ev, sh.bound, shape, u, u, 0.5, 0.5);
    double s = 0 + 1 + 3 + 4 + 5;
    double fa = -1;
    for (int i = 0; i < 100; ++i)
      if (i * (u + 1) > 3) {
        fa = i;
        break;
      }
    EXPECT_DOUBLE_EQ(p[2], s + fa) << u;
  }
}

TEST(Compile, MatteShadesWithAmbientAndDiffuse) {
  CompileOptions co;
  co.lights = 1;
  lang::Diagnostics d;
  auto sh = compile_shader("matte.sl", lang::stock_shaders().at("matte.sl"), lang::stock_library(),
                           d, co);
  ASSERT_TRUE(sh) << d.to_string();
  tape::Evaluator<double> ev(sh->shade);
  auto set3 = [&](const char* n, double x, double y, double z) {
    ev.set_input(component_name(n, 0), x);
    ev.set_input(component_name(n, 1), y);
    ev.set_input(component_name(n, 2), z);
  };
  set3("N", 0, 0, 2);   // not normalized: the shader normalizes
  set3("I", 0, 0, -1);  // looking down at the surface
  set3("Cs", 0.5, 0.25, 1);
  set3("Os", 1, 1, 1);
  set3("ambient", 0.1, 0.1, 0.1);
  set3("L0", 0, 3, 3);  // 45 degrees above
  set3("Cl0", 2, 2, 2);
  ev.run();
  const auto& ci = *sh->shade.find_output("Ci");
  double cs[3] = {0.5, 0.25, 1};
  double diffuse = 2 * std::sqrt(0.5);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(ev.reg(ci[c]), cs[c] * (0.1 + diffuse), 1e-12);
  // A light below the surface adds nothing.
  set3("L0", 0, 0, -1);
  ev.run();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(ev.reg(ci[c]), cs[c] * 0.1, 1e-12);
}

TEST(Compile, IlluminanceLoopsOverTheLights) {
  const char* src = R"(surface lit() {
    normal Nf = normalize(N);
    Ci = 0;
    illuminance(P, Nf, PI / 2) { Ci += Cl * (normalize(L) . Nf); }
  })";
  CompileOptions co;
  co.lights = 2;
  lang::Diagnostics d;
  auto sh = compile_shader("lit.sl", src, lang::stock_library(), d, co);
  ASSERT_TRUE(sh) << d.to_string();
  tape::Evaluator<double> ev(sh->shade);
  for (int c = 0; c < 3; ++c) {
    ev.set_input(component_name("N", c), c == 2 ? 1.0 : 0.0);
    ev.set_input(component_name("L0", c), c == 2 ? 5.0 : 0.0);   // straight above: 1
    ev.set_input(component_name("L1", c), c == 2 ? -1.0 : 0.0);  // below: outside the cone
    ev.set_input(component_name("Cl0", c), 0.5);
    ev.set_input(component_name("Cl1", c), 7.0);
  }
  ev.run();
  EXPECT_NEAR(ev.reg((*sh->shade.find_output("Ci"))[0]), 0.5, 1e-12);
}

TEST(Compile, NamedSpacesUseTheirMatrices) {
  CompileOptions co;
  Matrix4 m = identity4();
  m[3] = 10;  // world -> object: translate x by +10
  co.to_space["object"] = m;
  const char* src = R"(displacement sp() {
    point q = transform("object", P);
    P += (xcomp(q) - xcomp(P)) * N + vtransform("object", vector(1, 0, 0));
  })";
  lang::Diagnostics d;
  auto sh = compile_shader("sp.sl", src, lang::stock_library(), d, co);
  ASSERT_TRUE(sh) << d.to_string();
  tape::Evaluator<double> ev(sh->bound);
  geo::ShapeParams shape;
  auto p = displaced<double>(ev, sh->bound, shape, 0.25, 0.25, 0.5, 0.5);
  EXPECT_DOUBLE_EQ(p[0], 1.25);  // vectors ignore the translation
  EXPECT_DOUBLE_EQ(p[2], 10.0);  // points do not
}

TEST(Compile, SplinesPassThroughTheirKnots) {
  const char* src = R"(displacement spl() {
    P += spline(u, 9, 1, 2, 4, 9) * N + spline("linear", v, 0, 10, 30, 60) * vector(1, 0, 0);
  })";
  lang::Diagnostics d;
  auto sh = compile_shader("spl.sl", src, lang::stock_library(), d, {});
  ASSERT_TRUE(sh) << d.to_string();
  tape::Evaluator<double> ev(sh->bound);
  geo::ShapeParams shape;
  // Catmull-Rom with 5 knots has 2 segments through knots 1, 2, 4.
  EXPECT_NEAR(displaced<double>(ev, sh->bound, shape, 0.0, 0.0, 0.0, 0.0)[2], 1.0, 1e-12);
  EXPECT_NEAR(displaced<double>(ev, sh->bound, shape, 0.5, 0.5, 0.0, 0.0)[2], 2.0, 1e-12);
  EXPECT_NEAR(displaced<double>(ev, sh->bound, shape, 1.0, 1.0, 0.0, 0.0)[2], 4.0, 1e-12);
  // Linear through 0, 10, 30, 60: v = 0.5 is halfway along the second segment.
  EXPECT_NEAR(displaced<double>(ev, sh->bound, shape, 0.0, 0.0, 0.5, 0.5)[0], 20.0, 1e-12);
}

TEST(Compile, LightShadersCompile) {
  const char* src = R"(light pointlight(float intensity = 1; color lightcolor = 1;
                                         point from = point "shader" (0, 0, 0)) {
    illuminate(from) { Cl = intensity * lightcolor / (L . L); }
  })";
  lang::Diagnostics d;
  auto sh = compile_shader("pl.sl", src, lang::stock_library(), d, {});
  ASSERT_TRUE(sh) << d.to_string();
  tape::Evaluator<double> ev(sh->full);
  for (int c = 0; c < 3; ++c) ev.set_input(component_name("Ps", c), c == 2 ? 2.0 : 0.0);
  ev.run();
  const auto* cl = sh->full.find_output("Cl");
  ASSERT_TRUE(cl);
  EXPECT_NEAR(ev.reg((*cl)[0]), 0.25, 1e-12);  // 1 / |(0,0,2)|^2
}

}  // namespace
}  // namespace relief::shading
