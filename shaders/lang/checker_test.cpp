// Type checker: good programs check and come out in canonical form; every
// error message appears at its exact line:col.
#include "shaders/lang/checker.h"

#include <gtest/gtest.h>

#include "shaders/lang/test_support.h"

namespace relief::lang {
namespace {

using testing::compile;

// Errors of a displacement shader whose body is `body` (on line 1 after the
// 19 characters of "displacement d() { ").
std::vector<std::string> errors(std::string_view source) { return compile(source)->errors(); }
std::vector<std::string> one(std::string e) { return {std::move(e)}; }

// The typed tree of the first statement of the shader.
std::string typed(std::string_view source) {
  auto run = compile(source);
  EXPECT_TRUE(run->ok()) << run->text();
  if (!run->ok()) return "";
  return dump(testing::first_stmt(*run->program));
}

// --- good programs ------------------------------------------------------------

TEST(Checker, AcceptsEveryStatementForm) {
  auto run = compile(R"(
float twice(float x) { return 2 * x; }
void bump(output float y; float by) { y += by; }
float sgn(float x) { if (x < 0) return -1; else if (x > 0) return 1; else return 0; }
surface s(float Kd = 0.5, Ks = 0.5; color tint = color(1, 0.5, 0.25); string sp = "world") {
  float a = 1, b;
  uniform float c = twice(a);
  varying color acc = 0;
  b = 0;
  { float a = 3; b += a; ; }
  if (a > 0 && !(b < 0) || a == b) b = 1; else { b = 2; }
  while (b < 10) { b += 1; if (b > 5) break; else continue; }
  for (b = 0; b < 3; b += 1) a *= 2;
  for (float k = 0; k < 2; k++) { bump(a, k); --a; a--; ++a; }
  illuminance(P, N, PI / 2) { acc += Cl * max(0, normalize(L) . normalize(N)); }
  illuminance(P) { acc += Cl; }
  illuminance("specular", P, N, 1) { acc += 0.1 * Cl; }
  extern point P;
  a = sgn(b) + c;
  Oi = Os;
  Ci = Os * tint * (Kd * acc + Ks * specular(N, -normalize(I), 0.1)) + ambient() + diffuse(N);
  Ci *= b > 1 ? 1 : 0.5;
}
)");
  EXPECT_TRUE(run->ok()) << run->text();
  EXPECT_EQ(run->diags.warning_count(), 0u) << run->text();
}

TEST(Checker, AcceptsIncludesAndDefines) {
  VirtualFiles files = include_set({{"consts.h", "#pragma once\n#define AMP 0.1\n"},
                                    {"util/lerp.h", "#include \"../consts.h\"\n"},
                                    {"util/shape.h",
                                     "#ifndef SHAPE_H\n#define SHAPE_H\n#include \"consts.h\"\n"
                                     "float bump(float x) { return AMP * x * (1 - x); }\n"
                                     "#endif\n"}});
  auto run = compile(R"(#include <relief.h>
#include "consts.h"
#include "util/shape.h"
#include "util/shape.h"
#define FREQ 12
#ifdef FREQ
#define WAVE(x) x
#endif
displacement d(float Km = AMP; float f = FREQ) {
#if FREQ > 10 && defined(AMP)
  P += Km * bump(s) * sin(f * relief_radial_dist(s, t, 0.5, 0.5)) * normalize(N);
#else
  P += N;
#endif
}
)",
                     files);
  // Function-like macros are accepted too.
  EXPECT_EQ(run->errors(), std::vector<std::string>{});
  auto good = compile(R"(#include <relief.h>
#include "util/shape.h"
#define FREQ 12
displacement d(float Km = AMP; float f = FREQ) {
#if FREQ > 10 && defined(AMP)
  P += Km * bump(s) * sin(f * relief_radial_dist(s, t, 0.5, 0.5)) * normalize(N);
#else
  P += N;
#endif
}
)",
                      files);
  ASSERT_TRUE(good->ok()) << good->text();
  EXPECT_DOUBLE_EQ(good->program->info.params[0].default_value->v[0], 0.1);
  EXPECT_DOUBLE_EQ(good->program->info.params[1].default_value->v[0], 12);
  EXPECT_EQ(good->program->info.functions.size(), 2u);
}

TEST(Checker, AcceptsLightShaders) {
  auto run = compile(R"(
light spot(float intensity = 1; color lightcolor = 1; point from = point "shader" (0, 0, 0);
           vector axis = (0, 0, 1); float angle = 0.5) {
  illuminate(from, axis, angle) { Cl = intensity * lightcolor / (L . L); }
}
)");
  EXPECT_TRUE(run->ok()) << run->text();
  auto distant = compile(
      "light distant(float intensity = 1) { solar(vector(0, 0, -1), 0) { Cl = intensity; } "
      "solar() Cl = 0; illuminate(Ps) Cl = 1; }");
  EXPECT_TRUE(distant->ok()) << distant->text();
}

TEST(Checker, TypeConstructorsAndCasts) {
  EXPECT_EQ(typed("displacement d() { point p = point \"shader\" (1, 2, 3); }"),
            "(decl point p=(point:point \"shader\" 1 2 3))");
  EXPECT_EQ(typed("displacement d() { point p = point(1, 2, 3); }"),
            "(decl point p=(point:point 1 2 3))");
  EXPECT_EQ(typed("displacement d() { point p = (1, 2, 3); }"),
            "(decl point p=(point:point 1 2 3))");
  EXPECT_EQ(typed("surface d() { color c = color \"hsv\" (0.5, 1, 1); }"),
            "(decl color c=(color:color \"hsv\" 0.5 1 1))");
  EXPECT_EQ(typed("displacement d() { vector w = vector \"world\" 1; }"),
            "(decl vector w=(vector:vector \"world\" 1))");
  EXPECT_EQ(typed("displacement d() { vector w = vector(1); }"),
            "(decl vector w=(convert:vector 1))");
  EXPECT_EQ(typed("displacement d() { vector w = vector(N); }"),
            "(decl vector w=(convert:vector N:normal))");
  EXPECT_EQ(typed("displacement d() { float f = float(2); }"), "(decl float f=2)");
}

