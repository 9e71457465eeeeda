// Lexer: one pass over a file's bytes.
#include "shaders/lang/lexer.h"

#include <array>
#include <charconv>
#include <cstdio>
#include <utility>

namespace relief::lang {
namespace {

struct Keyword {
  std::string_view text;
  Tok kind;
};

constexpr std::array kKeywords = {
    Keyword{"float", Tok::kFloat},
    Keyword{"point", Tok::kPoint},
    Keyword{"vector", Tok::kVector},
    Keyword{"normal", Tok::kNormal},
    Keyword{"color", Tok::kColor},
    Keyword{"string", Tok::kString_},
    Keyword{"matrix", Tok::kMatrix},
    Keyword{"void", Tok::kVoid},
    Keyword{"uniform", Tok::kUniform},
    Keyword{"varying", Tok::kVarying},
    Keyword{"output", Tok::kOutput},
    Keyword{"extern", Tok::kExtern},
    Keyword{"if", Tok::kIf},
    Keyword{"else", Tok::kElse},
    Keyword{"for", Tok::kFor},
    Keyword{"while", Tok::kWhile},
    Keyword{"do", Tok::kDo},
    Keyword{"break", Tok::kBreak},
    Keyword{"continue", Tok::kContinue},
    Keyword{"return", Tok::kReturn},
    Keyword{"illuminance", Tok::kIlluminance},
    Keyword{"illuminate", Tok::kIlluminate},
    Keyword{"solar", Tok::kSolar},
    Keyword{"displacement", Tok::kDisplacement},
    Keyword{"surface", Tok::kSurface},
    Keyword{"light", Tok::kLight},
    Keyword{"volume", Tok::kVolume},
    Keyword{"imager", Tok::kImager},
};

struct Operator {
  std::string_view text;
  Tok kind;
};

// Two-character operators come first, so that the longest match wins.
constexpr std::array kOperators = {
    Operator{"+=", Tok::kPlusAssign},  Operator{"++", Tok::kPlusPlus},
    Operator{"-=", Tok::kMinusAssign}, Operator{"--", Tok::kMinusMinus},
    Operator{"*=", Tok::kStarAssign},  Operator{"/=", Tok::kSlashAssign},
    Operator{"!=", Tok::kNe},          Operator{"==", Tok::kEq},
    Operator{"<=", Tok::kLe},          Operator{">=", Tok::kGe},
    Operator{"&&", Tok::kAndAnd},      Operator{"||", Tok::kOrOr},
    Operator{"##", Tok::kHashHash},    Operator{"<<", Tok::kShl},
    Operator{">>", Tok::kShr},         Operator{"&", Tok::kAmp},
    Operator{"|", Tok::kPipe},         Operator{"~", Tok::kTilde},
    Operator{"(", Tok::kLParen},       Operator{")", Tok::kRParen},
    Operator{"{", Tok::kLBrace},       Operator{"}", Tok::kRBrace},
    Operator{"[", Tok::kLBracket},     Operator{"]", Tok::kRBracket},
    Operator{";", Tok::kSemicolon},    Operator{",", Tok::kComma},
    Operator{".", Tok::kDot},          Operator{"?", Tok::kQuestion},
    Operator{":", Tok::kColon},        Operator{"^", Tok::kCaret},
    Operator{"%", Tok::kPercent},      Operator{"#", Tok::kHash},
    Operator{"+", Tok::kPlus},         Operator{"-", Tok::kMinus},
    Operator{"*", Tok::kStar},         Operator{"/", Tok::kSlash},
    Operator{"!", Tok::kBang},         Operator{"=", Tok::kAssign},
    Operator{"<", Tok::kLt},           Operator{">", Tok::kGt},
};

bool is_ident_start(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_ident_char(char c) { return is_ident_start(c) || is_digit(c); }

std::string describe_char(char c) {
  auto u = static_cast<unsigned char>(c);
  if (u >= 0x21 && u < 0x7f) return std::string("'") + c + "'";
  char buf[16];
  std::snprintf(buf, sizeof buf, "'\\x%02x'", u);
  return buf;
}

class Lexer {
 public:
  Lexer(const SourceManager& sources, std::uint32_t file, Diagnostics& diags,
        std::vector<Token>& out, std::size_t max_tokens)
      : sources_(sources),
        file_(file),
        text_(sources.text(file)),
        diags_(diags),
        out_(out),
        max_tokens_(max_tokens) {}

  bool run() {
    while (true) {
      skip_space();
      if (pos_ >= text_.size()) return true;
      if (diags_.saturated()) return true;
      if (out_.size() >= max_tokens_) return false;
      lex_token();
    }
  }

 private:
  SourceLoc loc_at(std::size_t offset) const {
    return SourceLoc{file_, line_, static_cast<std::uint32_t>(offset - line_begin_ + 1),
                     static_cast<std::uint32_t>(offset)};
  }
  void error(std::size_t offset, std::string message) {
    diags_.error(sources_, loc_at(offset), std::move(message));
  }
  char peek(std::size_t ahead = 0) const {
    return pos_ + ahead < text_.size() ? text_[pos_ + ahead] : '\0';
  }
  void newline() {
    ++line_;
    line_begin_ = pos_;
  }

  void skip_space() {
    while (pos_ < text_.size()) {
      char c = text_[pos_];
      if (c == '\n') {
        ++pos_;
        newline();
        at_line_start_ = true;
        space_ = true;
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++pos_;
        space_ = true;
      } else if (c == '\\' && (peek(1) == '\n' || (peek(1) == '\r' && peek(2) == '\n'))) {
        // Line splice: the logical line goes on.
        pos_ += peek(1) == '\n' ? 2 : 3;
        newline();
        space_ = true;
      } else if (c == '/' && peek(1) == '/') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
        space_ = true;
      } else if (c == '/' && peek(1) == '*') {
        skip_block_comment();
      } else {
        return;
      }
    }
  }

  // /* ... */, which may span lines; unterminated, it runs to the end.
  void skip_block_comment() {
    std::size_t start = pos_;
    SourceLoc start_loc = loc_at(start);
    pos_ += 2;
    bool closed = false;
    while (pos_ < text_.size()) {
      if (text_[pos_] == '*' && peek(1) == '/') {
        pos_ += 2;
        closed = true;
        break;
      }
      if (text_[pos_] == '\n') {
        ++pos_;
        newline();
        at_line_start_ = true;
      } else {
        ++pos_;
      }
    }
    if (!closed) diags_.error(sources_, start_loc, "unterminated comment");
    space_ = true;
  }

  Token& push(Tok kind, std::size_t start) {
    Token t;
    t.kind = kind;
    t.text = text_.substr(start, pos_ - start);
    t.loc = loc_at(start);
    t.line_start = at_line_start_;
    t.space_before = space_;
    at_line_start_ = false;
    space_ = false;
    out_.push_back(std::move(t));
    return out_.back();
  }

  void lex_token() {
    std::size_t start = pos_;
    char c = text_[pos_];
    if (is_ident_start(c)) return lex_word(start);
    if (is_digit(c) || (c == '.' && is_digit(peek(1)))) return lex_number(start);
    if (c == '"') return lex_string(start);
    if (lex_operator(start)) return;
    ++pos_;
    if (c == '\\') {
      error(start, "stray '\\' in program");
    } else {
      error(start, "unexpected character " + describe_char(c));
    }
    space_ = true;
  }

  void lex_word(std::size_t start) {
    while (pos_ < text_.size() && is_ident_char(text_[pos_])) ++pos_;
    std::string_view word = text_.substr(start, pos_ - start);
    Tok kind = Tok::kIdentifier;
    for (const Keyword& k : kKeywords) {
      if (k.text == word) kind = k.kind;
    }
    push(kind, start);
  }

  /// Punctuation and operators, longest match first; false when none starts here.
  bool lex_operator(std::size_t start) {
    for (const Operator& o : kOperators) {
      if (text_.substr(pos_, o.text.size()) != o.text) continue;
      pos_ += o.text.size();
      push(o.kind, start);
      return true;
    }
    return false;
  }

  void lex_number(std::size_t start) {
    while (is_digit(peek())) ++pos_;
    if (peek() == '.') {
      ++pos_;
      while (is_digit(peek())) ++pos_;
    }
    if (peek() == 'e' || peek() == 'E') {
      std::size_t k = 1;
      if (peek(k) == '+' || peek(k) == '-') ++k;
      if (is_digit(peek(k))) {
        pos_ += k;
        while (is_digit(peek())) ++pos_;
      }
    }
    std::string_view digits = text_.substr(start, pos_ - start);
    double value = 0.0;
    auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec == std::errc::result_out_of_range) {
      error(start, "number '" + std::string(digits) + "' is out of range");
    } else if (ec != std::errc() || ptr != digits.data() + digits.size()) {
      error(start, "malformed number '" + std::string(digits) + "'");
    }
    if (is_ident_start(peek())) {
      std::size_t suffix = pos_;
      while (is_ident_char(peek())) ++pos_;
      error(suffix,
            "invalid suffix '" + std::string(text_.substr(suffix, pos_ - suffix)) + "' on number");
    }
    Token& t = push(Tok::kNumber, start);
    t.number = value;
  }

