// Size and safety limits: hostile inputs get an error, never a crash.
#include <gtest/gtest.h>

#include "shaders/lang/test_support.h"

namespace relief::lang {
namespace {

using testing::compile;

std::string first_error(const testing::Run& run) {
  const Diagnostic* d = run.diags.first_error();
  return d ? std::to_string(d->line) + ":" + std::to_string(d->column) + ": " + d->message : "";
}

TEST(Limits, DeepParenthesesAreAnError) {
  std::string src =
      "displacement d() { P = " + std::string(100000, '(') + "P" + std::string(100000, ')') + "; }";
  auto run = compile(src);
  EXPECT_FALSE(run->ok());
  EXPECT_NE(first_error(*run).find("nesting too deep (limit 200)"), std::string::npos);
}

TEST(Limits, UnclosedParenthesesAreAnError) {
  auto run = compile("displacement d() { P = " + std::string(50000, '('));
  EXPECT_FALSE(run->ok());
  EXPECT_NE(first_error(*run).find("nesting too deep"), std::string::npos);
}

TEST(Limits, DeepUnaryChains) {
  auto run = compile("displacement d() { float f = " + std::string(100000, '-') + "u; }");
  EXPECT_FALSE(run->ok());
  EXPECT_NE(first_error(*run).find("nesting too deep"), std::string::npos);
  auto bangs = compile("displacement d() { float f = " + std::string(100000, '!') + "u; }");
  EXPECT_FALSE(bangs->ok());
}

TEST(Limits, DeepBlocksAndStatements) {
  auto blocks = compile("displacement d() " + std::string(100000, '{') + std::string(100000, '}'));
  EXPECT_FALSE(blocks->ok());
  EXPECT_NE(first_error(*blocks).find("nesting too deep"), std::string::npos);
  std::string ifs;
  for (int i = 0; i < 50000; ++i) ifs += "if (u) ";
  auto nested_ifs = compile("displacement d() { " + ifs + "P = P; }");
  EXPECT_FALSE(nested_ifs->ok());
  std::string elses;
  for (int i = 0; i < 50000; ++i) elses += "if (u) P = P; else ";
  EXPECT_FALSE(compile("displacement d() { " + elses + "P = P; }")->ok());
}

TEST(Limits, LongOperatorChainsAreBounded) {
  std::string chain = "u";
  for (int i = 0; i < 20000; ++i) chain += " + u";
  auto run = compile("displacement d() { float f = " + chain + "; }");
  EXPECT_FALSE(run->ok());
  EXPECT_NE(first_error(*run).find("expression nested too deeply (limit 1000)"), std::string::npos);
  // A long but legal chain is fine.
  std::string ok = "u";
  for (int i = 0; i < 500; ++i) ok += " + u";
  EXPECT_TRUE(compile("displacement d() { float f = " + ok + "; }")->ok());
}

TEST(Limits, RightNestedChains) {
  std::string ternary, assign;
  for (int i = 0; i < 50000; ++i) ternary += "u ? u : ";
  for (int i = 0; i < 50000; ++i) assign += "f = ";
  EXPECT_FALSE(compile("displacement d() { float f = " + ternary + "u; }")->ok());
  EXPECT_FALSE(compile("displacement d() { float f; " + assign + "u; }")->ok());
}

TEST(Limits, SourceSize) {
  Limits limits;
  limits.max_source_bytes = 1000;
  auto run = compile("displacement d() {}\n" + std::string(2000, ' '), stock_library(), limits);
  EXPECT_FALSE(run->ok());
  EXPECT_EQ(run->text(),
            "test.sl:1:1: error: source too large (2020 bytes, limit 1000)\n"
            "displacement d() {}\n"
            "^\n");
}

TEST(Limits, TokenCount) {
  Limits limits;
  limits.max_tokens = 500;
  std::string body;
  for (int i = 0; i < 200; ++i) body += "P = P;";
  auto run = compile("displacement d() {" + body + "}", stock_library(), limits);
  EXPECT_FALSE(run->ok());
  EXPECT_NE(first_error(*run).find("too many tokens (limit 500)"), std::string::npos);
}

TEST(Limits, IncludeFileSize) {
  Limits limits;
  limits.max_source_bytes = 100;
  VirtualFiles files = {{"big.h", std::string(200, ' ')}};
  auto run = compile("#include \"big.h\"\ndisplacement d() {}", files, limits);
  EXPECT_EQ(first_error(*run), "1:10: include file 'big.h' is too large (200 bytes, limit 100)");
}

TEST(Limits, TotalSourceSize) {
  Limits limits;
  limits.max_total_bytes = 1000;
  VirtualFiles files = {{"a.h", std::string(600, ' ')}, {"b.h", std::string(600, ' ')}};
  auto run = compile("#include \"a.h\"\n#include \"b.h\"\ndisplacement d() {}", files, limits);
  EXPECT_EQ(first_error(*run), "2:10: sources too large in total (limit 1000 bytes)");
}

TEST(Limits, LongCallChainsDoNotOverflowTheRecursionCheck) {
  // f0 -> f1 -> ... -> f2999 -> f0: a cycle found without deep recursion.
  std::string src;
  const int n = 3000;
  for (int i = 0; i < n; ++i) {
    src += "float f" + std::to_string(i) + "(float x) { return f" + std::to_string((i + 1) % n) +
           "(x); }\n";
  }
  src += "displacement d() { P += f0(u); }\n";
  auto run = compile(src);
  EXPECT_FALSE(run->ok());
  EXPECT_NE(first_error(*run).find("recursive call to 'f1'"), std::string::npos);
}

TEST(Limits, GarbageInput) {
  std::string junk;
  for (int i = 0; i < 5000; ++i) junk += static_cast<char>((i * 7919) % 256);
  auto run = compile(junk);
  EXPECT_FALSE(run->ok());
  EXPECT_TRUE(run->diags.saturated() || run->diags.has_errors());
}

}  // namespace
}  // namespace relief::lang