TEST(Checker, TupleInTypedContexts) {
  EXPECT_EQ(typed("displacement d() { P = (0, 0, 1); }"), "(=:point P:point (point:point 0 0 1));");
  EXPECT_EQ(typed("displacement d() { P = P + (0, 0, 1); }"),
            "(=:point P:point (+:point P:point (point:point 0 0 1)));");
  auto run = compile(
      "float f(point p) { return 1; } point g() { return (1, 2, 3); }\n"
      "displacement d(point c = (0, 0, 0)) { }");
  EXPECT_TRUE(run->ok()) << run->text();
}

TEST(Checker, FloatPromotesToTriples) {
  EXPECT_EQ(typed("displacement d() { P += 1; }"), "(+=:point P:point (convert:point 1));");
  EXPECT_EQ(typed("surface d() { Ci = 0.5 * Cs; }"),
            "(=:color Ci:color (*:color (convert:color 0.5) Cs:color));");
  EXPECT_EQ(typed("displacement d() { float f = (u < v) + 1; }"),
            "(decl float f=(+:float (convert:float (<:bool u:float v:float)) 1))");
}

TEST(Checker, SpatialTriplesMix) {
  // point + normal is a point; vector and normal mix into a vector.
  EXPECT_EQ(typed("displacement d() { P = P + N; }"),
            "(=:point P:point (+:point P:point (convert:point N:normal)));");
  EXPECT_EQ(typed("displacement d() { vector w = dPdu + N; }"),
            "(decl vector w=(+:vector dPdu:vector (convert:vector N:normal)))");
  EXPECT_EQ(typed("displacement d() { float f = N . I; }"),
            "(decl float f=(.:float N:normal I:vector))");
  EXPECT_EQ(typed("displacement d() { vector w = N ^ dPdu; }"),
            "(decl vector w=(^:vector N:normal dPdu:vector))");
}

TEST(Checker, NoiseResultTypeFollowsContext) {
  EXPECT_EQ(typed("displacement d() { float f = noise(P); }"),
            "(decl float f=(noise:float P:point))");
  EXPECT_EQ(typed("surface d() { color c = noise(P); }"), "(decl color c=(noise:color P:point))");
  EXPECT_EQ(typed("displacement d() { point q = noise(P * 2, 1); }"),
            "(decl point q=(noise:point (*:point P:point (convert:point 2)) 1))");
  // A cast picks the overload too; `*` does not pass the context on.
  EXPECT_EQ(typed("displacement d() { vector w = 0.1 * vector noise(P); }"),
            "(decl vector w=(*:vector (convert:vector 0.1) (noise:vector P:point)))");
  EXPECT_EQ(typed("displacement d() { vector w = 0.1 * noise(P); }"),
            "(decl vector w=(convert:vector (*:float 0.1 (noise:float P:point))))");
}

TEST(Checker, ResolvesBuiltinOverloads) {
  auto run = compile("displacement d() { float a = min(u, v, 0.5); point q = max(P, 0); }");
  ASSERT_TRUE(run->ok()) << run->text();
  const Expr& mn = *testing::first_stmt(*run->program).declarators[0].init;
  EXPECT_EQ(mn.builtin, BuiltinId::kMin);
  EXPECT_EQ(builtin(mn.builtin).overloads[mn.overload].signature("min"),
            "float min(float, float...)");
  const Expr& mx = *run->program->shader().body->stmts[1]->declarators[0].init;
  EXPECT_EQ(mx.type, Type::kPoint);
  EXPECT_EQ(dump(mx), "(max:point P:point (convert:point 0))");
}

TEST(Checker, SpacesSplinesAndComponents) {
  auto run = compile(R"(
displacement d(string sp = "object") {
  point a = transform("world", P);
  point b = transform("object", "camera", P);
  vector c = vtransform("shader", N);
  normal n = ntransform(sp, N);
  float s1 = spline(u, 0, 1, 0.5, 0.2);
  float s2 = spline("linear", u, 0, 1, 0.5, 0.2, 0.7);
  color s3 = spline("catmull-rom", u, color 0, color 1, color 0, color 1);
  float x = xcomp(P) + ycomp(N) + zcomp(I) + comp(P, 1);
  setxcomp(P, x); setycomp(P, 0); setzcomp(P, 1); setcomp(P, 2, x);
  float ar = area(P) + Du(u) + Dv(v) + Deriv(u, v) + filterstep(0.5, u) + filterstep(0.5, u, v);
  P = P + normalize(calculatenormal(P)) * 0.1 + vector Du(P);
  float m = mod(u, 0.1) + step(0.5, u) + smoothstep(0, 1, v) + clamp(u, 0, 1) + mix(u, v, 0.5);
  float t1 = pow(u, 2) + log(u) + log(u, 10) + atan(u) + atan(u, v) + radians(90) + degrees(1);
  float t2 = sqrt(u) + inversesqrt(v) + exp(u) + sin(u) + cos(u) + tan(u) + asin(u) + acos(u);
  float t3 = abs(u) + sign(u) + floor(u) + ceil(u) + round(u) + length(N) + distance(P, E);
  vector r = reflect(I, N) + refract(I, N, 1.3) + faceforward(N, I) + faceforward(N, I, Ng);
  float nz = snoise(P) + pnoise(u, 4) + pnoise(P, point(4, 4, 4)) + cellnoise(P) + ptlined(P, E, P);
  vector cr = cross(N, I) + vector(dot(N, I));
}
)");
  EXPECT_TRUE(run->ok()) << run->text();
}

