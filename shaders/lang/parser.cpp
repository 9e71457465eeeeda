// Recursive-descent parser. Binary operator precedence, loosest first:
//   = += -= *= /=  (right)   ?: (right)   ||   &&   == !=   < <= > >=
//   + -   ^   * / %   .   unary (- ! + ++ -- casts)   postfix (++ --)
// `.` (dot) binds tighter than `*`, and `^` (cross) looser than `*`, as in
// the RenderMan shading language grammar.
#include "shaders/lang/parser.h"

#include <algorithm>
#include <optional>
#include <string>

namespace relief::lang {
namespace {

// Thrown after a syntax error has been reported: unwind to a recovery point.
struct ParseError {};
// Thrown when a hard limit is hit: stop parsing altogether.
struct Fatal {};

bool is_type_keyword(Tok k) {
  switch (k) {
    case Tok::kFloat:
    case Tok::kPoint:
    case Tok::kVector:
    case Tok::kNormal:
    case Tok::kColor:
    case Tok::kString_:
    case Tok::kMatrix:
      return true;
    default:
      return false;
  }
}

bool is_qualifier(Tok k) { return k == Tok::kUniform || k == Tok::kVarying || k == Tok::kOutput; }

bool is_shader_kind(Tok k) {
  return k == Tok::kDisplacement || k == Tok::kSurface || k == Tok::kLight || k == Tok::kVolume ||
         k == Tok::kImager;
}

class Parser {
 public:
  Parser(const std::vector<Token>& tokens, const SourceManager& sources, Diagnostics& diags,
         const Limits& limits)
      : toks_(tokens), sources_(sources), diags_(diags), limits_(limits) {}

  std::unique_ptr<Program> run() {
    program_ = std::make_unique<Program>();
    try {
      while (!at(Tok::kEof)) {
        try {
          top_level();
        } catch (const ParseError&) {
          if (diags_.saturated()) throw Fatal{};
          sync_top_level();
        }
      }
    } catch (const Fatal&) {
    }
    return std::move(program_);
  }

 private:
  // --- token access ---------------------------------------------------------

  const Token& cur() const { return toks_[pos_]; }
  const Token& peek(std::size_t n = 1) const { return toks_[std::min(pos_ + n, toks_.size() - 1)]; }
  bool at(Tok k) const { return cur().kind == k; }
  const Token& advance() {
    const Token& t = toks_[pos_];
    if (pos_ + 1 < toks_.size()) ++pos_;
    return t;
  }
  bool accept(Tok k) {
    if (!at(k)) return false;
    advance();
    return true;
  }

  static std::string describe(const Token& t) {
    switch (t.kind) {
      case Tok::kIdentifier:
        return "identifier '" + std::string(t.text) + "'";
      case Tok::kNumber:
        return "number '" + std::string(t.text) + "'";
      case Tok::kString:
        return "string literal " + std::string(t.text);
      default:
        return std::string(tok_name(t.kind));
    }
  }

  void error(SourceLoc loc, std::string message) {
    diags_.error(sources_, loc, std::move(message));
    if (diags_.saturated()) throw Fatal{};
  }
  [[noreturn]] void fail(SourceLoc loc, std::string message) {
    error(loc, std::move(message));
    throw ParseError{};
  }
  [[noreturn]] void fail_expected(std::string_view what) {
    fail(cur().loc, "expected " + std::string(what) + ", found " + describe(cur()));
  }
  const Token& expect(Tok k) {
    if (!at(k)) fail_expected(tok_name(k));
    return advance();
  }

  // Just past the previous token: where a missing ';' belongs.
  SourceLoc after_previous() const {
    if (pos_ == 0) return cur().loc;
    const Token& prev = toks_[pos_ - 1];
    SourceLoc loc = prev.loc;
    if (prev.loc.offset + prev.text.size() <= sources_.text(prev.loc.file).size() &&
        sources_.text(prev.loc.file).substr(prev.loc.offset, prev.text.size()) == prev.text) {
      loc.column += static_cast<std::uint32_t>(prev.text.size());
      loc.offset += static_cast<std::uint32_t>(prev.text.size());
    }
    return loc;
  }

