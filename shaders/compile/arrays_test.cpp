// Arrays in compiled shaders: element values in double (locals, parameters,
// functions by reference, varying indices read and written), spline over an
// array, parameters from defaults or the caller, indices out of bounds (a
// compile error when constant, a stop of the point evaluation otherwise),
// Dual derivatives through a selected element, and soundness of varying
// indices in every range domain against dense sampling (RELIEF_LONG_TESTS=1
// runs 100x more cells), with bounds that are the hull of the candidates;
// and the same sampling for the newer built-ins (rotate, random() and the
// spline bases), with rotate's values.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <set>
#include <string>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief::shading {
namespace {

int long_factor() {
  const char* e = std::getenv("RELIEF_LONG_TESTS");
  return e && std::string(e) == "1" ? 100 : 1;
}

std::optional<CompiledShader> try_compile(const std::string& src, const CompileOptions& co,
                                          std::string& errors) {
  lang::Diagnostics d;
  auto s = compile_shader("arr.sl", src, lang::stock_library(), d, co);
  errors = d.to_string();
  return s;
}

CompiledShader compile_or_die(const std::string& src, const CompileOptions& co = {}) {
  std::string errors;
  auto s = try_compile(src, co, errors);
  EXPECT_TRUE(s.has_value()) << errors;
  return s ? *s : CompiledShader{};
}

/// P of `t` over the cell [u0, u1] x [v0, v1] of the unit patch.
template <class T>
std::array<T, 3> displaced(tape::Evaluator<T>& ev, const tape::Tape& t, double u0, double u1,
                           double v0, double v1) {
  geo::ShapeParams sh;
  T u = parameter<T>(u0, u1, 0), v = parameter<T>(v0, v1, 1);
  auto sp = geo::evaluate(sh, u, v);
  geo::bind_globals(ev, sp, u, v, {0, 0, 0});
  ev.run();
  const auto& P = *t.find_output("P");
  return {ev.reg(P[0]), ev.reg(P[1]), ev.reg(P[2])};
}

std::array<double, 3> at(const CompiledShader& sh, double u, double v) {
  tape::Evaluator<double> ev(sh.full);
  return displaced<double>(ev, sh.full, u, u, v, v);
}

TEST(Arrays, ElementsHoldTheirValues) {
  CompiledShader sh = compile_or_die(R"(
float total(float w[]) { float s = 0, i; for (i = 0; i < arraylength(w); i += 1) s += w[i]; return s; }
void fill(output float a[]; float v) { float i; for (i = 0; i < arraylength(a); i += 1) a[i] = v * (i + 1); }
void bump(output float x) { x += 10; }
displacement d(float w[4] = {1, 2, 3, 4}) {
  float a[3] = {1, 2, 3}, b[3];
  fill(b, 2);
  float j = floor(u * 3);
  a[j] += w[3];
  a[0]++;
  bump(b[floor(v * 3)]);
  float c[3];
  c = a;
  c[1] = -1;
  P += point(total(a), total(b), a[j] * 100 + b[2] + 1000 * c[1] + 10000 * c[2]);
}
)");
  for (double u : {0.0, 0.2, 0.34, 0.5, 0.7, 0.99})
    for (double v : {0.05, 0.4, 0.8}) {
      double a[3] = {1, 2, 3}, b[3] = {2, 4, 6};
      int j = static_cast<int>(std::floor(u * 3));
      a[j] += 4;
      a[0] += 1;
      b[static_cast<int>(std::floor(v * 3))] += 10;
      auto p = at(sh, u, v);
      EXPECT_DOUBLE_EQ(p[0], u + a[0] + a[1] + a[2]) << u << " " << v;
      EXPECT_DOUBLE_EQ(p[1], v + b[0] + b[1] + b[2]) << u << " " << v;
      EXPECT_DOUBLE_EQ(p[2], a[j] * 100 + b[2] - 1000 + 10000 * a[2]) << u << " " << v;
    }
}

TEST(Arrays, PointArraysAndStringArrays) {
  CompiledShader sh = compile_or_die(R"(
displacement d(string names[2] = {"x", "y"}) {
  point q[3] = {(1, 0, 0), 2, (0, 0, 3)};
  setcomp(q[1], 0, 7);
  float k = names[1] == "y" ? 1 : 0;
  P += q[u * 3] * k;
}
)");
  EXPECT_EQ(at(sh, 0.1, 0.5), (std::array<double, 3>{1.1, 0.5, 0}));
  EXPECT_EQ(at(sh, 0.5, 0.5), (std::array<double, 3>{7.5, 2.5, 2}));
  EXPECT_EQ(at(sh, 0.9, 0.5), (std::array<double, 3>{0.9, 0.5, 3}));
  std::string errors;
  EXPECT_FALSE(
      try_compile("displacement d() { string s[2] = {\"a\", \"b\"};\n"
                  "  P += s[u] == \"a\" ? 1 : 0; }",
                  {}, errors));
  EXPECT_NE(errors.find("arr.sl:2:10: error: an element of the string array 's' needs an index "
                        "known at compile time"),
            std::string::npos)
      << errors;
}

TEST(Arrays, SplineOfAnArrayIsTheSplineOfItsElements) {
  CompiledShader a = compile_or_die(R"(
displacement d(float w[5] = {0, 1, 0.2, 0.8, 0.1}) {
  point k[4] = {(0, 0, 0), (1, 0, 1), (0, 1, 0), (1, 1, 1)};
  P += point(spline(u, w), spline("linear", v, w), 0) + spline("bezier", u * v, k);
})");
  CompiledShader b = compile_or_die(R"(
displacement d() {
  P += point(spline(u, 0, 1, 0.2, 0.8, 0.1), spline("linear", v, 0, 1, 0.2, 0.8, 0.1), 0) +
       spline("bezier", u * v, point(0, 0, 0), point(1, 0, 1), point(0, 1, 0), point(1, 1, 1));
})");
  for (double u : {0.0, 0.13, 0.5, 0.77, 1.0})
    for (double v : {0.0, 0.3, 0.9}) EXPECT_EQ(at(a, u, v), at(b, u, v)) << u << " " << v;
}

TEST(Arrays, ParametersComeFromDefaultsOrTheCaller) {
  const std::string src =
      "displacement d(float w[3] = {1, 2, 3}; vector q[2] = {(0, 0, 1), 0}) {\n"
      "  P += point(w[0] + w[1] + w[2], 0, 0) + q[v * 2];\n"
      "}";
  EXPECT_EQ(at(compile_or_die(src), 0, 0.2), (std::array<double, 3>{6, 0.2, 1}));
  CompileOptions co;
  co.params["w"] = ParamValue{{10, 20, 30}, {}};
  co.params["q"] = ParamValue{{0, 0, 5, 0, 7, 0}, {}};
  EXPECT_EQ(at(compile_or_die(src, co), 0, 0.2), (std::array<double, 3>{60, 0.2, 5}));
  EXPECT_EQ(at(compile_or_die(src, co), 0, 0.7), (std::array<double, 3>{60, 7.7, 0}));
  co.params["w"] = ParamValue{{10, 20}, {}};
  std::string errors;
  EXPECT_FALSE(try_compile(src, co, errors));
  EXPECT_NE(errors.find("arr.sl:1:22: error: parameter 'w' is a float[3]: give 3 numbers, not 2"),
            std::string::npos)
      << errors;
  co.params["w"] = ParamValue{{1, 2, 3}, {}};
  co.params["q"] = ParamValue{{1, 2, 3}, {}};
  EXPECT_FALSE(try_compile(src, co, errors));
  EXPECT_NE(errors.find("parameter 'q' is a vector[2]: give 6 numbers (2 triples), not 3"),
            std::string::npos)
      << errors;
}

TEST(Arrays, AConstantIndexOutOfBoundsIsACompileErrorAtTheIndex) {
  // The index is a parameter: constant once the instance's value is folded.
  const std::string src =
      "displacement d(float k = 1) {\n"
      "  float a[3] = {1, 2, 3};\n"
      "  P += a[k + 1] * N;\n"
      "}";
  CompileOptions co;
  EXPECT_EQ(at(compile_or_die(src, co), 0, 0)[2], 3);
  co.params["k"] = ParamValue{{2}, {}};
  std::string errors;
  EXPECT_FALSE(try_compile(src, co, errors));
  EXPECT_EQ(errors,
            "arr.sl:3:10: error: array index 3 is out of bounds for 'a' (3 elements, 0 to 2)\n"
            "  P += a[k + 1] * N;\n"
            "         ^\n");
}

template <class T>
tape::EvalStatus status_at(const CompiledShader& sh, double u) {
  tape::EvalOptions eo;
  eo.shader_name = "d";
  tape::Evaluator<T> ev(sh.bound, eo);
  T uu = parameter<T>(u, u, 0), vv = parameter<T>(0.5, 0.5, 1);
  auto sp = geo::evaluate(geo::ShapeParams{}, uu, vv);
  geo::bind_globals(ev, sp, uu, vv, {0, 0, 0});
  return ev.try_run();
}

TEST(Arrays, AnIndexOutOfBoundsAtRunTimeStopsAPointEvaluation) {
  CompiledShader sh = compile_or_die(
      "displacement d() {\n"
      "  float a[3] = {1, 2, 3};\n"
      "  P += a[u * 5 - 1] * N;\n"
      "}");
  EXPECT_EQ(status_at<double>(sh, 0.5), tape::EvalStatus::kOk);
  EXPECT_EQ(status_at<double>(sh, 0.9), tape::EvalStatus::kIndexOutOfBounds);
  EXPECT_EQ(status_at<double>(sh, 0.1), tape::EvalStatus::kIndexOutOfBounds);  // -0.5
  EXPECT_EQ(status_at<float>(sh, 0.9), tape::EvalStatus::kIndexOutOfBounds);
  EXPECT_EQ(status_at<Dual>(sh, 0.9), tape::EvalStatus::kIndexOutOfBounds);
  // A range may reach past the array where no true value does: its
  // candidates are clamped, the run goes on.
  EXPECT_EQ(status_at<Interval>(sh, 0.9), tape::EvalStatus::kOk);
  EXPECT_EQ(status_at<ReducedAffine>(sh, 0.9), tape::EvalStatus::kOk);
  tape::EvalOptions eo;
  eo.shader_name = "d";
  tape::Evaluator<double> ev(sh.bound, eo);
  EXPECT_THROW(
      {
        try {
          displaced<double>(ev, sh.bound, 0.9, 0.9, 0.5, 0.5);
        } catch (const tape::EvalError& e) {
          EXPECT_STREQ(e.what(),
                       "d: array index 3.5 is out of bounds for 'a' at arr.sl:3:10 (3 elements)");
          throw;
        }
      },
      tape::EvalError);
  // The next run starts afresh.
  EXPECT_EQ(displaced<double>(ev, sh.bound, 0.5, 0.5, 0.5, 0.5)[2], 2);
  // Where the element needs no comparison of the index (one element, or
  // equal ones), the check still runs.
  for (const char* src : {"displacement d() { float a[1] = {2}; a[u * 3] = 5; P += a[0] * N; }",
                          "displacement d() { float a[2] = {4, 4}; P += a[u * 3] * N; }"}) {
    CompiledShader one = compile_or_die(src);
    EXPECT_EQ(status_at<double>(one, 0.2), tape::EvalStatus::kOk) << src;
    EXPECT_EQ(status_at<double>(one, 0.9), tape::EvalStatus::kIndexOutOfBounds) << src;
    EXPECT_EQ(status_at<Interval>(one, 0.9), tape::EvalStatus::kOk) << src;
  }
}

TEST(Arrays, AVaryingIndexBoundsTheCandidatesOnly) {
  CompiledShader sh = compile_or_die(R"(
displacement d() {
  float a[4] = {0, 10, 20, 30}, b[4] = {1, 2, 3, 4};
  b[u * 4] = 100;
  P = point(a[u * 4], b[0], b[3]) + vector(0, 0, 1000 * b[2]);
})");
  tape::Evaluator<Interval> ev(sh.bound);
  // u in [0.3, 0.45]: the index lies in [1.2, 1.8], one element.
  auto p = displaced<Interval>(ev, sh.bound, 0.3, 0.45, 0.5, 0.5);
  EXPECT_EQ(p[0].lo, 10);
  EXPECT_EQ(p[0].hi, 10);
  EXPECT_EQ(p[1].lo, 1);  // b[0] and b[3] are not written
  EXPECT_EQ(p[1].hi, 1);
  EXPECT_EQ(p[2].lo, 4 + 3000);
  EXPECT_EQ(p[2].hi, 4 + 3000);
  // u in [0.3, 0.6]: the index lies in [1.2, 2.4]: elements 1 and 2, each
  // written or not.
  p = displaced<Interval>(ev, sh.bound, 0.3, 0.6, 0.5, 0.5);
  EXPECT_EQ(p[0].lo, 10);
  EXPECT_EQ(p[0].hi, 20);
  EXPECT_EQ(p[1].lo, 1);
  EXPECT_EQ(p[1].hi, 1);
  EXPECT_NEAR(p[2].lo, 4 + 3000, 1e-9);  // rounded outward
  EXPECT_NEAR(p[2].hi, 4 + 100000, 1e-9);
  EXPECT_TRUE(p[0].flags & kDiscontinuous);
}

TEST(Arrays, DualFollowsTheSelectedElement) {
  CompiledShader sh = compile_or_die(
      "displacement d() { float a[3] = {1, 2, 3}; P += point(0, 0, a[u * 2.999] * u * u * v); }");
  tape::Evaluator<Dual> ev(sh.bound);
  for (double u : {0.1, 0.5, 0.9}) {
    auto p = displaced<Dual>(ev, sh.bound, u, u, 0.5, 0.5);
    double k = 1 + std::floor(u * 2.999);
    EXPECT_DOUBLE_EQ(p[2].v, k * u * u * 0.5);
    EXPECT_DOUBLE_EQ(p[2].du, 2 * k * u * 0.5);
    EXPECT_DOUBLE_EQ(p[2].dv, k * u * u);
  }
}

// Varying indices read and written, triples, loops, splines over arrays.
const char* kArrayShaders[] = {
    R"(displacement rd(float Km = 0.2) {
         float a[5] = {0.3, -0.2, 0.5, 0.1, -0.4};
         P += Km * (a[u * 4.999] + a[v * 4.999] * u) * N;
       })",
    R"(displacement wr(float Km = 0.2) {
         float a[4] = {0, 0, 0, 0};
         a[u * 3.999] = v;
         a[v * 3.999] += u;
         a[(u + v) * 1.999]++;
         P += Km * (a[0] + 2 * a[1] - a[2] + 0.5 * a[3]) * N;
       })",
    R"(displacement tri() {
         point q[3] = {(0, 0, 0.1), (0.1, 0, 0), (0, 0.2, -0.1)};
         q[v * 2.999] *= u;
         P += q[u * 2.999] * v;
       })",
    R"(displacement poly(float w[4] = {0.1, -0.3, 0.2, 0.05}) {
         float s = 0, i;
         for (i = 0; i < arraylength(w); i += 1) s += w[i] * pow(u, i);
         P += s * N;
       })",
    R"(displacement knots() {
         float k[6] = {0, 0.2, -0.1, 0.3, 0.1, 0};
         k[v * 5.999] = 0.25 * u;
         P += (spline(u, k) + spline("linear", v, k)) * N;
       })",
    R"(float pick(float a[]; float x) { return a[x * (arraylength(a) - 0.001)]; }
       displacement fn() {
         float a[3] = {0.1, 0.4, -0.2}, i, s = 0;
         for (i = 0; i < 3; i += 1) s += pick(a, mod(u + i * v, 1));
         P += 0.3 * s * N;
       })",
};