TEST(Checker, UserFunctionsAndOverloads) {
  auto run = compile(R"(
float f(float x) { return x; }
float f(point p) { return xcomp(p); }
void set(output float y; float v) { y = v; }
displacement d() {
  float a = f(1) + f(P);
  set(a, 2);
}
)");
  ASSERT_TRUE(run->ok()) << run->text();
  const Expr& sum = *testing::first_stmt(*run->program).declarators[0].init;
  ASSERT_EQ(sum.kind, ExprKind::kBinary);
  ASSERT_TRUE(sum.operands[0]->function);
  ASSERT_TRUE(sum.operands[1]->function);
  EXPECT_EQ(sum.operands[0]->function->params[0].type, Type::kFloat);
  EXPECT_EQ(sum.operands[1]->function->params[0].type, Type::kPoint);
  EXPECT_EQ(run->program->info.functions.size(), 3u);
}

TEST(Checker, UserFunctionsMayShadowBuiltins) {
  auto run = compile(
      "float mix(float a, b, t) { return a; }\n"
      "displacement d() { float x = mix(u, v, 0.5); }");
  ASSERT_TRUE(run->ok()) << run->text();
  EXPECT_TRUE(testing::first_stmt(*run->program).declarators[0].init->function);
}

TEST(Checker, FunctionsMayBeCalledBeforeTheirDefinition) {
  auto run = compile(
      "float a(float x) { return b(x) + 1; }\nfloat b(float x) { return x; }\n"
      "displacement d() { P += a(u); }");
  EXPECT_TRUE(run->ok()) << run->text();
}

TEST(Checker, ResolvesSymbols) {
  auto run = compile(
      "float f(float x) { float y = x; return y; }\n"
      "displacement d(float Km = 1) { float k = Km + f(u); P += k; }");
  ASSERT_TRUE(run->ok()) << run->text();
  const Expr& init = *testing::first_stmt(*run->program).declarators[0].init;
  EXPECT_EQ(init.operands[0]->symbol->kind, SymbolKind::kParam);
  EXPECT_EQ(init.operands[0]->symbol->index, 0);
  const Expr& call = *init.operands[1];
  EXPECT_EQ(call.operands[0]->symbol->kind, SymbolKind::kGlobal);
  EXPECT_EQ(call.operands[0]->symbol->global, GlobalId::kU);
  const FunctionDecl& f = *call.function;
  const Stmt& ret = *f.body->stmts[1];
  EXPECT_EQ(ret.expr->symbol->kind, SymbolKind::kLocal);
  EXPECT_EQ(ret.expr->symbol->function, &f);
  EXPECT_EQ(f.body->stmts[0]->declarators[0].init->symbol->kind, SymbolKind::kFuncParam);
}

TEST(Checker, ShaderInfo) {
  auto run = compile(R"(
float helper() { return Ng . I; }
displacement d(float Km = 0.5 * 2; point c = (1, 2, 3); uniform float k = -PI;
               float q = u; output varying float o = 0; string sp = "world") {
  P += Km * normalize(N) * helper();
  N = calculatenormal(P);
  o = s;
}
)");
  ASSERT_TRUE(run->ok()) << run->text();
  const ShaderInfo& info = run->program->info;
  EXPECT_EQ(info.kind, ShaderKind::kDisplacement);
  EXPECT_EQ(info.name, "d");
  ASSERT_EQ(info.params.size(), 6u);
  EXPECT_EQ(to_string(*info.params[0].default_value), "1");
  EXPECT_EQ(info.params[1].type, Type::kPoint);
  EXPECT_EQ(to_string(*info.params[1].default_value), "(1, 2, 3)");
  EXPECT_EQ(info.params[2].detail, Detail::kUniform);
  EXPECT_NEAR(info.params[2].default_value->v[0], -3.14159265, 1e-8);
  EXPECT_FALSE(info.params[3].default_value);  // reads a global
  EXPECT_TRUE(info.params[4].is_output);
  EXPECT_EQ(to_string(*info.params[5].default_value), "\"world\"");
  ASSERT_TRUE(info.find_param("Km"));
  EXPECT_FALSE(info.find_param("nope"));
  for (GlobalId g :
       {GlobalId::kP, GlobalId::kN, GlobalId::kNg, GlobalId::kI, GlobalId::kS, GlobalId::kU}) {
    EXPECT_TRUE(info.reads.contains(g)) << global_info(g).name;
  }
  EXPECT_FALSE(info.reads.contains(GlobalId::kT));
  EXPECT_TRUE(info.writes.contains(GlobalId::kP));
  EXPECT_TRUE(info.writes.contains(GlobalId::kN));
  EXPECT_FALSE(info.writes.contains(GlobalId::kS));
  ASSERT_EQ(info.functions.size(), 1u);
  EXPECT_EQ(info.functions[0]->name, "helper");
}

TEST(Checker, AssignmentIsNotARead) {
  auto run = compile("displacement d() { N = Ng; }");
  ASSERT_TRUE(run->ok());
  EXPECT_FALSE(run->program->info.reads.contains(GlobalId::kN));
  EXPECT_TRUE(run->program->info.writes.contains(GlobalId::kN));
  auto compound = compile("displacement d() { P += N; }");
  ASSERT_TRUE(compound->ok());
  EXPECT_TRUE(compound->program->info.reads.contains(GlobalId::kP));
}

// --- errors, one test per message -------------------------------------------------