  // A missing ';' at the end of a line is reported and then assumed, so the
  // next line still parses; anywhere else it is a plain syntax error.
  void expect_semicolon(std::string_view after) {
    if (accept(Tok::kSemicolon)) return;
    bool new_line = pos_ > 0 && (cur().line_start || at(Tok::kRBrace) || at(Tok::kEof));
    if (new_line) {
      error(after_previous(), "expected ';' after " + std::string(after));
      return;
    }
    fail(cur().loc, "expected ';' after " + std::string(after) + ", found " + describe(cur()));
  }

  struct DepthGuard {
    DepthGuard(Parser& p, SourceLoc loc) : parser(p) {
      if (++parser.depth_ > parser.limits_.max_nesting) {
        parser.error(loc,
                     "nesting too deep (limit " + std::to_string(parser.limits_.max_nesting) + ")");
        throw Fatal{};
      }
    }
    ~DepthGuard() { --parser.depth_; }
    DepthGuard(const DepthGuard&) = delete;
    DepthGuard& operator=(const DepthGuard&) = delete;
    Parser& parser;
  };

  // --- recovery -------------------------------------------------------------

  // Skips to just past the next ';' or to (not past) the next '}' of the
  // enclosing block; braces opened while skipping are skipped whole.
  void sync_statement() {
    int depth = 0;
    while (!at(Tok::kEof)) {
      if (at(Tok::kSemicolon) && depth == 0) {
        advance();
        return;
      }
      if (at(Tok::kLBrace)) ++depth;
      if (at(Tok::kRBrace)) {
        if (depth == 0) return;
        if (--depth == 0) {
          advance();
          return;
        }
      }
      advance();
    }
  }

  // Skips to the start of the next top-level definition.
  void sync_top_level() {
    int depth = 0;
    std::size_t start = pos_;
    while (!at(Tok::kEof)) {
      if (depth == 0 && pos_ != start && cur().line_start &&
          (is_shader_kind(cur().kind) || is_type_keyword(cur().kind) || at(Tok::kVoid))) {
        return;
      }
      if (at(Tok::kLBrace)) ++depth;
      if (at(Tok::kRBrace) && depth > 0 && --depth == 0) {
        advance();
        return;
      }
      advance();
    }
  }

  // --- expressions ----------------------------------------------------------

  ExprPtr make(ExprKind kind, SourceLoc loc) {
    auto e = std::make_unique<Expr>();
    e->kind = kind;
    e->loc = loc;
    return e;
  }
  // Computes the subtree height; a tree too tall for the later recursive
  // passes is an error here, not a stack overflow there.
  ExprPtr finish(ExprPtr e) {
    int d = 0;
    for (const ExprPtr& o : e->operands) d = std::max(d, o->depth);
    e->depth = d + 1;
    if (e->depth > limits_.max_expr_depth) {
      error(e->loc,
            "expression nested too deeply (limit " + std::to_string(limits_.max_expr_depth) + ")");
      throw Fatal{};
    }
    return e;
  }

  ExprPtr expression() { return assignment(); }

  ExprPtr assignment() {
    ExprPtr lhs = ternary();
    AssignOp op;
    switch (cur().kind) {
      case Tok::kAssign:
        op = AssignOp::kAssign;
        break;
      case Tok::kPlusAssign:
        op = AssignOp::kAdd;
        break;
      case Tok::kMinusAssign:
        op = AssignOp::kSub;
        break;
      case Tok::kStarAssign:
        op = AssignOp::kMul;
        break;
      case Tok::kSlashAssign:
        op = AssignOp::kDiv;
        break;
      default:
        return lhs;
    }
    const Token& op_tok = advance();
    DepthGuard guard(*this, op_tok.loc);
    ExprPtr e = make(ExprKind::kAssign, op_tok.loc);
    e->assign_op = op;
    e->operands.push_back(std::move(lhs));
    e->operands.push_back(assignment());
    return finish(std::move(e));
  }

