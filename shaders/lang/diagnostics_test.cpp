// Diagnostics: the three-line rendering (contract), tabs and UTF-8 under the
// caret, structured access and the error limit.
#include "shaders/lang/diagnostics.h"

#include <gtest/gtest.h>

#include "shaders/lang/test_support.h"

namespace relief::lang {
namespace {

using testing::compile;

TEST(Diagnostics, ThreeLineRendering) {
  auto run =
      compile("displacement wave(float Km = 0.1) {\n  P += Km * N\n  N = calculatenormal(P);\n}\n");
  ASSERT_FALSE(run->ok());
  EXPECT_EQ(run->text(),
            "test.sl:2:14: error: expected ';' after expression\n"
            "  P += Km * N\n"
            "             ^\n");
}

TEST(Diagnostics, TypeErrorRendering) {
  auto run = compile("surface s() {\n    float f = Ci;\n}\n");
  EXPECT_EQ(run->text(),
            "test.sl:2:15: error: cannot convert 'color' to 'float' in initialization of 'f'\n"
            "    float f = Ci;\n"
            "              ^\n");
}

TEST(Diagnostics, UnknownFunctionRendering) {
  auto run = compile("displacement d() {\n  P += N * frob(u);\n}\n");
  EXPECT_EQ(run->text(),
            "test.sl:2:12: error: call to unknown function 'frob'\n"
            "  P += N * frob(u);\n"
            "           ^\n");
}

TEST(Diagnostics, TabsAreCopiedIntoTheCaretLine) {
  auto run = compile("displacement d() {\n\t\tP += Kx;\n}\n");
  ASSERT_EQ(run->diags.error_count(), 1u);
  const Diagnostic& d = run->diags.all()[0];
  EXPECT_EQ(d.line, 2u);
  EXPECT_EQ(d.column, 8u);  // two tabs count as two columns
  EXPECT_EQ(d.to_string(),
            "test.sl:2:8: error: use of undeclared variable 'Kx'\n"
            "\t\tP += Kx;\n"
            "\t\t     ^\n");
}

TEST(Diagnostics, MultiByteCharactersTakeOneCaretCell) {
  Diagnostic d;
  d.file = "a.sl";
  d.line = 1;
  d.column = 11;  // bytes: "/* é */ " is 9 bytes, then "x"
  d.message = "m";
  d.source_line = "/* \xc3\xa9 */  x";
  EXPECT_EQ(d.to_string(), "a.sl:1:11: error: m\n/* \xc3\xa9 */  x\n         ^\n");
}

TEST(Diagnostics, WarningsAreLabelled) {
  Diagnostic d;
  d.severity = Severity::kWarning;
  d.file = "w.sl";
  d.line = 3;
  d.column = 1;
  d.message = "careful";
  d.source_line = "x";
  EXPECT_EQ(d.to_string(), "w.sl:3:1: warning: careful\nx\n^\n");
}

TEST(Diagnostics, StructuredAccess) {
  auto run = compile("displacement d() {\n  P = Q;\n  N = R;\n}\n");
  ASSERT_EQ(run->diags.error_count(), 2u);
  const Diagnostic* first = run->diags.first_error();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->file, "test.sl");
  EXPECT_EQ(first->line, 2u);
  EXPECT_EQ(first->column, 7u);
  EXPECT_EQ(first->message, "use of undeclared variable 'Q'");
  EXPECT_EQ(first->source_line, "  P = Q;");
  EXPECT_EQ(run->diags.all()[1].line, 3u);
}

TEST(Diagnostics, ErrorLimit) {
  Diagnostics diags(3);
  SourceManager sources;
  std::uint32_t f = sources.add("x.sl", "line\n");
  for (int i = 0; i < 10; ++i) diags.error(sources, SourceLoc{f, 1, 1, 0}, "e");
  EXPECT_TRUE(diags.saturated());
  ASSERT_EQ(diags.all().size(), 4u);
  EXPECT_EQ(diags.all()[3].message, "too many errors (limit 3), stopping");
  diags.clear();
  EXPECT_FALSE(diags.has_errors());
  EXPECT_FALSE(diags.saturated());
}

TEST(Diagnostics, ManyErrorsStopTheFrontEnd) {
  std::string body;
  for (int i = 0; i < 200; ++i) body += "  P = Q" + std::to_string(i) + ";\n";
  auto run = compile("displacement d() {\n" + body + "}\n");
  EXPECT_EQ(run->diags.error_count(), 51u);
  EXPECT_TRUE(run->diags.saturated());
}

TEST(Diagnostics, ErrorAtEndOfFile) {
  auto run = compile("displacement d() {\n  P = P;");
  EXPECT_EQ(run->text(),
            "test.sl:2:9: error: expected '}' to match the '{' at line 1, found end of file\n"
            "  P = P;\n"
            "        ^\n");
}

TEST(Diagnostics, IncludedFileLocations) {
  VirtualFiles files = {{"helpers.h", "float h(float x)\n{\n    return x * Cs;\n}\n"}};
  auto run = compile("#include \"helpers.h\"\ndisplacement d() { P += h(u); }\n", files);
  EXPECT_EQ(run->text(),
            "helpers.h:3:16: error: 'Cs' is not available in displacement shaders\n"
            "    return x * Cs;\n"
            "               ^\n");
}

}  // namespace
}  // namespace relief::lang