TEST(CheckerError, UndeclaredVariable) {
  EXPECT_EQ(errors("displacement d() {\n  P += Km * N;\n}"),
            one("2:8: use of undeclared variable 'Km'"));
}

TEST(CheckerError, NoSwizzles) {
  EXPECT_EQ(errors("displacement d() { float a = P.x; }"),
            one("1:32: use of undeclared variable 'x' (there are no swizzles: use xcomp(), "
                "ycomp(), zcomp() or comp())"));
}

TEST(CheckerError, UnknownFunction) {
  EXPECT_EQ(errors("displacement d() { P += frobnicate(P); }"),
            one("1:25: call to unknown function 'frobnicate'"));
}

TEST(CheckerError, FunctionVersusVariable) {
  EXPECT_EQ(errors("displacement d() { float a = sin; }"),
            one("1:30: 'sin' is a function, not a variable"));
  EXPECT_EQ(errors("displacement d() { float a = u(1); }"),
            one("1:30: 'u' is a variable, not a function"));
}

TEST(CheckerError, GlobalOfAnotherShaderKind) {
  EXPECT_EQ(errors("displacement d() { Ci = 1; }"),
            one("1:20: 'Ci' is not available in displacement shaders"));
  EXPECT_EQ(errors("displacement d() { color c = Cs; }"),
            one("1:30: 'Cs' is not available in displacement shaders"));
  EXPECT_EQ(errors("surface s() { Ci = Cl; }"),
            one("1:20: 'Cl' is only defined inside an illuminance block"));
  EXPECT_EQ(errors("light l() { Cl = Cs; }"), one("1:18: 'Cs' is not available in light shaders"));
}

TEST(CheckerError, ReadOnlyGlobal) {
  EXPECT_EQ(errors("displacement d() { u = 1; }"),
            one("1:20: cannot assign to read-only global 'u' in displacement shaders"));
  EXPECT_EQ(errors("surface s() { P = 0; }"),
            one("1:15: cannot assign to read-only global 'P' in surface shaders"));
  EXPECT_EQ(errors("surface s() { illuminance(P) { Cl = 0; } }"),
            one("1:32: cannot assign to read-only global 'Cl' in surface shaders"));
  EXPECT_EQ(errors("displacement d() { s++; }"),
            one("1:20: cannot assign to read-only global 's' in displacement shaders"));
  EXPECT_EQ(errors("displacement d() { setxcomp(E, 1); }"),
            one("1:29: cannot assign to read-only global 'E' in displacement shaders"));
}

TEST(CheckerError, AssignToConstant) {
  EXPECT_EQ(errors("displacement d() { PI = 3; }"), one("1:20: cannot assign to constant 'PI'"));
}

TEST(CheckerError, AssignToFunctionParameter) {
  EXPECT_EQ(errors("float f(float x) { x = 1; return x; }\ndisplacement d() {}"),
            one("1:20: cannot assign to parameter 'x' of function 'f': declare it 'output'"));
}

TEST(CheckerError, AssignToNonVariable) {
  EXPECT_EQ(errors("displacement d() { u + 1 = 2; }"),
            one("1:20: assignment needs a variable on the left"));
}

TEST(CheckerError, CannotConvert) {
  EXPECT_EQ(errors("surface s() {\n  float f = Cs;\n}"),
            one("2:13: cannot convert 'color' to 'float' in initialization of 'f'"));
  EXPECT_EQ(errors("surface s() { float f; f = Cs * 2; }"),
            one("1:28: cannot convert 'color' to 'float' in assignment"));
  EXPECT_EQ(errors("surface s() { Ci = P; }"),
            one("1:20: cannot convert 'point' to 'color' in assignment"));
  EXPECT_EQ(errors("displacement d(float Km = \"a\") {}"),
            one("1:27: cannot convert 'string' to 'float' in the default value of 'Km'"));
  EXPECT_EQ(errors("float f() { return P; }\ndisplacement d() {}"),
            one("1:20: cannot convert 'point' to 'float' in return"));
}

TEST(CheckerError, CrossProductOfFloats) {
  EXPECT_EQ(errors("displacement d() { float a = u ^ v; }"),
            one("1:32: invalid operands to binary '^' ('float' and 'float'); '^' is the cross "
                "product of two points, vectors or normals"));
}

TEST(CheckerError, DotProductOfFloats) {
  EXPECT_EQ(errors("displacement d() { float a = u . v; }"),
            one("1:32: invalid operands to binary '.' ('float' and 'float'); '.' is the dot "
                "product of two points, vectors, normals or colors"));
}

TEST(CheckerError, ColorsDoNotMixWithPoints) {
  EXPECT_EQ(errors("surface s() { Ci = Cs + P; }"),
            one("1:23: invalid operands to binary '+' ('color' and 'point'); colors do not mix "
                "with points, vectors or normals"));
}

TEST(CheckerError, InvalidOperands) {
  EXPECT_EQ(errors("displacement d() { if (P < N) P = 0; }"),
            one("1:26: invalid operands to binary '<' ('point' and 'normal'); comparisons need "
                "floats"));
  EXPECT_EQ(errors("displacement d() { P = P % 2; }"),
            one("1:26: invalid operands to binary '%' ('point' and 'float'); '%' needs floats"));
  EXPECT_EQ(errors("displacement d(string a = \"x\") { float f = a + 1; }"),
            one("1:46: invalid operands to binary '+' ('string' and 'float')"));
  EXPECT_EQ(errors("displacement d() { if (P && u) P = 0; }"),
            one("1:26: invalid operands to binary '&&' ('point' and 'float'); '&&' needs floats "
                "or comparisons"));
  EXPECT_EQ(errors("displacement d() { float f = 1; f += P; }"),
            one("1:35: invalid operands to '+=' ('float' and 'point')"));
  EXPECT_EQ(errors("displacement d(string a = \"x\") { P = -a; }"),
            one("1:38: invalid operand to unary '-' ('string')"));
  EXPECT_EQ(errors("displacement d() { if (!P) P = 0; }"),
            one("1:24: invalid operand to '!' ('point'): it needs a float or a comparison"));
}