  ExprPtr ternary() {
    ExprPtr cond = binary(0);
    if (!at(Tok::kQuestion)) return cond;
    const Token& q = advance();
    DepthGuard guard(*this, q.loc);
    ExprPtr e = make(ExprKind::kTernary, q.loc);
    e->operands.push_back(std::move(cond));
    e->operands.push_back(assignment());
    expect(Tok::kColon);
    e->operands.push_back(ternary());
    return finish(std::move(e));
  }

  static int binary_level(Tok k, BinaryOp& op) {
    switch (k) {
      case Tok::kOrOr:
        op = BinaryOp::kOr;
        return 0;
      case Tok::kAndAnd:
        op = BinaryOp::kAnd;
        return 1;
      case Tok::kEq:
        op = BinaryOp::kEq;
        return 2;
      case Tok::kNe:
        op = BinaryOp::kNe;
        return 2;
      case Tok::kLt:
        op = BinaryOp::kLt;
        return 3;
      case Tok::kLe:
        op = BinaryOp::kLe;
        return 3;
      case Tok::kGt:
        op = BinaryOp::kGt;
        return 3;
      case Tok::kGe:
        op = BinaryOp::kGe;
        return 3;
      case Tok::kPlus:
        op = BinaryOp::kAdd;
        return 4;
      case Tok::kMinus:
        op = BinaryOp::kSub;
        return 4;
      case Tok::kCaret:
        op = BinaryOp::kCross;
        return 5;
      case Tok::kStar:
        op = BinaryOp::kMul;
        return 6;
      case Tok::kSlash:
        op = BinaryOp::kDiv;
        return 6;
      case Tok::kPercent:
        op = BinaryOp::kMod;
        return 6;
      case Tok::kDot:
        op = BinaryOp::kDot;
        return 7;
      default:
        return -1;
    }
  }
  static constexpr int kLevels = 8;

  ExprPtr binary(int level) {
    if (level == kLevels) return unary();
    ExprPtr lhs = binary(level + 1);
    while (true) {
      BinaryOp op = BinaryOp::kAdd;
      if (binary_level(cur().kind, op) != level) return lhs;
      const Token& op_tok = advance();
      ExprPtr e = make(ExprKind::kBinary, op_tok.loc);
      e->binary_op = op;
      e->operands.push_back(std::move(lhs));
      e->operands.push_back(binary(level + 1));
      lhs = finish(std::move(e));
    }
  }

  std::optional<Type> type_from(Tok k, SourceLoc loc) {
    switch (k) {
      case Tok::kFloat:
        return Type::kFloat;
      case Tok::kPoint:
        return Type::kPoint;
      case Tok::kVector:
        return Type::kVector;
      case Tok::kNormal:
        return Type::kNormal;
      case Tok::kColor:
        return Type::kColor;
      case Tok::kString_:
        return Type::kString;
      case Tok::kMatrix:
        fail(loc, "the 'matrix' type is not supported");
      default:
        return std::nullopt;
    }
  }

  ExprPtr unary() {
    DepthGuard guard(*this, cur().loc);
    const Token& t = cur();
    switch (t.kind) {
      case Tok::kMinus:
      case Tok::kBang: {
        advance();
        ExprPtr e = make(ExprKind::kUnary, t.loc);
        e->unary_op = t.kind == Tok::kMinus ? UnaryOp::kNeg : UnaryOp::kNot;
        e->operands.push_back(unary());
        return finish(std::move(e));
      }
      case Tok::kPlus:
        advance();
        return unary();
      case Tok::kPlusPlus:
      case Tok::kMinusMinus: {
        advance();
        ExprPtr e = make(ExprKind::kIncDec, t.loc);
        e->unary_op = t.kind == Tok::kPlusPlus ? UnaryOp::kPreInc : UnaryOp::kPreDec;
        e->operands.push_back(unary());
        return finish(std::move(e));
      }
      default:
        break;
    }
    if (is_type_keyword(t.kind)) {
      advance();
      ExprPtr e = make(ExprKind::kCast, t.loc);
      e->target = *type_from(t.kind, t.loc);
      if (at(Tok::kString)) {
        e->has_space = true;
        e->space = advance().value;
      }
      e->operands.push_back(unary());
      return finish(std::move(e));
    }
    return postfix();
  }