/// The built-ins added with the corpus work, each in a displacement whose
/// bound the soundness test below samples: rotate, random() and the spline
/// bases with float and point knots.
const char* const kNewBuiltinShaders[] = {
    R"(displacement rot(float a = 2.5) {
         P = rotate(P, a * u - 1, point(0.2, -0.1, 0), point(0.3, 0.7, 1)) + 0.1 * N * v;
       })",
    R"(displacement rnd() { P += 0.05 * random() * N + 0.02 * point(random()); })",
    R"(displacement hues() {
         color c = ctransform("hsv", "rgb", color(u * 1.7, v, 0.8));
         color d = ctransform("hsl", color(v, u, 0.4)) + color "hsl" (u, 1, v);
         color e = ctransform("rgb", "hsv", color(u, v, 0.3));
         P += 0.1 * N * (comp(c, 0) - comp(c, 1) + comp(c, 2) + comp(d, 1) + comp(e, 0));
       })",
    R"(displacement bases() {
         float x = u * 0.98 + 0.01;
         P += N * (spline("bspline", x, 0, 1, -1, 0.5, 0.2, 0) +
                   spline("bezier", v, 0, 0.4, -0.3, 1) +
                   spline("hermite", x, 0, 1, 0.5, -2) + spline("catmull-rom", v, 1, 0, 2, -1, 0));
         P += spline("bspline", x, point(0), point(1, 0, 0), point(0, 1, 0), point(1), point(0));
       })",
    R"(displacement derivatives() {
         float f = sin(3 * u * v) + abs(v - 0.3) * pow(u + 1, 2.5) + mix(u, v * v, smoothstep(0.2, 0.8, u));
         float g = min(u, v) + clamp(u * v, 0.1, 0.5) + sqrt(u + v + 0.1) / (1 + exp(-u)) + mod(3 * u, 1);
         P += N * 0.05 * (Du(f) + Dv(g) + 1000 * sqrt(area(P * 3)) + Deriv(f, u) + filterstep(0.5, g));
         P += 0.02 * (Du(P * 2 + N * f) + Dv(transform("shader", P)));
       })",
    R"(displacement four(float w0 = 2.5) {
         P += N * (noise(P * 4, u * 7 + v * 3) + snoise(P * 3, w0) + cellnoise(P * 6, u * 5) +
                   pnoise(P * 5, v * 9, point(2, 3, 4), 3));
         P += 0.1 * (point noise(P * 2, v * 6) + vector snoise(P, u * 4 - 2) +
                     point pnoise(P * 3, u * 9, point(4), 2) + point cellnoise(P * 4, v * 3));
       })",
};