TEST(CheckerError, ConditionMustBeScalar) {
  EXPECT_EQ(errors("surface s() { if (Cs) Ci = 1; }"),
            one("1:19: the condition of 'if' must be a float or a comparison, not 'color'"));
  EXPECT_EQ(errors("displacement d() { while (P) {} }"),
            one("1:27: the condition of 'while' must be a float or a comparison, not 'point'"));
  EXPECT_EQ(errors("displacement d() { float f = N ? 1 : 0; }"),
            one("1:30: the condition of '?:' must be a float or a comparison, not 'normal'"));
}

TEST(CheckerError, TernaryBranches) {
  EXPECT_EQ(errors("surface s() { Ci = u > 0 ? Cs : P; }"),
            one("1:26: the branches of '?:' have incompatible types 'color' and 'point'"));
}

TEST(CheckerError, NoMatchingOverloadListsCandidates) {
  EXPECT_EQ(errors("surface s() { float f = pow(Cs, P); }"),
            one("1:25: no matching overload for call to 'pow(color, point)'; candidates: float "
                "pow(float, float)"));
  EXPECT_EQ(errors("float f(point p) { return 1; }\nsurface s() { float x = f(Cs); }"),
            one("2:25: no matching overload for call to 'f(color)'; candidates: float f(point)"));
}

TEST(CheckerError, ManyCandidatesAreAbbreviated) {
  auto e = errors("surface s() { float f = noise(\"a\"); }");
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0],
            "1:25: no matching overload for call to 'noise(string)'; candidates: float "
            "noise(float), float noise(float, float), float noise(point), float noise(point, "
            "float), point noise(float), vector noise(float), and 10 more");
}

TEST(CheckerError, WrongNumberOfArguments) {
  EXPECT_EQ(errors("displacement d() { float f = sqrt(u, v); }"),
            one("1:30: wrong number of arguments to 'sqrt': got 2; candidates: float sqrt(float)"));
  EXPECT_EQ(errors("displacement d() { float f = atan(); }"),
            one("1:30: wrong number of arguments to 'atan': got 0; candidates: float atan(float), "
                "float atan(float, float)"));
  EXPECT_EQ(errors("float g(float a, b) { return a; }\ndisplacement d() { float f = g(1); }"),
            one("2:30: wrong number of arguments to 'g': got 1; candidates: float g(float, "
                "float)"));
}

TEST(CheckerError, DirectRecursion) {
  EXPECT_EQ(errors("float f(float x) {\n  return f(x - 1);\n}\ndisplacement d() { P += f(u); }"),
            one("2:10: recursive call to 'f' (f -> f); functions are inlined and cannot recurse"));
}

TEST(CheckerError, MutualRecursion) {
  EXPECT_EQ(errors("float f(float x) { return g(x); }\nfloat g(float x) { return h(x); }\n"
                   "float h(float x) { return f(x); }\ndisplacement d() { P += f(u); }"),
            (std::vector<std::string>{
                "1:27: recursive call to 'g' (f -> g -> h -> f); functions are inlined and "
                "cannot recurse",
                "2:27: recursive call to 'h' (g -> h -> f -> g); functions are inlined and "
                "cannot recurse",
                "3:27: recursive call to 'f' (h -> f -> g -> h); functions are inlined and "
                "cannot recurse"}));
}

TEST(CheckerError, BreakAndContinueOutsideLoops) {
  EXPECT_EQ(errors("displacement d() { break; }"), one("1:20: 'break' outside of a loop"));
  EXPECT_EQ(errors("displacement d() { if (u > 0) continue; }"),
            one("1:31: 'continue' outside of a loop"));
  EXPECT_EQ(errors("surface s() { while (1) { illuminance(P) { break; } } }"),
            one("1:44: 'break' cannot leave an illuminance block"));
  EXPECT_TRUE(compile("surface s() { illuminance(P) { while (1) break; } }")->ok());
}

TEST(CheckerError, MissingReturn) {
  EXPECT_EQ(errors("float f(float x) {\n  if (x > 0) return 1;\n}\ndisplacement d() {}"),
            one("3:1: control reaches the end of non-void function 'f' without a return"));
  EXPECT_TRUE(compile("float f(float x) { if (x > 0) return 1; else return 2; }\n"
                      "displacement d() {}")
                  ->ok());
}

TEST(CheckerError, ReturnMismatch) {
  EXPECT_EQ(errors("void f() { return 1; }\ndisplacement d() {}"),
            one("1:12: void function 'f' cannot return a value"));
  EXPECT_EQ(errors("float f() { return; }\ndisplacement d() {}"),
            one("1:13: non-void function 'f' must return a value"));
  EXPECT_EQ(errors("displacement d() { return 1; }"), one("1:20: a shader cannot return a value"));
  EXPECT_TRUE(compile("displacement d() { if (u > 0.5) return; P += N; }")->ok());
}

TEST(CheckerError, Redefinition) {
  EXPECT_EQ(errors("displacement d() {\n  float a;\n  float a;\n}"),
            one("3:9: redefinition of 'a' (previous declaration at test.sl:2:9)"));
  EXPECT_EQ(errors("displacement d(float k = 1; float k = 2) {}"),
            one("1:35: redefinition of 'k' (previous declaration at test.sl:1:22)"));
  EXPECT_EQ(errors("float f(float x) { float x = 1; return x; }\ndisplacement d() {}"),
            one("1:26: redefinition of 'x' (previous declaration at test.sl:1:15)"));
  EXPECT_EQ(errors("float f(float x) { return x; }\nfloat f(float y) { return y; }\n"
                   "displacement d() {}"),
            one("2:7: redefinition of function 'f(float)' (previous definition at test.sl:1:7)"));
  // Shadowing in an inner block is allowed.
  EXPECT_TRUE(compile("displacement d() { float a = 1; { float a = 2; } }")->ok());
}