  ExprPtr postfix() {
    ExprPtr e = primary();
    while (true) {
      if (at(Tok::kLBracket)) {
        // a[i]: an element of an array (the checker wants a variable on the left)
        const Token& t = advance();
        ExprPtr ix = make(ExprKind::kIndex, t.loc);
        ix->operands.push_back(std::move(e));
        ix->operands.push_back(expression());
        expect(Tok::kRBracket);
        e = finish(std::move(ix));
        continue;
      }
      if (at(Tok::kPlusPlus) || at(Tok::kMinusMinus)) {
        const Token& t = advance();
        ExprPtr inc = make(ExprKind::kIncDec, t.loc);
        inc->unary_op = t.kind == Tok::kPlusPlus ? UnaryOp::kPostInc : UnaryOp::kPostDec;
        inc->operands.push_back(std::move(e));
        e = finish(std::move(inc));
        continue;
      }
      return e;
    }
  }

  // `{a, b, c}`: an array initializer (a trailing ',' is fine, as in C).
  ExprPtr array_init() {
    const Token& open = advance();
    ExprPtr e = make(ExprKind::kArrayInit, open.loc);
    if (!at(Tok::kRBrace)) {
      do {
        if (at(Tok::kRBrace)) break;
        e->operands.push_back(expression());
      } while (accept(Tok::kComma));
    }
    expect(Tok::kRBrace);
    return finish(std::move(e));
  }

  // An initializer or default: an expression, or `{...}` for an array.
  ExprPtr initializer() { return at(Tok::kLBrace) ? array_init() : expression(); }

  // `[size]` or `[]` after a declared name; sets is_array and size.
  void array_suffix(bool& is_array, ExprPtr& size) {
    if (!accept(Tok::kLBracket)) return;
    is_array = true;
    if (!at(Tok::kRBracket)) size = expression();
    expect(Tok::kRBracket);
  }

  ExprPtr primary() {
    const Token& t = cur();
    switch (t.kind) {
      case Tok::kNumber: {
        advance();
        ExprPtr e = make(ExprKind::kNumber, t.loc);
        e->number = t.number;
        return e;
      }
      case Tok::kString: {
        advance();
        ExprPtr e = make(ExprKind::kString, t.loc);
        e->text = t.value;
        return e;
      }
      case Tok::kIdentifier: {
        advance();
        if (at(Tok::kLParen)) {
          ExprPtr e = make(ExprKind::kCall, t.loc);
          e->text = std::string(t.text);
          advance();
          ExprPtr channel;  // texture(name[channel], ...)
          SourceLoc channel_loc;
          if (!at(Tok::kRParen)) {
            do {
              if (e->text == "texture" && e->operands.empty() &&
                  (at(Tok::kString) || at(Tok::kIdentifier)) && peek().kind == Tok::kLBracket) {
                e->operands.push_back(primary());
                channel_loc = advance().loc;
                channel = expression();
                expect(Tok::kRBracket);
              } else {
                e->operands.push_back(expression());
              }
            } while (accept(Tok::kComma));
          }
          expect(Tok::kRParen);
          if (channel) {
            // The channel travels as texture()'s "firstchannel" option.
            ExprPtr name = make(ExprKind::kString, channel_loc);
            name->text = "firstchannel";
            e->operands.push_back(std::move(name));
            e->operands.push_back(std::move(channel));
          }
          return finish(std::move(e));
        }
        ExprPtr e = make(ExprKind::kVariable, t.loc);
        e->text = std::string(t.text);
        return e;
      }
      case Tok::kLParen: {
        advance();
        ExprPtr first = expression();
        if (!at(Tok::kComma)) {
          expect(Tok::kRParen);
          return first;
        }
        ExprPtr e = make(ExprKind::kTuple, t.loc);
        e->operands.push_back(std::move(first));
        while (accept(Tok::kComma)) e->operands.push_back(expression());
        expect(Tok::kRParen);
        return finish(std::move(e));
      }
      default:
        fail_expected("expression");
    }
  }

  // --- statements -----------------------------------------------------------

  StmtPtr make_stmt(StmtKind kind, SourceLoc loc) {
    auto s = std::make_unique<Stmt>();
    s->kind = kind;
    s->loc = loc;
    return s;
  }

