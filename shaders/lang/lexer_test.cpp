// Lexer: token kinds, numbers versus the dot operator, strings, comments,
// line flags and lexical errors with their positions.
#include "shaders/lang/lexer.h"

#include <gtest/gtest.h>

namespace relief::lang {
namespace {

struct Lexed {
  SourceManager sources;
  Diagnostics diags;
  std::vector<Token> tokens;
};

std::unique_ptr<Lexed> lex(std::string_view text) {
  auto l = std::make_unique<Lexed>();
  std::uint32_t f = l->sources.add("t.sl", text);
  lex_file(l->sources, f, l->diags, l->tokens, 100000);
  return l;
}

std::vector<Tok> kinds(const Lexed& l) {
  std::vector<Tok> k;
  for (const Token& t : l.tokens) k.push_back(t.kind);
  return k;
}

TEST(Lexer, KeywordsIdentifiersAndPunctuation) {
  auto l = lex("displacement d(float Km = 1) { P += Km * N; }");
  EXPECT_EQ(kinds(*l),
            (std::vector<Tok>{Tok::kDisplacement, Tok::kIdentifier, Tok::kLParen, Tok::kFloat,
                              Tok::kIdentifier, Tok::kAssign, Tok::kNumber, Tok::kRParen,
                              Tok::kLBrace, Tok::kIdentifier, Tok::kPlusAssign, Tok::kIdentifier,
                              Tok::kStar, Tok::kIdentifier, Tok::kSemicolon, Tok::kRBrace}));
  EXPECT_FALSE(l->diags.has_errors());
}

TEST(Lexer, TwoCharacterOperators) {
  auto l = lex("== != <= >= && || += -= *= /= ++ --");
  EXPECT_EQ(kinds(*l),
            (std::vector<Tok>{Tok::kEq, Tok::kNe, Tok::kLe, Tok::kGe, Tok::kAndAnd, Tok::kOrOr,
                              Tok::kPlusAssign, Tok::kMinusAssign, Tok::kStarAssign,
                              Tok::kSlashAssign, Tok::kPlusPlus, Tok::kMinusMinus}));
}

TEST(Lexer, NumberForms) {
  auto l = lex("1 1. .5 2.25 1e-3 2.5E+2 3e2");
  ASSERT_EQ(l->tokens.size(), 7u);
  const double expect[] = {1, 1, 0.5, 2.25, 1e-3, 250, 300};
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(l->tokens[i].kind, Tok::kNumber) << i;
    EXPECT_DOUBLE_EQ(l->tokens[i].number, expect[i]) << i;
  }
  EXPECT_FALSE(l->diags.has_errors());
}

TEST(Lexer, DotBetweenNamesIsAnOperator) {
  // `P.N` is a dot product; `1.` is a number, so `1. . N` is number, dot, name.
  EXPECT_EQ(kinds(*lex("P.N")), (std::vector<Tok>{Tok::kIdentifier, Tok::kDot, Tok::kIdentifier}));
  EXPECT_EQ(kinds(*lex("1. . N")), (std::vector<Tok>{Tok::kNumber, Tok::kDot, Tok::kIdentifier}));
  EXPECT_EQ(kinds(*lex("a .b")), (std::vector<Tok>{Tok::kIdentifier, Tok::kDot, Tok::kIdentifier}));
  // An exponent needs digits: `1.e` is the number 1. followed by the name e.
  EXPECT_EQ(kinds(*lex("2 . e")), (std::vector<Tok>{Tok::kNumber, Tok::kDot, Tok::kIdentifier}));
}

TEST(Lexer, NumberSuffixIsAnError) {
  auto l = lex("x = 2f;");
  ASSERT_EQ(l->diags.error_count(), 1u);
  EXPECT_EQ(l->diags.all()[0].column, 6u);
  EXPECT_EQ(l->diags.all()[0].message, "invalid suffix 'f' on number");
}

TEST(Lexer, NumberOutOfRange) {
  auto l = lex("x = 1e999;");
  ASSERT_EQ(l->diags.error_count(), 1u);
  EXPECT_EQ(l->diags.all()[0].message, "number '1e999' is out of range");
}

TEST(Lexer, StringsDecodeEscapes) {
  auto l = lex(R"("shader" "a\"b\n")");
  ASSERT_EQ(l->tokens.size(), 2u);
  EXPECT_EQ(l->tokens[0].value, "shader");
  EXPECT_EQ(l->tokens[1].value, "a\"b\n");
}

TEST(Lexer, UnterminatedString) {
  auto l = lex("s = \"abc\nx");
  ASSERT_EQ(l->diags.error_count(), 1u);
  const Diagnostic& d = l->diags.all()[0];
  EXPECT_EQ(d.line, 1u);
  EXPECT_EQ(d.column, 5u);
  EXPECT_EQ(d.message, "missing terminating '\"' character");
}

TEST(Lexer, CommentsAreSkipped) {
  auto l = lex("a // line comment\n/* block\n comment */ b");
  ASSERT_EQ(l->tokens.size(), 2u);
  EXPECT_EQ(l->tokens[1].loc.line, 3u);
  EXPECT_EQ(l->tokens[1].loc.column, 13u);
}

TEST(Lexer, UnterminatedComment) {
  auto l = lex("a\n  /* never closed");
  ASSERT_EQ(l->diags.error_count(), 1u);
  EXPECT_EQ(l->diags.all()[0].line, 2u);
  EXPECT_EQ(l->diags.all()[0].column, 3u);
  EXPECT_EQ(l->diags.all()[0].message, "unterminated comment");
}

TEST(Lexer, UnexpectedCharacters) {
  auto l = lex("a @ b\n\x01");
  ASSERT_EQ(l->diags.error_count(), 2u);
  EXPECT_EQ(l->diags.all()[0].message, "unexpected character '@'");
  EXPECT_EQ(l->diags.all()[0].column, 3u);
  EXPECT_EQ(l->diags.all()[1].message, "unexpected character '\\x01'");
  EXPECT_EQ(kinds(*l), (std::vector<Tok>{Tok::kIdentifier, Tok::kIdentifier}));
}

TEST(Lexer, LineStartAndSpaceFlags) {
  auto l = lex("#define X 1\n  # x\ny(z)");
  ASSERT_EQ(l->tokens.size(), 10u);
  EXPECT_TRUE(l->tokens[0].line_start);     // #
  EXPECT_FALSE(l->tokens[1].line_start);    // define
  EXPECT_TRUE(l->tokens[4].line_start);     // # on line 2, after spaces
  EXPECT_TRUE(l->tokens[6].line_start);     // y
  EXPECT_FALSE(l->tokens[7].space_before);  // the ( of y(z)
  EXPECT_FALSE(l->tokens[1].space_before);  // define follows # directly
  EXPECT_TRUE(l->tokens[2].space_before);
}

TEST(Lexer, LineSpliceContinuesTheLogicalLine) {
  auto l = lex("a \\\n b\nc");
  ASSERT_EQ(l->tokens.size(), 3u);
  EXPECT_FALSE(l->tokens[1].line_start);
  EXPECT_EQ(l->tokens[1].loc.line, 2u);
  EXPECT_TRUE(l->tokens[2].line_start);
}

TEST(Lexer, TabsCountAsOneColumn) {
  auto l = lex("\t\tx");
  ASSERT_EQ(l->tokens.size(), 1u);
  EXPECT_EQ(l->tokens[0].loc.column, 3u);
}

TEST(Lexer, StopsAtTokenLimit) {
  SourceManager sources;
  Diagnostics diags;
  std::vector<Token> tokens;
  std::uint32_t f = sources.add("t.sl", "a b c d e f");
  EXPECT_FALSE(lex_file(sources, f, diags, tokens, 3));
  EXPECT_EQ(tokens.size(), 3u);
}

}  // namespace
}  // namespace relief::lang
