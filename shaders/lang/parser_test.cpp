// Parser: precedence and associativity, every statement and parameter form,
// and syntax errors with recovery.
#include "shaders/lang/parser.h"

#include <gtest/gtest.h>

#include "shaders/lang/test_support.h"

namespace relief::lang {
namespace {

using testing::parse_only;

// The unchecked tree of one expression statement.
std::string expr_tree(std::string_view expression) {
  auto p = parse_only("displacement d() { " + std::string(expression) + "; }");
  EXPECT_FALSE(p->diags.has_errors()) << p->diags.to_string();
  if (!p->program->shader || p->program->shader->body->stmts.empty()) return "<none>";
  const Stmt& s = *p->program->shader->body->stmts[0];
  return s.expr ? dump(*s.expr, false) : "<no expr>";
}

std::vector<std::string> syntax_errors(std::string_view source) {
  auto p = parse_only(source);
  std::vector<std::string> out;
  for (const Diagnostic& d : p->diags.all()) {
    if (d.severity == Severity::kError) {
      out.push_back(std::to_string(d.line) + ":" + std::to_string(d.column) + ": " + d.message);
    }
  }
  return out;
}

TEST(Parser, ArithmeticPrecedence) {
  EXPECT_EQ(expr_tree("a + b * c"), "(+ a (* b c))");
  EXPECT_EQ(expr_tree("a - b - c"), "(- (- a b) c)");
  EXPECT_EQ(expr_tree("a / b % c"), "(% (/ a b) c)");
  EXPECT_EQ(expr_tree("(a + b) * c"), "(* (+ a b) c)");
  EXPECT_EQ(expr_tree("-a * b"), "(* (neg a) b)");
  EXPECT_EQ(expr_tree("+a"), "a");
}

TEST(Parser, DotAndCrossPrecedence) {
  // `.` binds tighter than `*`; `^` sits between `*` and `+`.
  EXPECT_EQ(expr_tree("a . b * c"), "(* (. a b) c)");
  EXPECT_EQ(expr_tree("a * b . c"), "(* a (. b c))");
  EXPECT_EQ(expr_tree("a + b ^ c"), "(+ a (^ b c))");
  EXPECT_EQ(expr_tree("a * b ^ c"), "(^ (* a b) c)");
  EXPECT_EQ(expr_tree("-a . b"), "(. (neg a) b)");
  EXPECT_EQ(expr_tree("N.I"), "(. N I)");
  EXPECT_EQ(expr_tree("x = 1. . N"), "(= x (. 1 N))");
}

TEST(Parser, LogicalAndComparison) {
  EXPECT_EQ(expr_tree("a < b && c >= d || !e"), "(|| (&& (< a b) (>= c d)) (! e))");
  EXPECT_EQ(expr_tree("a == b != c"), "(!= (== a b) c)");
  EXPECT_EQ(expr_tree("a + 1 < b * 2"), "(< (+ a 1) (* b 2))");
}

TEST(Parser, TernaryAndAssignmentAreRightAssociative) {
  EXPECT_EQ(expr_tree("a ? b : c ? d : e"), "(?: a b (?: c d e))");
  EXPECT_EQ(expr_tree("a = b = c"), "(= a (= b c))");
  EXPECT_EQ(expr_tree("x += y *= 2"), "(+= x (*= y 2))");
  EXPECT_EQ(expr_tree("x = c ? 1 : 2"), "(= x (?: c 1 2))");
}

TEST(Parser, IncrementAndDecrement) {
  EXPECT_EQ(expr_tree("i++"), "(post++ i)");
  EXPECT_EQ(expr_tree("--i"), "(--pre i)");
}

TEST(Parser, CallsTuplesAndCasts) {
  EXPECT_EQ(expr_tree("f()"), "(f)");
  EXPECT_EQ(expr_tree("mix(a, b, 0.5)"), "(mix a b 0.5)");
  EXPECT_EQ(expr_tree("p = (1, 2, 3)"), "(= p (tuple 1 2 3))");
  EXPECT_EQ(expr_tree("point \"world\" (1, 2, 3)"), "(cast point \"world\" (tuple 1 2 3))");
  EXPECT_EQ(expr_tree("color(1, 0, 0)"), "(cast color (tuple 1 0 0))");
  EXPECT_EQ(expr_tree("x = float noise(P) * 2"), "(= x (* (cast float (noise P)) 2))");
  EXPECT_EQ(expr_tree("vector \"object\" 1"), "(cast vector \"object\" 1)");
}

TEST(Parser, ParametersWithEitherSeparator) {
  const char* forms[] = {
      "displacement d(float Km = 0.1; float freq = 10) {}",
      "displacement d(float Km = 0.1, float freq = 10) {}",
      "displacement d(float Km = 0.1, freq = 10) {}",
      "displacement d(float Km = 0.1; float freq = 10;) {}",
      "displacement d(float Km = 0.1, freq = 10; color c = 1, string s = \"x\") {}",
  };
  for (const char* src : forms) {
    auto p = parse_only(src);
    ASSERT_FALSE(p->diags.has_errors()) << src << "\n" << p->diags.to_string();
    const auto& params = p->program->shader->params;
    ASSERT_GE(params.size(), 2u) << src;
    EXPECT_EQ(params[0].name, "Km");
    EXPECT_EQ(params[0].type, Type::kFloat);
    EXPECT_EQ(params[1].name, "freq");
    EXPECT_EQ(params[1].type, Type::kFloat);
    EXPECT_EQ(dump(*params[1].default_value, false), "10");
  }
  auto p = parse_only(forms[4]);
  const auto& params = p->program->shader->params;
  ASSERT_EQ(params.size(), 4u);
  EXPECT_EQ(params[2].type, Type::kColor);
  EXPECT_EQ(params[3].type, Type::kString);
}

TEST(Parser, ArrayElementsAndInitializers) {
  EXPECT_EQ(expr_tree("x = a[i + 1]"), "(= x ([] a (+ i 1)))");
  EXPECT_EQ(expr_tree("a[i] += 2"), "(+= ([] a i) 2)");
  EXPECT_EQ(expr_tree("a[i]++"), "(post++ ([] a i))");
  EXPECT_EQ(expr_tree("-a[0] * b[1]"), "(* (neg ([] a 0)) ([] b 1))");
  auto p = parse_only(
      "displacement d(float w[4] = {1, 2, 3, 4,}; varying point q[] = {(0, 0, 1)}) {\n"
      "  float a[3], b = 1, c[2] = {b, 2};\n"
      "}");
  ASSERT_FALSE(p->diags.has_errors()) << p->diags.to_string();
  const auto& params = p->program->shader->params;
  ASSERT_EQ(params.size(), 2u);
  EXPECT_TRUE(params[0].is_array);
  EXPECT_EQ(dump(*params[0].array_size, false), "4");
  EXPECT_EQ(dump(*params[0].default_value, false), "({} 1 2 3 4)");
  EXPECT_TRUE(params[1].is_array);
  EXPECT_EQ(params[1].array_size, nullptr);
  EXPECT_EQ(params[1].detail, Detail::kVarying);
  EXPECT_EQ(dump(*p->program->shader->body->stmts[0], false),
            "(decl float a[3] b=1 c[2]=({} b 2))");
  EXPECT_EQ(syntax_errors("displacement d() { float a[3; }"),
            std::vector<std::string>{"1:29: expected ']', found ';'"});
  EXPECT_EQ(syntax_errors("displacement d() { float a[2] = {1, 2; }"),
            std::vector<std::string>{"1:38: expected '}', found ';'"});
}

TEST(Parser, ParameterQualifiers) {
  auto p = parse_only(
      "surface s(output varying float a = 0; uniform color c = 1; varying output point q = 0) {}");
  ASSERT_FALSE(p->diags.has_errors()) << p->diags.to_string();
  const auto& params = p->program->shader->params;
  ASSERT_EQ(params.size(), 3u);
  EXPECT_TRUE(params[0].is_output);
  EXPECT_EQ(params[0].detail, Detail::kVarying);
  EXPECT_FALSE(params[1].is_output);
  EXPECT_EQ(params[1].detail, Detail::kUniform);
  EXPECT_TRUE(params[2].is_output);
}

TEST(Parser, EveryStatementForm) {
  auto p = parse_only(R"(
float f(float x) { return x * 2; }
void g(output float y) { y = 1; return; }
surface s(float Kd = 1) {
  float a = 1, b;
  uniform color c = color(1, 0, 0);
  { a = 2; ; }
  if (a > 1) b = 1; else { b = 2; }
  while (a < 10) { a += 1; if (a > 5) break; else continue; }
  for (b = 0; b < 3; b += 1) a *= 2;
  for (float k = 0; ; k++) { break; }
  for (;;) break;
  illuminance(P, N, PI / 2) { Ci += Cl * (normalize(L) . N); }
  illuminance(P) { Ci += Cl; }
  illuminance("spec", P, N, 1) { }
  extern point P;
}
)");
  EXPECT_FALSE(p->diags.has_errors()) << p->diags.to_string();
  ASSERT_EQ(p->program->functions.size(), 2u);
  ASSERT_TRUE(p->program->shader);
  std::vector<StmtKind> kinds;
  for (const StmtPtr& s : p->program->shader->body->stmts) kinds.push_back(s->kind);
  EXPECT_EQ(kinds,
            (std::vector<StmtKind>{StmtKind::kDecl, StmtKind::kDecl, StmtKind::kBlock,
                                   StmtKind::kIf, StmtKind::kWhile, StmtKind::kFor, StmtKind::kFor,
                                   StmtKind::kFor, StmtKind::kIlluminance, StmtKind::kIlluminance,
                                   StmtKind::kIlluminance, StmtKind::kDecl}));
  const Stmt& decl = *p->program->shader->body->stmts[0];
  ASSERT_EQ(decl.declarators.size(), 2u);
  EXPECT_EQ(decl.declarators[1].name, "b");
  EXPECT_FALSE(decl.declarators[1].init);
  EXPECT_EQ(p->program->shader->body->stmts[1]->detail, Detail::kUniform);
  EXPECT_TRUE(p->program->shader->body->stmts[11]->is_extern);
}

TEST(Parser, LightStatements) {
  auto p = parse_only(
      "light l() { illuminate(P, vector(0, 0, 1), 0.5) { Cl = 1; } solar() { Cl = 1; }\n"
      "            solar(vector(0, 0, 1), 0.1) Cl = 2; illuminate(P) Cl = 0; }");
  EXPECT_FALSE(p->diags.has_errors()) << p->diags.to_string();
  std::vector<StmtKind> kinds;
  for (const StmtPtr& s : p->program->shader->body->stmts) kinds.push_back(s->kind);
  EXPECT_EQ(kinds, (std::vector<StmtKind>{StmtKind::kIlluminate, StmtKind::kSolar, StmtKind::kSolar,
                                          StmtKind::kIlluminate}));
  EXPECT_EQ(p->program->shader->body->stmts[0]->args.size(), 3u);
  EXPECT_EQ(p->program->shader->body->stmts[1]->args.size(), 0u);
}

TEST(Parser, ShaderKinds) {
  EXPECT_EQ(parse_only("surface s() {}")->program->shader->kind, ShaderKind::kSurface);
  EXPECT_EQ(parse_only("light s() {}")->program->shader->kind, ShaderKind::kLight);
  EXPECT_EQ(parse_only("displacement s() {}")->program->shader->kind, ShaderKind::kDisplacement);
}

TEST(Parser, MissingSemicolonAtEndOfLine) {
  // Reported just past the last token, and assumed, so the next line parses.
  EXPECT_EQ(syntax_errors("displacement d() {\n  float a = 1\n  float b = 2;\n}"),
            std::vector<std::string>{"2:14: expected ';' after declaration"});
  EXPECT_EQ(syntax_errors("displacement d() {\n  P = P\n}"),
            std::vector<std::string>{"2:8: expected ';' after expression"});
}

TEST(Parser, MissingSemicolonMidLine) {
  EXPECT_EQ(syntax_errors("displacement d() { float a = 1 float b; }"),
            std::vector<std::string>{"1:32: expected ';' after declaration, found 'float'"});
}

TEST(Parser, ExpectedExpression) {
  EXPECT_EQ(syntax_errors("displacement d() { P = ; }"),
            std::vector<std::string>{"1:24: expected expression, found ';'"});
  EXPECT_EQ(syntax_errors("displacement d() { P = (1 + ); }"),
            std::vector<std::string>{"1:29: expected expression, found ')'"});
}

TEST(Parser, ExpectedToken) {
  EXPECT_EQ(syntax_errors("displacement d() { if (a { } }"),
            std::vector<std::string>{"1:26: expected ')', found '{'"});
  EXPECT_EQ(syntax_errors("displacement d() { x = f(1, 2; }"),
            std::vector<std::string>{"1:30: expected ')', found ';'"});
}

TEST(Parser, UnknownTypeName) {
  EXPECT_EQ(syntax_errors("displacement d() {\n  int i = 0;\n}"),
            std::vector<std::string>{"2:3: unknown type name 'int'; types are float, point, "
                                     "vector, normal, color and string"});
}

TEST(Parser, TopLevelErrors) {
  EXPECT_EQ(syntax_errors("x = 1;"),
            std::vector<std::string>{"1:1: expected a shader or function definition, found "
                                     "identifier 'x'"});
  EXPECT_EQ(syntax_errors("float K = 1;\ndisplacement d() {}"),
            std::vector<std::string>{"1:7: variables cannot be declared outside a shader or "
                                     "function"});
  EXPECT_EQ(syntax_errors("volume v() {}"),
            std::vector<std::string>{"1:1: 'volume' shaders are not supported"});
  EXPECT_EQ(syntax_errors("float f(float x);\ndisplacement d() {}"),
            std::vector<std::string>{"1:17: function declarations without a body are not "
                                     "needed: functions can be called before their definition"});
}

TEST(Parser, OneShaderPerFile) {
  EXPECT_EQ(syntax_errors("displacement a() {}\nsurface b() {}"),
            std::vector<std::string>{"2:9: only one shader per file; 'a' is already defined at "
                                     "test.sl:1:14"});
}

TEST(Parser, UnsupportedConstructs) {
  EXPECT_EQ(syntax_errors("displacement d() { matrix m; }"),
            std::vector<std::string>{"1:20: the 'matrix' type is not supported"});
  EXPECT_EQ(syntax_errors("displacement d() { do { } while (1); }"),
            std::vector<std::string>{"1:20: 'do' loops are not supported; use 'while'"});
  EXPECT_EQ(syntax_errors("displacement d() { output float a; }"),
            std::vector<std::string>{"1:20: 'output' is only allowed on parameters"});
  EXPECT_EQ(syntax_errors("displacement d() { else x = 1; }"),
            std::vector<std::string>{"1:20: 'else' without a previous 'if'"});
  EXPECT_EQ(syntax_errors("displacement d() { while (1) { break 2; } }"),
            std::vector<std::string>{"1:38: 'break n' and 'continue n' are not supported"});
}

TEST(Parser, BadParameterLists) {
  EXPECT_EQ(syntax_errors("displacement d(Km = 1) {}"),
            std::vector<std::string>{"1:16: expected a parameter type, found identifier 'Km'"});
  EXPECT_EQ(syntax_errors("displacement d(float Km = 1 float f = 2) {}"),
            std::vector<std::string>{"1:29: expected ',', ';' or ')' in the parameter list, found "
                                     "'float'"});
  EXPECT_EQ(syntax_errors("displacement d(void x) {}"),
            std::vector<std::string>{"1:16: parameters cannot have type 'void'"});
}

TEST(Parser, UnclosedBlock) {
  EXPECT_EQ(syntax_errors("displacement d() {\n  P = P;\n"),
            std::vector<std::string>{"3:1: expected '}' to match the '{' at line 1, found end of "
                                     "file"});
}

TEST(Parser, RecoversAndReportsSeveralErrors) {
  auto errors = syntax_errors(R"(displacement d() {
  float a = ;
  P = P + * 2;
  if (a) { N = ; }
  a = 1;
}
surface s( {
}
float f(float x) { return x +; }
)");
  EXPECT_EQ(errors, (std::vector<std::string>{
                        "2:13: expected expression, found ';'",
                        "3:11: expected expression, found '*'",
                        "4:16: expected expression, found ';'",
                        "7:12: expected a parameter type, found '{'",
                        "9:30: expected expression, found ';'",
                    }));
}

TEST(Parser, RecoveryKeepsGoodStatements) {
  auto p = parse_only("displacement d() { float a = ; float b = 2; P += b; }");
  EXPECT_EQ(p->diags.error_count(), 1u);
  ASSERT_TRUE(p->program->shader);
  EXPECT_EQ(p->program->shader->body->stmts.size(), 2u);
}

}  // namespace
}  // namespace relief::lang