  StmtPtr block() {
    const Token& open = expect(Tok::kLBrace);
    DepthGuard guard(*this, open.loc);
    StmtPtr s = make_stmt(StmtKind::kBlock, open.loc);
    while (!at(Tok::kRBrace)) {
      if (at(Tok::kEof)) {
        error(cur().loc, "expected '}' to match the '{' at line " + std::to_string(open.loc.line) +
                             ", found end of file");
        throw Fatal{};
      }
      try {
        s->stmts.push_back(statement());
      } catch (const ParseError&) {
        sync_statement();
      }
    }
    s->end_loc = cur().loc;
    advance();
    return s;
  }

  bool starts_declaration() const {
    if (at(Tok::kUniform) || at(Tok::kVarying) || at(Tok::kExtern) || at(Tok::kOutput)) return true;
    return is_type_keyword(cur().kind) && peek().kind == Tok::kIdentifier;
  }

  StmtPtr statement() {
    DepthGuard guard(*this, cur().loc);
    const Token& t = cur();
    switch (t.kind) {
      case Tok::kLBrace:
        return block();
      case Tok::kSemicolon:
        advance();
        return make_stmt(StmtKind::kEmpty, t.loc);
      case Tok::kIf:
        return if_statement(t);
      case Tok::kWhile:
        return while_statement(t);
      case Tok::kFor:
        return for_statement(t);
      case Tok::kDo:
        fail(t.loc, "'do' loops are not supported; use 'while'");
      case Tok::kBreak:
      case Tok::kContinue:
        return jump_statement(t);
      case Tok::kReturn:
        return return_statement(t);
      case Tok::kIlluminance:
      case Tok::kIlluminate:
      case Tok::kSolar:
        return light_statement(t);
      case Tok::kElse:
        fail(t.loc, "'else' without a previous 'if'");
      default:
        break;
    }
    if (starts_nested_function()) {
      StmtPtr s = make_stmt(StmtKind::kFunction, t.loc);
      std::unique_ptr<FunctionDecl> fn = function_definition();
      fn->nested = true;
      s->function = fn.get();
      program_->functions.push_back(std::move(fn));
      return s;
    }
    if (starts_declaration()) return declaration();
    return expression_statement(t);
  }

  // [uniform|varying] (type|void) name '(' inside a block: a nested function.
  bool starts_nested_function() const {
    std::size_t k = 0;
    while (peek(k).kind == Tok::kUniform || peek(k).kind == Tok::kVarying) ++k;
    if (!is_type_keyword(peek(k).kind) && peek(k).kind != Tok::kVoid) return false;
    return peek(k + 1).kind == Tok::kIdentifier && peek(k + 2).kind == Tok::kLParen;
  }

  // if (expr) statement [else statement]
  StmtPtr if_statement(const Token& t) {
    advance();
    StmtPtr s = make_stmt(StmtKind::kIf, t.loc);
    expect(Tok::kLParen);
    s->expr = expression();
    expect(Tok::kRParen);
    s->then_stmt = statement();
    if (accept(Tok::kElse)) s->else_stmt = statement();
    return s;
  }

  // while (expr) statement
  StmtPtr while_statement(const Token& t) {
    advance();
    StmtPtr s = make_stmt(StmtKind::kWhile, t.loc);
    expect(Tok::kLParen);
    s->expr = expression();
    expect(Tok::kRParen);
    s->body = statement();
    return s;
  }

  // for ([init]; [expr]; [step]) statement, where init is a declaration or
  // an expression.
  StmtPtr for_statement(const Token& t) {
    advance();
    StmtPtr s = make_stmt(StmtKind::kFor, t.loc);
    expect(Tok::kLParen);
    if (!accept(Tok::kSemicolon)) s->init = for_init();
    if (!at(Tok::kSemicolon)) s->expr = expression();
    expect(Tok::kSemicolon);
    if (!at(Tok::kRParen)) s->step = expression();
    expect(Tok::kRParen);
    s->body = statement();
    return s;
  }