// Du, Dv, area and Deriv are differentiated by the lowering: in double they
// are the derivative (the float domain's kDu opcode was 0), and under ranges
// they are bounded (the opcode was [-inf, inf]).
TEST(Builtins, DerivativesAreTheExpressionsDerivatives) {
  const std::string f =
      "sin(3 * u * v) + abs(v - 0.3) * pow(u + 1, 2.5) + mix(u, v * v, smoothstep(0.2, 0.8, u)) "
      "+ atan(xcomp(P), ycomp(P) + 1) + min(u, v) + clamp(u * v, 0.1, 0.5) + "
      "sqrt(u + v + 0.1) / (1 + exp(-u)) + mod(3 * u, 1) + log(v + 2) + asin(0.5 * u) + "
      "tan(0.3 * v) + inversesqrt(u + 1) + floor(4 * v)";
  CompiledShader d = compile_or_die("displacement d() { float f = " + f +
                                    "; P = point(Du(f), Dv(f), Deriv(f, v)); }");
  // (A ternary lowers to a branch, whose merged value the rules do not
  // reach: its derivative is the opcode's, 0 in double.)
  CompiledShader v = compile_or_die("displacement d() { float f = " + f + "; P = point(f); }");
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uni(0.05, 0.95);
  int checked = 0;
  for (int i = 0; i < 400; ++i) {
    double u = uni(rng), w = uni(rng), h = 1e-6;
    auto fd = [&](int axis, double step) {
      auto a = at(v, u + (axis == 0 ? step : 0), w + (axis == 1 ? step : 0))[0];
      auto b = at(v, u - (axis == 0 ? step : 0), w - (axis == 1 ? step : 0))[0];
      return (a - b) / (2 * step);
    };
    double fu = fd(0, h), fv = fd(1, h);
    // Near a kink or a step the two differences disagree: no derivative to check there.
    if (std::fabs(fu - fd(0, 2 * h)) > 1e-5 || std::fabs(fv - fd(1, 2 * h)) > 1e-5) continue;
    ++checked;
    auto p = at(d, u, w);
    EXPECT_NEAR(p[0], fu, 1e-5 * (1 + std::fabs(fu))) << "Du at " << u << ", " << w;
    EXPECT_NEAR(p[1], fv, 1e-5 * (1 + std::fabs(fv))) << "Dv at " << u << ", " << w;
    EXPECT_NEAR(p[2], fv, 1e-5 * (1 + std::fabs(fv))) << "Deriv(f, v) at " << u << ", " << w;
  }
  EXPECT_GT(checked, 300);
}

