// Preprocessor: #include against virtual files only, object-like macros,
// conditionals, and the errors of each (with the file they happen in).
#include "shaders/lang/preprocessor.h"

#include <gtest/gtest.h>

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

TEST(Preprocessor, FunctionLikeMacrosAreRejected) {
  auto p = pre("#define SQ(x) x*x\n");
  EXPECT_EQ(p->first_error(), "main.sl:1:11: function-like macros are not supported");
  // With a space the parenthesis belongs to the body: an object-like macro.
  EXPECT_FALSE(pre("#define P0 (0)\n")->diags.has_errors());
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

}  // namespace
}  // namespace relief::lang