  StmtPtr for_init() {
    if (starts_declaration()) return declaration();
    StmtPtr init = make_stmt(StmtKind::kExpr, cur().loc);
    init->expr = expression();
    expect(Tok::kSemicolon);
    return init;
  }

  // break; continue;
  StmtPtr jump_statement(const Token& t) {
    advance();
    if (at(Tok::kNumber)) fail(cur().loc, "'break n' and 'continue n' are not supported");
    expect_semicolon(t.kind == Tok::kBreak ? "'break'" : "'continue'");
    return make_stmt(t.kind == Tok::kBreak ? StmtKind::kBreak : StmtKind::kContinue, t.loc);
  }

  // return [expr];
  StmtPtr return_statement(const Token& t) {
    advance();
    StmtPtr s = make_stmt(StmtKind::kReturn, t.loc);
    if (!at(Tok::kSemicolon)) s->expr = expression();
    expect_semicolon("return statement");
    return s;
  }

  // illuminance|illuminate|solar (args) statement; the checker sorts out the
  // arguments.
  StmtPtr light_statement(const Token& t) {
    advance();
    StmtPtr s = make_stmt(t.kind == Tok::kIlluminance  ? StmtKind::kIlluminance
                          : t.kind == Tok::kIlluminate ? StmtKind::kIlluminate
                                                       : StmtKind::kSolar,
                          t.loc);
    expect(Tok::kLParen);
    if (!at(Tok::kRParen)) {
      do {
        s->args.push_back(expression());
      } while (accept(Tok::kComma));
    }
    expect(Tok::kRParen);
    s->body = statement();
    return s;
  }

  // expr; (with a hint when it looks like a declaration of an unknown type)
  StmtPtr expression_statement(const Token& t) {
    if (t.kind == Tok::kIdentifier && peek().kind == Tok::kIdentifier) {
      fail(t.loc, "unknown type name '" + std::string(t.text) +
                      "'; types are float, point, vector, normal, color and string");
    }
    StmtPtr s = make_stmt(StmtKind::kExpr, t.loc);
    s->expr = expression();
    expect_semicolon("expression");
    return s;
  }

  // [extern] [uniform|varying] type name [= init] {, name [= init]} ;
  StmtPtr declaration() {
    StmtPtr s = make_stmt(StmtKind::kDecl, cur().loc);
    if (accept(Tok::kExtern)) s->is_extern = true;
    while (is_qualifier(cur().kind)) {
      if (at(Tok::kOutput)) fail(cur().loc, "'output' is only allowed on parameters");
      s->detail = at(Tok::kUniform) ? Detail::kUniform : Detail::kVarying;
      advance();
    }
    if (at(Tok::kVoid)) fail(cur().loc, "variables cannot have type 'void'");
    std::optional<Type> type = type_from(cur().kind, cur().loc);
    if (!type) fail_expected("a type");
    advance();
    s->decl_type = *type;
    do {
      const Token& name = cur();
      if (!at(Tok::kIdentifier)) fail_expected("a variable name");
      advance();
      Declarator d;
      d.name = std::string(name.text);
      d.loc = name.loc;
      array_suffix(d.is_array, d.array_size);
      if (accept(Tok::kAssign)) d.init = initializer();
      s->declarators.push_back(std::move(d));
    } while (accept(Tok::kComma));
    expect_semicolon("declaration");
    return s;
  }

  // --- top level ------------------------------------------------------------