  void lex_string(std::size_t start) {
    ++pos_;  // opening quote
    std::string value;
    bool closed = false;
    while (pos_ < text_.size()) {
      char c = text_[pos_];
      if (c == '"') {
        ++pos_;
        closed = true;
        break;
      }
      if (c == '\n') break;
      if (c == '\\' && pos_ + 1 < text_.size() && text_[pos_ + 1] != '\n') {
        char e = text_[pos_ + 1];
        pos_ += 2;
        switch (e) {
          case 'n':
            value += '\n';
            break;
          case 't':
            value += '\t';
            break;
          case 'r':
            value += '\r';
            break;
          case '0':
            value += '\0';
            break;
          default:
            value += e;
            break;
        }
        continue;
      }
      value += c;
      ++pos_;
    }
    if (!closed) error(start, "missing terminating '\"' character");
    Token& t = push(Tok::kString, start);
    t.value = std::move(value);
  }

  const SourceManager& sources_;
  std::uint32_t file_;
  std::string_view text_;
  Diagnostics& diags_;
  std::vector<Token>& out_;
  std::size_t max_tokens_;
  std::size_t pos_ = 0;
  std::uint32_t line_ = 1;
  std::size_t line_begin_ = 0;
  bool at_line_start_ = true;
  bool space_ = false;
};

}  // namespace