TEST(Builtins, AFilterWidthIsBoundedUnderRanges) {
  // filterwidthp(P * 10) of the Advanced RenderMan headers, setting a loop's trip count.
  CompiledShader sh = compile_or_die(R"(displacement d() {
    float width = max(sqrt(area(P * 10)), 1e-6), cutoff = clamp(0.5 / width, 0, 16), turb = 0, f;
    for (f = 1; f < 0.5 * cutoff; f *= 2) turb += abs(snoise(P * 10 * f)) / f;
    P += 0.1 * turb * normalize(N);
  })");
  tape::Evaluator<ReducedAffine> ev(sh.bound);
  auto box = displaced<ReducedAffine>(ev, sh.bound, 0.2, 0.21, 0.3, 0.31);
  Interval z = range_of(box[2]);
  EXPECT_TRUE(std::isfinite(z.lo) && std::isfinite(z.hi)) << z.lo << " " << z.hi;
  // At most four octaves of |snoise| <= 1, halving: within +-0.2 (affine
  // forms may overshoot 0 from below).
  EXPECT_LE(z.hi, 0.2);
  EXPECT_GE(z.lo, -0.2);
}

TEST(Builtins, FourDimensionalNoise) {
  // u drives the fourth coordinate w = 8 u across integer steps; v moves
  // the position.
  CompiledShader sh = compile_or_die(R"(displacement d() {
    point q = point(1.3, 2.7, 0.4) + v * point(3.1, 1.7, 2.3);
    P = point(noise(q, u * 8), pnoise(q, u * 8, point(4), 3), cellnoise(q, u * 8));
    N = point(pnoise(q, u * 8 + 3, point(4), 3), snoise(q, u * 8), cellnoise(q + 1, u * 8));
  })");
  tape::Evaluator<double> ev(sh.full);
  auto eval = [&](double u, double v) {
    geo::ShapeParams shape;
    auto sp = geo::evaluate(shape, u, v);
    geo::bind_globals(ev, sp, u, v, {0, 0, 0});
    ev.run();
    std::array<double, 6> r{};
    for (int k = 0; k < 3; ++k) {
      r[k] = ev.reg((*sh.full.find_output("P"))[k]);
      r[3 + k] = ev.reg((*sh.full.find_output("N"))[k]);
    }
    return r;
  };
  double lo = 1, hi = 0, slo = 1, shi = -1, jump = 0;
  std::set<double> cells;
  for (int i = 0; i <= 400; ++i) {
    double u = i / 400.0, v = 0.37;
    auto r = eval(u, v);
    lo = std::min(lo, r[0]), hi = std::max(hi, r[0]);
    slo = std::min(slo, r[4]), shi = std::max(shi, r[4]);
    EXPECT_NEAR(r[1], r[3], 1e-12) << "pnoise is periodic in w with period 3, at u = " << u;
    cells.insert(r[2]);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 1.0);
  EXPECT_GT(hi - lo, 0.2) << "noise varies along w";
  EXPECT_GE(slo, -1.0);
  EXPECT_LE(shi, 1.0);
  EXPECT_LT(slo, 0.0);
  EXPECT_GT(shi, 0.0);
  // Continuous across each integer step of w, and cellnoise constant within a step but not
  // across all of them.
  for (int step = 1; step < 8; ++step) {
    double u = step / 8.0;
    auto a = eval(u - 1e-9, 0.37), b = eval(u + 1e-9, 0.37);
    jump = std::max({jump, std::fabs(a[0] - b[0]), std::fabs(a[1] - b[1]), std::fabs(a[4] - b[4])});
    EXPECT_EQ(eval(u + 0.01, 0.37)[2], eval(u + 0.11, 0.37)[2]) << "cellnoise in step " << step;
  }
  EXPECT_LT(jump, 1e-6);
  EXPECT_GE(cells.size(), 6u) << "cellnoise differs between steps of w";
}