  // Parameter lists take RSL groups separated by ';' ("float a = 1, b = 2;
  // color c = 1") and OSL lists separated by ',' ("float a = 1, float b = 2").
  // After a ',', a qualifier or type keyword starts a new group; a name
  // continues the current one.
  std::vector<ParamDecl> parameters() {
    std::vector<ParamDecl> params;
    expect(Tok::kLParen);
    if (accept(Tok::kRParen)) return params;
    while (true) {
      // One group: qualifiers, a type, then declarators.
      bool is_output = false;
      Detail detail = Detail::kDefault;
      while (is_qualifier(cur().kind)) {
        if (at(Tok::kOutput)) {
          is_output = true;
        } else {
          detail = at(Tok::kUniform) ? Detail::kUniform : Detail::kVarying;
        }
        advance();
      }
      if (at(Tok::kVoid)) fail(cur().loc, "parameters cannot have type 'void'");
      std::optional<Type> type = type_from(cur().kind, cur().loc);
      if (!type) fail_expected("a parameter type");
      advance();
      while (true) {
        const Token& name = cur();
        if (!at(Tok::kIdentifier)) fail_expected("a parameter name");
        advance();
        ParamDecl p;
        p.name = std::string(name.text);
        p.loc = name.loc;
        p.type = *type;
        p.detail = detail;
        p.is_output = is_output;
        array_suffix(p.is_array, p.array_size);
        if (accept(Tok::kAssign)) p.default_value = initializer();
        params.push_back(std::move(p));
        if (at(Tok::kComma) && !is_qualifier(peek().kind) && !is_type_keyword(peek().kind) &&
            peek().kind != Tok::kVoid) {
          advance();
          continue;  // another name of the same group
        }
        break;
      }
      if (accept(Tok::kRParen)) return params;
      if (accept(Tok::kSemicolon)) {
        if (accept(Tok::kRParen)) return params;  // RSL allows a trailing ';'
        continue;
      }
      if (accept(Tok::kComma)) continue;
      fail_expected("',', ';' or ')' in the parameter list");
    }
  }

  void top_level() {
    const Token& t = cur();
    if (t.kind == Tok::kVolume || t.kind == Tok::kImager) {
      fail(t.loc, "'" + std::string(t.text) + "' shaders are not supported");
    }
    if (is_shader_kind(t.kind)) {
      advance();
      auto shader = std::make_unique<ShaderDecl>();
      shader->kind = t.kind == Tok::kDisplacement ? ShaderKind::kDisplacement
                     : t.kind == Tok::kSurface    ? ShaderKind::kSurface
                                                  : ShaderKind::kLight;
      const Token& name = cur();
      if (!at(Tok::kIdentifier)) fail_expected("a shader name");
      advance();
      shader->name = std::string(name.text);
      shader->loc = name.loc;
      shader->params = parameters();
      shader->body = block();
      if (program_->shader) {
        const SourceLoc& first = program_->shader->loc;
        error(name.loc, "only one shader per file; '" + program_->shader->name +
                            "' is already defined at " + sources_.name(first.file) + ":" +
                            std::to_string(first.line) + ":" + std::to_string(first.column));
      } else {
        program_->shader = std::move(shader);
      }
      return;
    }
    program_->functions.push_back(function_definition());
  }

  // A user function: [uniform|varying] (type|void) name (params) { ... }
  std::unique_ptr<FunctionDecl> function_definition() {
    while (at(Tok::kUniform) || at(Tok::kVarying)) advance();
    auto fn = std::make_unique<FunctionDecl>();
    if (accept(Tok::kVoid)) {
      fn->return_type = Type::kVoid;
    } else if (std::optional<Type> type = type_from(cur().kind, cur().loc)) {
      advance();
      fn->return_type = *type;
    } else {
      fail_expected("a shader or function definition");
    }
    const Token& name = cur();
    if (!at(Tok::kIdentifier)) fail_expected("a function name");
    advance();
    fn->name = std::string(name.text);
    fn->loc = name.loc;
    if (at(Tok::kAssign) || at(Tok::kSemicolon) || at(Tok::kComma)) {
      fail(name.loc, "variables cannot be declared outside a shader or function");
    }
    fn->params = parameters();
    if (at(Tok::kSemicolon)) {
      fail(cur().loc,
           "function declarations without a body are not needed: functions can be "
           "called before their definition");
    }
    fn->body = block();
    return fn;
  }

  const std::vector<Token>& toks_;
  const SourceManager& sources_;
  Diagnostics& diags_;
  const Limits& limits_;
  std::size_t pos_ = 0;
  int depth_ = 0;
  std::unique_ptr<Program> program_;
};

}  // namespace

std::unique_ptr<Program> parse(const std::vector<Token>& tokens, const SourceManager& sources,
                               Diagnostics& diags, const Limits& limits) {
  return Parser(tokens, sources, diags, limits).run();
}

}  // namespace relief::lang
