// Lexer for the shading language: turns one file's text into tokens. Comments
// and whitespace are dropped; each token records whether it starts a line (for
// preprocessor directives) and whether whitespace precedes it.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "shaders/lang/diagnostics.h"
#include "shaders/lang/source.h"

namespace relief::lang {

enum class Tok : std::uint8_t {
  kEof,
  kIdentifier,
  kNumber,
  kString,
  // keywords
  kFloat,
  kPoint,
  kVector,
  kNormal,
  kColor,
  kString_,  // the type keyword `string`
  kMatrix,
  kVoid,
  kUniform,
  kVarying,
  kOutput,
  kExtern,
  kIf,
  kElse,
  kFor,
  kWhile,
  kDo,
  kBreak,
  kContinue,
  kReturn,
  kIlluminance,
  kIlluminate,
  kSolar,
  kDisplacement,
  kSurface,
  kLight,
  kVolume,
  kImager,
  // punctuation
  kLParen,
  kRParen,
  kLBrace,
  kRBrace,
  kLBracket,
  kRBracket,
  kSemicolon,
  kComma,
  kDot,
  kQuestion,
  kColon,
  kPlus,
  kMinus,
  kStar,
  kSlash,
  kPercent,
  kCaret,
  kBang,
  kAssign,
  kEq,
  kNe,
  kLt,
  kLe,
  kGt,
  kGe,
  kAndAnd,
  kOrOr,
  kPlusAssign,
  kMinusAssign,
  kStarAssign,
  kSlashAssign,
  kPlusPlus,
  kMinusMinus,
  kHash,
  // preprocessor-only: `##` in macro bodies, and the bitwise operators of #if
  kHashHash,
  kAmp,
  kPipe,
  kTilde,
  kShl,
  kShr,
};

/// How a token is spelled in messages, e.g. "'+'" or "identifier".
std::string_view tok_name(Tok kind);

struct Token {
  Tok kind = Tok::kEof;
  std::string_view text;  ///< spelling in the source (string tokens: with quotes)
  std::string value;      ///< string literal contents, escapes decoded
  double number = 0.0;    ///< value of a number token
  SourceLoc loc;
  bool line_start = false;    ///< first token on its (logical) line
  bool space_before = false;  ///< whitespace or a comment precedes it
};

/// Lexes file `file` of `sources`, appending to `out` (no kEof appended).
/// Reports lexical errors to `diags` and keeps going. Returns false if it had
/// to stop early because `out` reached `max_tokens`.
bool lex_file(const SourceManager& sources, std::uint32_t file, Diagnostics& diags,
              std::vector<Token>& out, std::size_t max_tokens);

}  // namespace relief::lang