template <class T>
class ArraySoundness : public ::testing::Test {};
using RangeDomains = ::testing::Types<Interval, ReducedAffine, Affine>;
TYPED_TEST_SUITE(ArraySoundness, RangeDomains);

template <class T>
void expect_sound(const char* src);

TYPED_TEST(ArraySoundness, DenseSamplingLiesInsideTheBox) {
  for (const char* src : kArrayShaders) expect_sound<TypeParam>(src);
}

TYPED_TEST(ArraySoundness, NewBuiltinsDenseSamplingLiesInsideTheBox) {
  for (const char* src : kNewBuiltinShaders) expect_sound<TypeParam>(src);
}

template <class TypeParam>
void expect_sound(const char* src) {
  {
    CompiledShader sh = compile_or_die(src);
    tape::Evaluator<TypeParam> ev(sh.bound);
    tape::Evaluator<double> pt(sh.bound);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    long bad = 0, samples = 0;
    std::string first;
    const int cells = 40 * long_factor();
    for (int i = 0; i < cells; ++i) {
      double w = std::pow(10.0, -5.0 * uni(rng));
      double u0 = uni(rng) * (1 - w), v0 = uni(rng) * (1 - w);
      auto box = displaced<TypeParam>(ev, sh.bound, u0, u0 + w, v0, v0 + w);
      for (int a = 0; a < 24; ++a)
        for (int b = 0; b < 24; ++b) {
          double u = u0 + w * a / 23, v = v0 + w * b / 23;
          auto p = displaced<double>(pt, sh.bound, u, u, v, v);
          for (int k = 0; k < 3; ++k) {
            ++samples;
            Interval r = range_of(box[k]);
            if (!r.contains(p[k]) && !(std::isnan(p[k]) && r.maybe_nan())) {
              if (!bad++) {
                first = std::string(src).substr(0, 30) + " at u=" + std::to_string(u) +
                        " v=" + std::to_string(v) + " P[" + std::to_string(k) +
                        "]=" + std::to_string(p[k]) + " not in [" + std::to_string(r.lo) + ", " +
                        std::to_string(r.hi) + "]";
              }
            }
          }
        }
    }
    EXPECT_EQ(bad, 0) << first;
    EXPECT_EQ(samples, long(cells) * 24 * 24 * 3);
  }
}