TEST(Checker, NestedFunctions) {
  // As in Advanced RenderMan's patterns.h: two nested functions of one name in
  // different functions, one reading its parent's local through extern.
  auto run = compile(
      "float integral(float t) { return -1; }\n"
      "float a(float x) {\n  float integral(float t) { return t * t; }\n  return integral(x);\n}\n"
      "float b(float x, period) {\n  float nedge = 0.5 / period;\n"
      "  float integral(float t) {\n    extern float nedge;\n    return t - nedge;\n  }\n"
      "  return integral(x);\n}\n"
      "displacement d() { P += (a(s) + b(t, 2) + integral(u)) * N; }\n");
  ASSERT_TRUE(run->ok()) << run->text();
  EXPECT_EQ(errors("float f(float x) {\n  float g(float t) {\n    extern float y;\n    return t;\n"
                   "  }\n  return g(x);\n}\ndisplacement d() { P += f(s) * N; }"),
            one("3:18: extern 'y' does not name a global of displacement shaders"));
  EXPECT_EQ(errors("float f(float x) {\n  float g(float t) { return t; }\n  float g(float t) { "
                   "return t; }\n  return g(x);\n}\ndisplacement d() { P += f(s) * N; }"),
            one("3:9: redefinition of function 'g(float)' (previous definition at test.sl:2:9)"));
  // A nested function is not visible outside its parent.
  EXPECT_EQ(errors("float f(float x) {\n  float g(float t) { return t; }\n  return g(x);\n}\n"
                   "displacement d() { P += g(s) * N; }"),
            one("5:25: call to unknown function 'g'"));
}

TEST(CheckerError, RedeclaringGlobals) {
  // A parameter cannot take a global's name; a local may hide one, with a warning.
  EXPECT_EQ(errors("displacement d(float PI = 3) {}"), one("1:22: cannot redeclare constant 'PI'"));
  EXPECT_EQ(errors("displacement d(float t = 3) {}"),
            one("1:22: cannot redeclare shader global 't'"));
  auto shadow = compile("displacement d() {\n  float t = 0.5;\n  P += t * N;\n}");
  ASSERT_TRUE(shadow->ok()) << shadow->text();
  EXPECT_EQ(shadow->text(),
            "test.sl:2:9: warning: local variable 't' shadows the shader global 't' in its scope\n"
            "  float t = 0.5;\n"
            "        ^\n");
  // A name that is a global of another kind only is free.
  EXPECT_TRUE(compile("displacement d() { color Ci = 1; }")->ok());
  // User functions may reuse global names for their parameters and locals.
  EXPECT_TRUE(compile("float f(float t) { float u = t; return u; }\ndisplacement d() {}")->ok());
}

TEST(CheckerError, ParameterDefaults) {
  EXPECT_EQ(errors("displacement d(float Km) {}"),
            one("1:22: shader parameter 'Km' needs a default value"));
  EXPECT_EQ(errors("float f(float x = 1) { return x; }\ndisplacement d() {}"),
            one("1:19: function parameters cannot have default values"));
  EXPECT_EQ(errors("displacement d(float a = 1; float b = a) {}"),
            one("1:39: use of undeclared variable 'a'"));
}

TEST(CheckerError, UnknownSpaces) {
  EXPECT_EQ(errors("displacement d() { P = transform(\"wrld\", P); }"),
            one("1:34: unknown coordinate space 'wrld'; expected one of current, object, shader, "
                "world, camera"));
  EXPECT_EQ(errors("displacement d() { P = point \"raster\" (0, 0, 0); }"),
            one("1:24: unknown coordinate space 'raster'; expected one of current, object, shader, "
                "world, camera"));
  EXPECT_EQ(errors("surface s() { Ci = color \"cmyk\" (0, 0, 0); }"),
            one("1:20: unknown color space 'cmyk'; expected one of rgb, hsv, hsl"));
  EXPECT_EQ(errors("displacement d() { float f = float \"world\" 1; }"),
            one("1:30: a space name is only allowed when constructing a point, vector, normal or "
                "color"));
  EXPECT_EQ(errors("displacement d() { P = point \"world\" \"abc\"; }"),
            one("1:24: a space name needs (x, y, z), a float or a triple, not 'string'"));
  EXPECT_EQ(errors("displacement d() { P = point \"world\" (P) + vector \"object\" N; }"),
            std::vector<std::string>{});
}

TEST(CheckerError, UnknownSplineBasis) {
  EXPECT_EQ(errors("displacement d() { float f = spline(\"kochanek\", u, 0, 1, 2, 3); }"),
            one("1:37: unknown spline basis 'kochanek'; expected catmull-rom, linear, bspline, "
                "bezier, hermite"));
}

TEST(CheckerError, Tuples) {
  EXPECT_EQ(errors("displacement d() { float f = (1, 2, 3); }"),
            one("1:30: a tuple (x, y, z) needs a type here: write point(x, y, z), vector(...), "
                "normal(...) or color(...)"));
  EXPECT_EQ(errors("displacement d() { P = (1, 2); }"),
            one("1:24: a tuple needs exactly 3 components, not 2"));
  EXPECT_EQ(errors("displacement d() { P = (1, N, 2); }"),
            one("1:28: tuple components must be floats, not 'normal'"));
  EXPECT_EQ(errors("displacement d() { float f = float (1, 2, 3); }"),
            one("1:30: cannot make a 'float' from a tuple"));
}