std::string_view tok_name(Tok kind) {
  switch (kind) {
    case Tok::kEof:
      return "end of file";
    case Tok::kIdentifier:
      return "identifier";
    case Tok::kNumber:
      return "number";
    case Tok::kString:
      return "string literal";
    case Tok::kFloat:
      return "'float'";
    case Tok::kPoint:
      return "'point'";
    case Tok::kVector:
      return "'vector'";
    case Tok::kNormal:
      return "'normal'";
    case Tok::kColor:
      return "'color'";
    case Tok::kString_:
      return "'string'";
    case Tok::kMatrix:
      return "'matrix'";
    case Tok::kVoid:
      return "'void'";
    case Tok::kUniform:
      return "'uniform'";
    case Tok::kVarying:
      return "'varying'";
    case Tok::kOutput:
      return "'output'";
    case Tok::kExtern:
      return "'extern'";
    case Tok::kIf:
      return "'if'";
    case Tok::kElse:
      return "'else'";
    case Tok::kFor:
      return "'for'";
    case Tok::kWhile:
      return "'while'";
    case Tok::kDo:
      return "'do'";
    case Tok::kBreak:
      return "'break'";
    case Tok::kContinue:
      return "'continue'";
    case Tok::kReturn:
      return "'return'";
    case Tok::kIlluminance:
      return "'illuminance'";
    case Tok::kIlluminate:
      return "'illuminate'";
    case Tok::kSolar:
      return "'solar'";
    case Tok::kDisplacement:
      return "'displacement'";
    case Tok::kSurface:
      return "'surface'";
    case Tok::kLight:
      return "'light'";
    case Tok::kVolume:
      return "'volume'";
    case Tok::kImager:
      return "'imager'";
    case Tok::kLParen:
      return "'('";
    case Tok::kRParen:
      return "')'";
    case Tok::kLBrace:
      return "'{'";
    case Tok::kRBrace:
      return "'}'";
    case Tok::kLBracket:
      return "'['";
    case Tok::kRBracket:
      return "']'";
    case Tok::kSemicolon:
      return "';'";
    case Tok::kComma:
      return "','";
    case Tok::kDot:
      return "'.'";
    case Tok::kQuestion:
      return "'?'";
    case Tok::kColon:
      return "':'";
    case Tok::kPlus:
      return "'+'";
    case Tok::kMinus:
      return "'-'";
    case Tok::kStar:
      return "'*'";
    case Tok::kSlash:
      return "'/'";
    case Tok::kPercent:
      return "'%'";
    case Tok::kCaret:
      return "'^'";
    case Tok::kBang:
      return "'!'";
    case Tok::kAssign:
      return "'='";
    case Tok::kEq:
      return "'=='";
    case Tok::kNe:
      return "'!='";
    case Tok::kLt:
      return "'<'";
    case Tok::kLe:
      return "'<='";
    case Tok::kGt:
      return "'>'";
    case Tok::kGe:
      return "'>='";
    case Tok::kAndAnd:
      return "'&&'";
    case Tok::kOrOr:
      return "'||'";
    case Tok::kPlusAssign:
      return "'+='";
    case Tok::kMinusAssign:
      return "'-='";
    case Tok::kStarAssign:
      return "'*='";
    case Tok::kSlashAssign:
      return "'/='";
    case Tok::kPlusPlus:
      return "'++'";
    case Tok::kMinusMinus:
      return "'--'";
    case Tok::kHash:
      return "'#'";
    case Tok::kHashHash:
      return "'##'";
    case Tok::kAmp:
      return "'&'";
    case Tok::kPipe:
      return "'|'";
    case Tok::kTilde:
      return "'~'";
    case Tok::kShl:
      return "'<<'";
    case Tok::kShr:
      return "'>>'";
  }
  return "token";
}

bool lex_file(const SourceManager& sources, std::uint32_t file, Diagnostics& diags,
              std::vector<Token>& out, std::size_t max_tokens) {
  return Lexer(sources, file, diags, out, max_tokens).run();
}

}  // namespace relief::lang