TEST(Builtins, ColourSpacesHsvAndHsl) {
  auto rgb_of = [](const std::string& expr) {
    CompiledShader sh = compile_or_die("displacement d() { color c = " + expr +
                                       "; P = point(comp(c, 0), comp(c, 1), comp(c, 2)); }");
    return at(sh, 0.5, 0.5);
  };
  auto near = [](std::array<double, 3> a, std::array<double, 3> b) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], 1e-12) << k;
  };
  near(rgb_of("color \"hsv\" (0, 1, 1)"), {1, 0, 0});
  near(rgb_of("color \"hsv\" (1.0 / 3, 1, 1)"), {0, 1, 0});
  near(rgb_of("color \"hsv\" (2.0 / 3, 1, 1)"), {0, 0, 1});
  near(rgb_of("color \"hsv\" (0.5, 0.5, 1)"), {0.5, 1, 1});
  near(rgb_of("ctransform(\"hsv\", \"rgb\", color(5.0 / 6, 1, 0.5))"), {0.5, 0, 0.5});
  near(rgb_of("color \"hsl\" (0, 1, 0.5)"), {1, 0, 0});
  near(rgb_of("color \"hsl\" (1.0 / 3, 1, 0.25)"), {0, 0.5, 0});
  near(rgb_of("ctransform(\"hsv\", color(1, 0.5, 0))"), {1.0 / 12, 1, 1});
  near(rgb_of("ctransform(\"hsl\", color(0.25, 0.25, 0.25))"), {0, 0, 0.25});
  // Round trips through each space.
  CompiledShader trip = compile_or_die(R"(displacement d() {
    color c = color(u, v, 0.3);
    color a = ctransform("hsv", "rgb", ctransform("hsv", c));
    color b = ctransform("hsl", "rgb", ctransform("rgb", "hsl", c));
    P = point(comp(a, 0) - u, comp(a, 1) - v, comp(b, 0) - u + comp(b, 1) - v + comp(b, 2) - 0.3);
  })");
  for (double u : {0.0, 0.1, 0.45, 0.8, 1.0})
    for (double v : {0.05, 0.3, 0.6, 0.95}) near(at(trip, u, v), {0, 0, 0});
}