TEST(CheckerError, BadCasts) {
  EXPECT_EQ(errors("surface s() { float f = float(Cs); }"),
            one("1:25: cannot cast 'color' to 'float'"));
  // Only an explicit cast takes a color to a spatial triple.
  EXPECT_EQ(errors("surface s() { point q = Cs; }"),
            one("1:25: cannot convert 'color' to 'point' in initialization of 'q'"));
}

TEST(Checker, AnExplicitCastTakesAColorToASpatialTripleAndBack) {
  // RenderMan compilers accept these (MOSAICdisplace.sl: vector(Nor) * 2 - vector(1)).
  EXPECT_TRUE(
      errors("surface s() { vector v = vector(Cs) * 2 - vector(1); color c = color(P); }").empty());
}

TEST(CheckerError, IlluminanceRules) {
  EXPECT_EQ(errors("displacement d() { illuminance(P) { } }"),
            one("1:20: illuminance is only allowed in surface shaders"));
  EXPECT_EQ(errors("surface s() { illuminance(P) { illuminance(P) { } } }"),
            one("1:32: illuminance blocks cannot be nested"));
  EXPECT_EQ(errors("surface s() { illuminance(P, N) { } }"),
            one("1:15: illuminance expects ([category,] position) or ([category,] position, axis, "
                "angle)"));
  EXPECT_EQ(errors("surface s() { illuminate(P) { } }"),
            one("1:15: illuminate is only allowed in light shaders"));
  EXPECT_EQ(errors("light l() { solar(P) { } }"), one("1:13: solar expects () or (axis, angle)"));
  EXPECT_EQ(errors("surface s() { illuminance(Cs) { } }"),
            one("1:27: cannot convert 'color' to 'point' in the position argument"));
}

TEST(CheckerError, SurfaceOnlyBuiltins) {
  EXPECT_EQ(errors("displacement d() { P += N * comp(diffuse(N), 0); }"),
            one("1:34: 'diffuse' can only be used in surface shaders"));
}

TEST(CheckerError, VoidValues) {
  EXPECT_EQ(errors("displacement d() { float f = setxcomp(P, 1); }"),
            one("1:30: cannot use a void value in initialization of 'f'"));
  EXPECT_EQ(errors("void g() {}\ndisplacement d() { float f = 1 + g(); }"),
            one("2:32: invalid operands to binary '+' ('float' and 'void')"));
}

TEST(CheckerError, OutputArguments) {
  EXPECT_EQ(errors("displacement d() { setxcomp(P + N, 1); }"),
            one("1:29: argument 1 of 'setxcomp' is an output and needs a variable"));
  EXPECT_EQ(errors("void g(output float y) { y = 1; }\ndisplacement d() { g(1); }"),
            one("2:22: argument 1 of 'g' is an output and needs a variable"));
  EXPECT_EQ(errors("void g(output float y) { y = 1; }\ndisplacement d() { g(u); }"),
            one("2:22: cannot assign to read-only global 'u' in displacement shaders"));
}

TEST(CheckerError, IncrementNeedsAFloatVariable) {
  EXPECT_EQ(errors("displacement d() { point q = P; q++; }"),
            one("1:34: '++' needs a float variable, 'q' is 'point'"));
}

TEST(CheckerError, Extern) {
  EXPECT_EQ(errors("displacement d() { extern color Ci; }"),
            one("1:33: extern 'Ci' does not name a global of displacement shaders"));
  EXPECT_EQ(errors("displacement d() { extern float P; }"),
            one("1:33: extern 'P' is declared 'float' but the global is 'point'"));
}

TEST(CheckerError, NoShader) {
  EXPECT_EQ(errors("float f() { return 1; }"),
            one("1:1: no shader found: expected a displacement, surface or light shader"));
  EXPECT_EQ(errors(""), one("1:1: no shader found: expected a displacement, surface or light "
                            "shader"));
}

TEST(CheckerWarning, UnusedExpressionResult) {
  auto run = compile("displacement d() { u + 1; }");
  EXPECT_TRUE(run->ok());
  ASSERT_EQ(run->diags.warning_count(), 1u);
  EXPECT_EQ(run->text(),
            "test.sl:1:20: warning: expression result unused\n"
            "displacement d() { u + 1; }\n"
            "                   ^\n");
}

TEST(CheckerWarning, AssignmentAsCondition) {
  auto run = compile("displacement d() { float x = 1; if (x = 2) P = 0; }");
  EXPECT_TRUE(run->ok());
  ASSERT_EQ(run->diags.warning_count(), 1u);
  EXPECT_EQ(run->diags.all()[0].column, 39u);
  EXPECT_EQ(run->diags.all()[0].message, "assignment used as a condition; did you mean '=='?");
}

TEST(CheckerError, SeveralErrorsInOneRun) {
  auto run = compile(R"(displacement d(float Km = 1) {
  float a = Cs;
  P += Kmm * N;
  u = 2;
  float b = u ^ v;
  break;
  P = frob(P);
}
)");
  EXPECT_FALSE(run->ok());
  EXPECT_EQ(run->errors(), (std::vector<std::string>{
                               "2:13: 'Cs' is not available in displacement shaders",
                               "3:8: use of undeclared variable 'Kmm'",
                               "4:3: cannot assign to read-only global 'u' in displacement shaders",
                               "5:15: invalid operands to binary '^' ('float' and 'float'); '^' "
                               "is the cross product of two points, vectors or normals",
                               "6:3: 'break' outside of a loop",
                               "7:7: call to unknown function 'frob'",
                           }));
}

