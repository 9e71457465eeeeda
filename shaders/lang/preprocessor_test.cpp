// Preprocessor: #include against virtual files only, object-like macros,
// conditionals, and the errors of each (with the file they happen in).
#include "shaders/lang/preprocessor.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "shaders/lang/test_support.h"

namespace relief::lang {
namespace {

using testing::compile;

struct Pre {
  SourceManager sources;
  Diagnostics diags;
  std::vector<Token> tokens;

  // Token spellings joined by spaces, without the final end of file.
  std::string text() const {
    std::string s;
    for (const Token& t : tokens) {
      if (t.kind == Tok::kEof) break;
      if (!s.empty()) s += ' ';
      s += std::string(t.text);
    }
    return s;
  }
  std::string first_error() const {
    const Diagnostic* d = diags.first_error();
    return d ? d->file + ":" + std::to_string(d->line) + ":" + std::to_string(d->column) + ": " +
                   d->message
             : "";
  }
};

std::unique_ptr<Pre> pre(std::string_view text, const VirtualFiles& files = {},
                         const Limits& limits = {}, std::string name = "main.sl") {
  auto p = std::make_unique<Pre>();
  std::uint32_t f = p->sources.add(name, text);
  p->tokens = preprocess(p->sources, f, files, p->diags, limits);
  return p;
}

TEST(Preprocessor, EndsWithEof) {
  auto p = pre("a b");
  ASSERT_EQ(p->tokens.size(), 3u);
  EXPECT_EQ(p->tokens.back().kind, Tok::kEof);
}

TEST(Preprocessor, IncludeQuotedAndAngled) {
  VirtualFiles files = {{"a.h", "x"}, {"b.h", "y"}};
  auto p = pre("#include \"a.h\"\n#include <b.h>\nz", files);
  EXPECT_EQ(p->text(), "x y z");
  EXPECT_FALSE(p->diags.has_errors());
  // Tokens remember the file they came from.
  EXPECT_EQ(p->sources.name(p->tokens[0].loc.file), "a.h");
  EXPECT_EQ(p->sources.name(p->tokens[2].loc.file), "main.sl");
}

TEST(Preprocessor, QuotedIncludeLooksBesideTheIncludingFileFirst) {
  VirtualFiles files = {{"lib/a.h", "#include \"b.h\"\n"}, {"lib/b.h", "inner"}, {"b.h", "outer"}};
  auto p = pre("#include \"lib/a.h\"\n#include \"b.h\"", files);
  EXPECT_EQ(p->text(), "inner outer");
}

TEST(Preprocessor, IncludeNotFound) {
  auto p = pre("\n#include \"missing.h\"\n");
  EXPECT_EQ(p->first_error(),
            "main.sl:2:10: cannot find include file 'missing.h' (only the stock library and files "
            "shipped with the job can be included)");
}

TEST(Preprocessor, NoFilesystemAccess) {
  // Even a path that exists on disk is not read.
  auto p = pre("#include \"/etc/hostname\"\n");
  EXPECT_TRUE(p->diags.has_errors());
}

TEST(Preprocessor, IncludeCycleIsAnError) {
  VirtualFiles files = {{"a.h", "#include \"b.h\"\n"}, {"b.h", "\n#include \"a.h\"\n"}};
  auto p = pre("#include \"a.h\"\n", files);
  EXPECT_EQ(p->first_error(), "b.h:2:10: include cycle: a.h -> b.h -> a.h");
}

TEST(Preprocessor, SelfIncludeOfTheMainFileIsACycle) {
  VirtualFiles files = {{"main.sl", "x"}};
  auto p = pre("#include \"main.sl\"\n", files);
  EXPECT_EQ(p->first_error(), "main.sl:1:10: include cycle: main.sl -> main.sl");
}

TEST(Preprocessor, IncludeGuardsAllowRepeatedIncludes) {
  VirtualFiles files = {{"g.h", "#ifndef G_H\n#define G_H\nonce\n#endif\n"}};
  auto p = pre("#include \"g.h\"\n#include \"g.h\"\nafter", files);
  EXPECT_EQ(p->text(), "once after");
  EXPECT_FALSE(p->diags.has_errors());
}

TEST(Preprocessor, PragmaOnce) {
  VirtualFiles files = {{"o.h", "#pragma once\nonce\n"}};
  auto p = pre("#include \"o.h\"\n#include <o.h>\n", files);
  EXPECT_EQ(p->text(), "once");
}

TEST(Preprocessor, IncludeDepthLimit) {
  VirtualFiles files;
  for (int i = 0; i < 40; ++i) {
    files["f" + std::to_string(i) + ".h"] = "#include \"f" + std::to_string(i + 1) + ".h\"\n";
  }
  files["f40.h"] = "end";
  Limits limits;
  limits.max_include_depth = 8;
  auto p = pre("#include \"f0.h\"\n", files, limits);
  EXPECT_EQ(p->first_error(), "f7.h:1:10: #include nested too deeply (limit 8)");
}

TEST(Preprocessor, DefineAndUndef) {
  auto p = pre("#define K 0.5\n#define TWO_K K * 2\nK TWO_K\n#undef K\nK");
  EXPECT_EQ(p->text(), "0.5 0.5 * 2 K");
  EXPECT_FALSE(p->diags.has_errors());
}

TEST(Preprocessor, MacroTokensReportAtTheUseSite) {
  auto p = pre("#define K 0.5\n  K");
  ASSERT_GE(p->tokens.size(), 2u);
  EXPECT_EQ(p->tokens[0].loc.line, 2u);
  EXPECT_EQ(p->tokens[0].loc.column, 3u);
}

TEST(Preprocessor, SelfReferentialMacrosTerminate) {
  auto p = pre("#define A A + 1\n#define B C\n#define C B\nA B");
  EXPECT_EQ(p->text(), "A + 1 B");
}

TEST(Preprocessor, ExponentialMacrosHitTheTokenLimit) {
  std::string src = "#define M0 x x\n";
  for (int i = 1; i < 40; ++i) {
    src += "#define M" + std::to_string(i) + " M" + std::to_string(i - 1) + " M" +
           std::to_string(i - 1) + "\n";
  }
  src += "M39\n";
  Limits limits;
  limits.max_tokens = 10000;
  auto p = pre(src, {}, limits);
  EXPECT_EQ(p->first_error(), "main.sl:41:1: too many tokens (limit 10000)");
  EXPECT_LE(p->tokens.size(), 10001u);
}

TEST(Preprocessor, FunctionLikeMacros) {
  auto p = pre("#define SQ(x) ((x)*(x))\n#define ADD(a, b) a + b\nSQ(1 + 2) ADD(f(1, 2), 3)");
  EXPECT_EQ(p->text(), "( ( 1 + 2 ) * ( 1 + 2 ) ) f ( 1 , 2 ) + 3");
  EXPECT_FALSE(p->diags.has_errors());
  // With a space the parenthesis belongs to the body: an object-like macro.
  EXPECT_EQ(pre("#define P0 (0)\nP0")->text(), "( 0 )");
  // The name alone is not a use; arguments may span lines.
  EXPECT_EQ(pre("#define F(x) [x]\nF + F\n(\n a\n)")->text(), "F + [ a ]");
}

TEST(Preprocessor, ArgumentsArePreExpandedAndRescanned) {
  // The classic examples of the C standard, 6.10.3.5.
  auto p = pre(
      "#define x 3\n#define f(a) f(x * (a))\n#undef x\n#define x 2\n#define g f\n#define t(a) a\n"
      "#define z z[0]\n#define h g(~\n#define m(a) a(w)\n#define w 0,1\n"
      "f(y+1) + f(f(z)) % t(t(g)(0) + t)(1);\ng(x+(3,4)-w) | h 5) & m(f)^m(m);");
  EXPECT_EQ(p->text(),
            "f ( 2 * ( y + 1 ) ) + f ( 2 * ( f ( 2 * ( z [ 0 ] ) ) ) ) % f ( 2 * ( 0 ) ) + t ( 1 ) "
            "; f ( 2 * ( 2 + ( 3 , 4 ) - 0 , 1 ) ) | f ( 2 * ( ~ 5 ) ) & f ( 2 * ( 0 , 1 ) ) ^ m "
            "( 0 , 1 ) ;");
  EXPECT_FALSE(p->diags.has_errors()) << p->diags.to_string();
}

TEST(Preprocessor, StringizeAndPaste) {
  auto p =
      pre("#define STR(x) #x\n#define XSTR(x) STR(x)\n#define CAT(a, b) a ## b\n#define V 12\n"
          "STR(a  +  \"q\") XSTR(V) CAT(foo, bar) CAT(1, 5) CAT(, x) CAT(y, ) CAT(V, 3)");
  EXPECT_EQ(p->text(), R"("a + \"q\"" "12" foobar 15 x y V3)");
  EXPECT_FALSE(p->diags.has_errors()) << p->diags.to_string();
  ASSERT_GE(p->tokens.size(), 5u);
  EXPECT_EQ(p->tokens[0].kind, Tok::kString);
  EXPECT_EQ(p->tokens[0].value, "a + \"q\"");
  EXPECT_EQ(p->tokens[3].kind, Tok::kNumber);
  EXPECT_EQ(p->tokens[3].number, 15.0);
}

TEST(Preprocessor, VariadicMacros) {
  auto p =
      pre("#define F(fmt, ...) g(fmt, __VA_ARGS__)\n#define N(...) [__VA_ARGS__]\n"
          "F(1, 2, 3) F(1) N() N(a, (b, c))");
  EXPECT_EQ(p->text(), "g ( 1 , 2 , 3 ) g ( 1 , ) [ ] [ a , ( b , c ) ]");
  EXPECT_FALSE(p->diags.has_errors()) << p->diags.to_string();
}

TEST(Preprocessor, MacroErrors) {
  EXPECT_EQ(pre("#define F(x) x\nF(1, 2)")->first_error(),
            "main.sl:2:1: macro 'F' takes 1 argument, but 2 given");
  EXPECT_EQ(pre("#define F(x, y) x\n  F(1)")->first_error(),
            "main.sl:2:3: macro 'F' takes 2 arguments, but 1 given");
  EXPECT_EQ(pre("#define F(x) x\nF(1\n")->first_error(),
            "main.sl:2:1: unterminated argument list invoking macro 'F'");
  EXPECT_EQ(pre("#define F(x) #y\n")->first_error(),
            "main.sl:1:14: '#' is not followed by a macro parameter");
  EXPECT_EQ(pre("#define F(x) ## x\n")->first_error(),
            "main.sl:1:14: '##' cannot appear at either end of a macro expansion");
  EXPECT_EQ(pre("#define F(x, x) x\n")->first_error(),
            "main.sl:1:14: duplicate macro parameter 'x'");
  EXPECT_EQ(pre("#define F(x y) x\n")->first_error(),
            "main.sl:1:13: expected ',' or ')' in macro parameters");
  EXPECT_EQ(pre("#define F(x\n")->first_error(),
            "main.sl:1:11: expected ',' or ')' in macro parameters");
  EXPECT_EQ(pre("#define C(a, b) a ## b\nC(+, /)")->first_error(),
            "main.sl:2:1: pasting '+' and '/' does not give a valid token");
  EXPECT_EQ(pre("#define defined 1\n")->first_error(),
            "main.sl:1:9: 'defined' cannot be defined as a macro");
}

TEST(Preprocessor, ExpansionKeepsTheUsersLocations) {
  // Body tokens report at the macro's use, argument tokens where they are.
  auto p = pre("#define F(x) (x + 1)\n#define G(y) F(y)\nfloat a =\n   G( b );");
  ASSERT_GE(p->tokens.size(), 8u);
  EXPECT_EQ(p->text(), "float a = ( b + 1 ) ;");
  EXPECT_EQ(p->tokens[3].loc.line, 4u);  // '(' from F's body: at G's use
  EXPECT_EQ(p->tokens[3].loc.column, 4u);
  EXPECT_EQ(p->tokens[4].loc.line, 4u);  // b: where it is written
  EXPECT_EQ(p->tokens[4].loc.column, 7u);
  auto run = compile(
      "#define filterwidth(x) max(abs(Du(x)*du) + abs(Dv(x)*dv), MINFILTWIDTH)\n"
      "displacement d() {\n  float w = filterwidth(s);\n  P += w * N;\n}\n");
  ASSERT_FALSE(run->ok());
  EXPECT_EQ(run->text(),
            "test.sl:3:13: error: use of undeclared variable 'MINFILTWIDTH'\n"
            "  float w = filterwidth(s);\n"
            "            ^\n");
}

TEST(Preprocessor, LineAndFile) {
  VirtualFiles files = {{"h.h", "__FILE__ __LINE__"}};
  auto p = pre("__LINE__\n#define L __LINE__\n\nL __FILE__\n#include \"h.h\"\n", files);
  EXPECT_EQ(p->text(), "1 4 \"main.sl\" \"h.h\" 1");
  auto q = pre("#line 100 \"user.sl\"\n__LINE__ __FILE__\n#line 7\nx __LINE__ +;\n");
  EXPECT_EQ(q->text(), "100 \"user.sl\" x 7 + ;");
  // Diagnostics follow #line, and still show the physical source line.
  auto run = compile("#line 20 \"orig.sl\"\ndisplacement d() { P += ; }\n");
  ASSERT_FALSE(run->ok());
  EXPECT_EQ(run->text(),
            "orig.sl:20:25: error: expected expression, found ';'\n"
            "displacement d() { P += ; }\n"
            "                        ^\n");
  EXPECT_EQ(pre("#line x\n")->first_error(), "main.sl:1:7: #line expects a positive line number");
}

TEST(Preprocessor, IfFullConstantExpressions) {
  auto p =
      pre("#define F(a) ((a) * 2)\n"
          "#if F(3) == 6 && (5 & 3) == 1 && (5 | 2) == 7 && (6 ^ 3) == 5 && (1 << 4) == 16\n yes1\n"
          "#endif\n"
          "#if ~0 == -1 && (32 >> 2) == 8 && (2 ? 3 : 4) == 3 && -7 % 3 == -1\n yes2\n#endif\n"
          "#if defined(F) && !defined(G) || 0\n yes3\n#elif 1\n no\n#endif\n");
  EXPECT_EQ(p->text(), "yes1 yes2 yes3");
}

TEST(Preprocessor, IncludeThroughAMacro) {
  VirtualFiles files = {{"a.h", "x"}};
  EXPECT_EQ(pre("#define H \"a.h\"\n#include H\ny", files)->text(), "x y");
}

TEST(Preprocessor, MacroRedefinitionWarns) {
  auto p = pre("#define A 1\n#define A 1\n#define A 2\n");
  EXPECT_FALSE(p->diags.has_errors());
  ASSERT_EQ(p->diags.warning_count(), 1u);
  EXPECT_EQ(p->diags.all()[0].message, "'A' macro redefined");
  EXPECT_EQ(p->diags.all()[0].line, 3u);
}

TEST(Preprocessor, Conditionals) {
  auto p =
      pre("#define A\n"
          "#ifdef A\n a\n#else\n not_a\n#endif\n"
          "#ifndef A\n not_a2\n#else\n a2\n#endif\n"
          "#ifdef B\n b\n#endif\n"
          "#ifdef B\n#ifdef A\n nested\n#endif\n#else\n else_b\n#endif\n");
  EXPECT_EQ(p->text(), "a a2 else_b");
  EXPECT_FALSE(p->diags.has_errors());
}

TEST(Preprocessor, IfExpressions) {
  auto p =
      pre("#define V 3\n"
          "#if V > 2 && defined(V)\n yes1\n#endif\n"
          "#if 0\n no\n#elif defined V && !defined W\n yes2\n#else\n no2\n#endif\n"
          "#if (1 + 2) * 2 == 6 || UNDEFINED\n yes3\n#endif\n"
          "#if V % 2 == 0\n no3\n#endif\n");
  EXPECT_EQ(p->text(), "yes1 yes2 yes3");
  EXPECT_FALSE(p->diags.has_errors());
}

TEST(Preprocessor, IfErrors) {
  EXPECT_EQ(pre("#if 1 /\n#endif\n")->first_error(), "main.sl:1:7: expected a value in #if");
  EXPECT_EQ(pre("#if 1 / 0\n#endif\n")->first_error(), "main.sl:1:7: division by zero in #if");
  EXPECT_EQ(pre("#if\n#endif\n")->first_error(), "main.sl:1:1: #if with no expression");
}

TEST(Preprocessor, SkippedBlocksIgnoreDirectives) {
  auto p = pre("#ifdef NOPE\n#include \"missing.h\"\n#bogus\n#endif\nok");
  EXPECT_EQ(p->text(), "ok");
  EXPECT_FALSE(p->diags.has_errors());
}

TEST(Preprocessor, UnterminatedConditional) {
  EXPECT_EQ(pre("x\n#ifdef A\ny\n")->first_error(),
            "main.sl:2:1: unterminated conditional directive");
}

TEST(Preprocessor, ConditionalsDoNotCrossFiles) {
  VirtualFiles files = {{"open.h", "#ifndef X\n"}};
  auto p = pre("#include \"open.h\"\n#endif\n", files);
  ASSERT_EQ(p->diags.error_count(), 2u);
  EXPECT_EQ(p->diags.all()[0].file, "open.h");
  EXPECT_EQ(p->diags.all()[0].message, "unterminated conditional directive");
  EXPECT_EQ(p->diags.all()[1].message, "#endif without #if");
}

TEST(Preprocessor, ElseWithoutIf) {
  EXPECT_EQ(pre("#else\n")->first_error(), "main.sl:1:1: #else without #if");
  EXPECT_EQ(pre("#ifdef A\n#else\n#else\n#endif\n")->first_error(),
            "main.sl:3:1: #else after #else");
}

TEST(Preprocessor, UnknownDirectiveAndError) {
  EXPECT_EQ(pre("#frobnicate\n")->first_error(),
            "main.sl:1:2: unknown preprocessing directive '#frobnicate'");
  EXPECT_EQ(pre("#error stop here\n")->first_error(), "main.sl:1:1: #error stop here");
  EXPECT_EQ(pre("#define 3 x\n")->first_error(), "main.sl:1:9: macro name must be an identifier");
  EXPECT_EQ(pre("#include relief.h\n")->first_error(),
            "main.sl:1:10: #include expects \"FILENAME\" or <FILENAME>");
}

TEST(Preprocessor, ConditionalDepthLimit) {
  std::string src;
  for (int i = 0; i < 100; ++i) src += "#ifndef X\n";
  Limits limits;
  limits.max_conditional_depth = 10;
  EXPECT_EQ(pre(src, {}, limits)->first_error(),
            "main.sl:11:1: conditional directives nested too deeply (limit 10)");
}

TEST(Preprocessor, ErrorsInIncludedFilesNameThatFile) {
  VirtualFiles files = {{"bad.h", "// helpers\nfloat broken(float x) { return x +; }\n"}};
  auto run = compile("#include \"bad.h\"\ndisplacement d() {}\n", files);
  ASSERT_FALSE(run->ok());
  EXPECT_EQ(run->text(),
            "bad.h:2:35: error: expected expression, found ';'\n"
            "float broken(float x) { return x +; }\n"
            "                                  ^\n");
}

TEST(Preprocessor, TooManyIncludes) {
  VirtualFiles files = {{"e.h", ""}};
  std::string src;
  for (int i = 0; i < 50; ++i) src += "#include \"e.h\"\n";
  Limits limits;
  limits.max_include_files = 20;
  EXPECT_EQ(pre(src, files, limits)->first_error(),
            "main.sl:21:10: too many #include directives (limit 20)");
}

// Differential test: the system's C preprocessor (GCC's cpp), where there is
// one, gives the same tokens for inputs that exercise the expansion rules.
std::string system_cpp(const std::string& text) {
  std::filesystem::path dir = std::filesystem::temp_directory_path();
  std::filesystem::path in = dir / ("relief_pp_" + std::to_string(::getpid()) + ".c");
  {
    std::ofstream f(in);
    f << text;
  }
  std::string cmd = "cpp -P -undef -nostdinc " + in.string() + " 2>/dev/null";
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    if (::pclose(p) != 0) out = "<cpp failed>";
  }
  std::filesystem::remove(in);
  // Spell cpp's output with our lexer (no preprocessing) for a like-for-like
  // comparison of tokens.
  SourceManager sources;
  Diagnostics diags;
  std::vector<Token> toks;
  lex_file(sources, sources.add("cpp.out", out), diags, toks, 1u << 20);
  std::string joined;
  for (const Token& t : toks) joined += (joined.empty() ? "" : " ") + std::string(t.text);
  return joined;
}

TEST(Preprocessor, MatchesTheSystemCpp) {
  if (std::system("cpp --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "no cpp on PATH";
  const char* cases[] = {
      // C standard 6.10.3.5, examples 3, 4 and 7 (the parts RSL can lex).
      "#define x 3\n#define f(a) f(x * (a))\n#undef x\n#define x 2\n#define g f\n"
      "#define z z[0]\n#define h g(~\n#define m(a) a(w)\n#define w 0,1\n#define t(a) a\n"
      "#define p() int\n#define q(x) x\n#define r(x,y) x ## y\n"
      "f(y+1) + f(f(z)) % t(t(g)(0) + t)(1);\ng(x+(3,4)-w) | h 5) & m(f)^m(m);\n"
      "p() i[q()] = { q(1), r(2,3), r(4,), r(,5), r(,) };\n",
      "#define str(s) # s\n#define xstr(s) str(s)\n#define INCFILE(n) vers ## n\n"
      "xstr(INCFILE(2).h) str( a   b ) xstr(x  y)\n",
      "#define hash_hash # ## #\n#define mkstr(a) # a\n#define in_between(a) mkstr(a)\n"
      "#define join(c, d) in_between(c hash_hash d)\nchar p[] = join(x, y);\n",
      "#define debug(...) f(__VA_ARGS__)\n#define showlist(...) puts(#__VA_ARGS__)\n"
      "debug(\"Flag\"); debug(x, y, z); showlist(The first, second, and third items.);\n",
      // Nesting, rescanning into the following text, self reference.
      "#define AA BB\n#define BB AA\n#define F(x) G\n#define G(y) [y]\n#define H F(0)\n"
      "AA BB F(1)(2) H(3) F(F(1))\n#define foo foo a\nfoo\n#define lp (\n#define k(x) <x>\n"
      "k lp 1)\n",
      // The filter-width macros of Advanced RenderMan, as the corpus uses them.
      "#define MINFILTWIDTH 1.0e-6\n#define filterwidth(x) max (abs(Du(x)*du) + "
      "abs(Dv(x)*dv), MINFILTWIDTH)\n#define fadeout(g,g_avg,featuresize,fwidth) \\\n"
      "        mix (g, g_avg, smoothstep(.2,.6,fwidth/featuresize))\n"
      "#define snoise(p) (2 * (float noise(p)) - 1)\n"
      "fadeout(snoise(P*filterwidth(s)), 0, 1, filterwidth(t))\n",
      "#if defined(A) || (2 * 3 == 6 && (7 & 3) == 3 && (1 << 3) == 8)\nyes\n#else\nno\n#endif\n"
      "#define V 2\n#if V == 1\none\n#elif V == 2\ntwo\n#endif\n",
  };
  for (const char* c : cases) {
    SCOPED_TRACE(c);
    auto p = pre(c);
    EXPECT_FALSE(p->diags.has_errors()) << p->diags.to_string();
    EXPECT_EQ(p->text(), system_cpp(c));
  }
}

}  // namespace
}  // namespace relief::lang