TEST(Strings, AStringSetUnderAConditionDecidedAtRunTimeIsAnError) {
  // The tape has no string registers: such a value cannot be kept, and once
  // it was silently dropped (name read "a" at u = 0.7).
  for (const char* src :
       {"displacement d() { string name = \"a\"; if (u > 0.5) name = \"b\";\n"
        "  P += name == \"b\" ? N : 0; }",
        "displacement d() { string name = \"a\"; float i;\n"
        "  for (i = 0; i < u * 4; i += 1) name = \"b\"; P += name == \"b\" ? N : 0; }"}) {
    std::string errors;
    EXPECT_FALSE(try_compile(src, {}, errors)) << src;
    EXPECT_NE(errors.find("the string 'name' is given a value under a condition"),
              std::string::npos)
        << errors;
  }
  // Set alike on both sides, or under a constant condition: kept.
  CompiledShader sh = compile_or_die(
      "displacement d() { string name = \"a\"; if (u > 0.5) name = \"b\"; else name = \"b\";\n"
      "  if (1 > 0) name = name == \"b\" ? \"c\" : \"d\"; P += name == \"c\" ? point(1, 0, 0) : 0; "
      "}");
  EXPECT_EQ(at(sh, 0.7, 0.5)[0], 1.7);
  EXPECT_EQ(at(sh, 0.2, 0.5)[0], 1.2);
}