TEST(CheckerError, OneMistakeOneMessage) {
  // An unknown name inside a larger expression is reported once, not again
  // as a type error of every operator around it.
  EXPECT_EQ(errors("displacement d() { P += normalize(N) * sin(x * 2 + 1) * 0.1; }"),
            one("1:44: use of undeclared variable 'x'"));
}

// --- arrays ---------------------------------------------------------------------

TEST(CheckerArrays, InitializersAreConvertedToTheElementType) {
  EXPECT_EQ(typed("displacement d() { point p[2] = {1, (0, 0, 1)}; }"),
            "(decl point p[2]=({}:point (convert:point 1) (point:point 0 0 1)))");
  EXPECT_EQ(typed("displacement d() { float a[2] = {u > 0, 2}; }"),
            "(decl float a[2]=({}:float (convert:float (>:bool u:float 0)) 2))");
}

TEST(CheckerArrays, AcceptsArrayPrograms) {
  auto run = compile(R"(
float total(float w[]) {
  float s = 0, i;
  for (i = 0; i < arraylength(w); i += 1) s += w[i];
  return s;
}
void fill(output float a[]; float v) { float i; for (i = 0; i < arraylength(a); i += 1) a[i] = v; }
void bump(output float x) { x += 1; }
displacement d(float w[4] = {0.1, 0.2, 0.3, 0.4}; varying point q[2] = {(0, 0, 1), 0};
               uniform string names[] = {"a", "b"}) {
  float a[3] = {1, 2, 3}, b[3];
  fill(b, 2);
  b = a;
  a[u * 3] += w[1];
  a[0]++;
  bump(a[v * 2]);
  setcomp(q[1], 0, a[2]);
  float h = spline(u, w) + spline("linear", v, a) + total(w) + total(a);
  point c = spline(u, q[0], q[1], q[0], q[1]) + spline("bezier", v, q[0], q[1], q[0], q[1]);
  P += h * normalize(N) + c * arraylength(names);
}
)");
  EXPECT_TRUE(run->ok()) << run->text();
  EXPECT_EQ(run->diags.warning_count(), 0u) << run->text();
}

TEST(CheckerArrays, ErrorsAtTheirPositions) {
  EXPECT_EQ(errors("displacement d() { float a[3]; P += a[3]; }"),
            one("1:39: array index 3 is out of bounds for 'a' (3 elements, 0 to 2)"));
  EXPECT_EQ(errors("displacement d() { float a[3]; float x = a[-1]; }"),
            one("1:44: array index -1 is out of bounds for 'a' (3 elements, 0 to 2)"));
  EXPECT_EQ(errors("displacement d() { float a[3]; float x = a[1 + 2]; }"),
            one("1:44: array index 3 is out of bounds for 'a' (3 elements, 0 to 2)"));
  EXPECT_EQ(errors("displacement d() { float a[3]; float x = a; }"),
            one("1:42: 'a' is an array ('float[3]'): use one element, a[i]"));
  EXPECT_EQ(errors("displacement d() { float x = 1; float y = x[0]; }"),
            one("1:44: 'x' is not an array (it is 'float')"));
  EXPECT_EQ(errors("displacement d() { float a[2] = {1, 2, 3}; }"),
            one("1:33: the initializer of 'a' has 3 elements; the array has 2"));
  EXPECT_EQ(
      errors("displacement d() { float n = 2; float a[n]; }"),
      one("1:41: the length of the array 'a' must be a constant whole number from 1 to 4096"));
  EXPECT_EQ(errors("displacement d() { float a[]; }"),
            one("1:26: the array 'a' needs a length: a[n], or a[] = {...}"));
  EXPECT_EQ(errors("displacement d() { float x = {1, 2}; }"),
            one("1:30: an array initializer '{...}' needs an array: 'x' is not one (declare it "
                "x[n])"));
  EXPECT_EQ(errors("displacement d() { float a[2]; point b[2]; a = b; }"),
            one("1:48: cannot assign 'point[2]' to the array 'a' ('float[2]')"));
  EXPECT_EQ(errors("displacement d() { float a[2]; a += 1; }"),
            one("1:34: '+=' cannot apply to the array 'a': assign its elements"));
  EXPECT_EQ(errors("displacement d() { float a[2]; a++; }"),
            one("1:33: '++' needs a float variable, 'a' is an array ('float[2]')"));
  EXPECT_EQ(errors("displacement d() { float a[2]; float b = a[0] + (a = a); }"),
            one("1:52: an array assignment has no value: write it as a statement"));
  EXPECT_EQ(errors("displacement d() { float a[2]; float b = a[\"x\"]; }"),
            one("1:44: cannot convert 'string' to 'float' in an array index"));
  EXPECT_EQ(errors("displacement d() { float a[2]; P += {1, 2}; }"),
            one("1:37: expected expression, found '{'"));  // {...} only initializes
  EXPECT_EQ(errors("float f(float x[3]) { return x[0]; }\n"
                   "displacement d() { float a[2]; float y = f(a); }"),
            one("2:42: no matching overload for call to 'f(float[2])'; candidates: float "
                "f(float[])"));
  EXPECT_EQ(errors("void f(float x[]) { x[0] = 1; }\ndisplacement d() { float a[2]; f(a); }"),
            one("1:21: cannot assign to parameter 'x' of function 'f': declare it 'output'"));
  EXPECT_EQ(errors("displacement d(float w[2] = {1, 2, 3}) { }"),
            one("1:29: the initializer of 'w' has 3 elements; the array has 2"));
  EXPECT_EQ(errors("displacement d(float w[2] = 1) { }"),
            one("1:29: cannot initialize the array 'w' ('float[2]') with 'float': use {...} or an "
                "array of that type"));
}

}  // namespace
}  // namespace relief::lang