TEST(Builtins, RotateTurnsAPointAboutAnAxis) {
  // A quarter turn about z through (1, 0, 0) takes (2, 0, 5) to (1, 1, 5);
  // a half turn about the axis (0,0,0)-(1,1,0) takes (1, 0, 0) to (0, 1, 0).
  auto expect_p = [](const char* call, std::array<double, 3> want) {
    CompiledShader sh = compile_or_die(std::string("displacement d() { P = ") + call + "; }");
    auto p = at(sh, 0.3, 0.6);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p[k], want[k], 1e-12) << call << " " << k;
  };
  expect_p("rotate(point(2, 0, 5), PI / 2, point(1, 0, 0), point(1, 0, 1))", {1, 1, 5});
  expect_p("rotate(point(1, 0, 0), PI, point(0, 0, 0), point(1, 1, 0))", {0, 1, 0});
  // Distances to the axis are kept whatever the angle.
  CompiledShader c = compile_or_die(
      "displacement d() { P = rotate(P, 7 * u, point(0.5, 0, 0), point(0.5, 0, 1)); }");
  for (double u : {0.0, 0.2, 0.7})
    for (double v : {0.1, 0.9}) {
      auto r = at(c, u, v);
      EXPECT_NEAR(std::hypot(r[0] - 0.5, r[1]), std::hypot(u - 0.5, v), 1e-12) << u << " " << v;
      EXPECT_NEAR(r[2], 0, 1e-12);
    }
}

}  // namespace
}  // namespace relief::shading
