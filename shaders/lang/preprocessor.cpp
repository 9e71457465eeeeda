// Preprocessor: directives are recognised by a '#' token that starts a logical
// line; a directive runs to the next token that starts a line.
#include "shaders/lang/preprocessor.h"

#include <algorithm>
#include <map>
#include <set>
#include <string>

namespace relief::lang {
namespace {

struct Macro {
  std::vector<Token> body;
  SourceLoc loc;
};

struct Conditional {
  bool parent_active;  // were we emitting when this #if began?
  bool active;         // is the current branch emitting?
  bool taken;          // has some branch of this chain been taken?
  bool seen_else;
  SourceLoc loc;
};

// Thrown to abandon preprocessing (a hard limit was hit); already reported.
struct Stop {};

class Preprocessor {
 public:
  Preprocessor(SourceManager& sources, const VirtualFiles& includes, Diagnostics& diags,
               const Limits& limits)
      : sources_(sources), includes_(includes), diags_(diags), limits_(limits) {}

  std::vector<Token> run(std::uint32_t main_file) {
    total_bytes_ = sources_.text(main_file).size();
    try {
      process_file(main_file);
    } catch (const Stop&) {
    }
    Token eof;
    eof.kind = Tok::kEof;
    eof.line_start = true;
    eof.loc = end_loc(main_file);
    out_.push_back(eof);
    return std::move(out_);
  }

 private:
  SourceLoc end_loc(std::uint32_t file) const {
    std::string_view text = sources_.text(file);
    SourceLoc loc{file, 1, 1, static_cast<std::uint32_t>(text.size())};
    std::size_t line_begin = 0;
    for (std::size_t i = 0; i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++loc.line;
        line_begin = i + 1;
      }
    }
    loc.column = static_cast<std::uint32_t>(text.size() - line_begin + 1);
    return loc;
  }

  void error(SourceLoc loc, std::string message) {
    diags_.error(sources_, loc, std::move(message));
    if (diags_.saturated()) throw Stop{};
  }

  bool active() const { return conds_.empty() || conds_.back().active; }

  void process_file(std::uint32_t file) {
    std::vector<Token> tokens;
    if (!lex_file(sources_, file, diags_, tokens, limits_.max_tokens)) {
      error(tokens.empty() ? SourceLoc{file, 1, 1, 0} : tokens.back().loc,
            "too many tokens (limit " + std::to_string(limits_.max_tokens) + ")");
      throw Stop{};
    }
    std::size_t cond_base = conds_.size();
    std::size_t i = 0;
    while (i < tokens.size()) {
      const Token& tok = tokens[i];
      if (tok.kind == Tok::kHash && tok.line_start) {
        std::size_t end = i + 1;
        while (end < tokens.size() && !tokens[end].line_start) ++end;
        directive(file, tok, std::vector<Token>(tokens.begin() + i + 1, tokens.begin() + end),
                  cond_base);
        i = end;
        continue;
      }
      if (active()) expand(tok, tok.loc, 0);
      ++i;
    }
    while (conds_.size() > cond_base) {
      error(conds_.back().loc, "unterminated conditional directive");
      conds_.pop_back();
    }
  }

  void emit(Token tok) {
    if (out_.size() >= limits_.max_tokens) {
      error(tok.loc, "too many tokens (limit " + std::to_string(limits_.max_tokens) + ")");
      throw Stop{};
    }
    out_.push_back(std::move(tok));
  }

  // Emits `tok`, expanding object-like macros. `use` is where the outermost
  // macro was used: expanded tokens report there.
  void expand(const Token& tok, SourceLoc use, int depth) {
    if (tok.kind == Tok::kIdentifier) {
      auto it = macros_.find(std::string(tok.text));
      if (it != macros_.end() &&
          std::find(expanding_.begin(), expanding_.end(), it->first) == expanding_.end()) {
        if (depth >= limits_.max_macro_depth) {
          error(use, "macro expansion nested too deeply (limit " +
                         std::to_string(limits_.max_macro_depth) + ")");
          throw Stop{};
        }
        expanding_.push_back(it->first);
        // Copy: a nested expansion cannot change macros_, but keep it simple.
        const std::vector<Token> body = it->second.body;
        bool first = true;
        for (Token t : body) {
          t.loc = use;
          if (first) {
            t.line_start = tok.line_start;
            t.space_before = tok.space_before;
            first = false;
          } else {
            t.line_start = false;
          }
          expand(t, use, depth + 1);
        }
        expanding_.pop_back();
        return;
      }
    }
    Token t = tok;
    if (depth > 0) t.loc = use;
    emit(std::move(t));
  }

  void directive(std::uint32_t file, const Token& hash, const std::vector<Token>& args,
                 std::size_t cond_base) {
    if (args.empty()) return;  // the null directive
    const Token& name_tok = args[0];
    std::string name(name_tok.text);
    if (name_tok.kind != Tok::kIdentifier && name_tok.kind != Tok::kIf &&
        name_tok.kind != Tok::kElse) {
      if (active()) error(name_tok.loc, "invalid preprocessing directive");
      return;
    }
    if (name == "ifdef" || name == "ifndef" || name == "if") {
      if (static_cast<int>(conds_.size()) >= limits_.max_conditional_depth) {
        error(hash.loc, "conditional directives nested too deeply (limit " +
                            std::to_string(limits_.max_conditional_depth) + ")");
        throw Stop{};
      }
      bool parent = active();
      bool value = false;
      if (parent) value = name == "if" ? eval_if(args, hash) : defined_arg(args, hash, name);
      conds_.push_back(Conditional{parent, parent && value, value, false, hash.loc});
      return;
    }
    if (name == "elif" || name == "else" || name == "endif") {
      if (conds_.size() <= cond_base) {
        error(hash.loc, "#" + name + " without #if");
        return;
      }
      Conditional& c = conds_.back();
      if (name == "endif") {
        extra_tokens(args, 1, name);
        conds_.pop_back();
        return;
      }
      if (c.seen_else) {
        error(hash.loc, "#" + name + " after #else");
        return;
      }
      if (name == "else") {
        extra_tokens(args, 1, name);
        c.seen_else = true;
        c.active = c.parent_active && !c.taken;
        c.taken = true;
        return;
      }
      bool value = c.parent_active && !c.taken && eval_if(args, hash);
      c.active = value;
      c.taken = c.taken || value;
      return;
    }
    if (!active()) return;
    if (name == "include") {
      include(file, hash, args);
    } else if (name == "define") {
      define(args, hash);
    } else if (name == "undef") {
      if (args.size() < 2 || args[1].kind != Tok::kIdentifier) {
        error(args.size() < 2 ? hash.loc : args[1].loc, "macro name must be an identifier");
        return;
      }
      extra_tokens(args, 2, name);
      macros_.erase(std::string(args[1].text));
    } else if (name == "pragma") {
      if (args.size() >= 2 && args[1].text == "once") once_.insert(sources_.name(file));
      // Other pragmas are ignored, as in C.
    } else if (name == "error") {
      std::string text;
      for (std::size_t k = 1; k < args.size(); ++k) {
        if (k > 1 && args[k].space_before) text += ' ';
        text += std::string(args[k].text);
      }
      error(hash.loc, "#error " + text);
    } else {
      error(name_tok.loc, "unknown preprocessing directive '#" + name + "'");
    }
  }

  void extra_tokens(const std::vector<Token>& args, std::size_t used, const std::string& name) {
    if (args.size() > used) {
      diags_.warning(sources_, args[used].loc, "extra tokens at end of #" + name + " directive");
    }
  }

  bool defined_arg(const std::vector<Token>& args, const Token& hash, const std::string& name) {
    if (args.size() < 2 || args[1].kind != Tok::kIdentifier) {
      error(args.size() < 2 ? hash.loc : args[1].loc, "macro name must be an identifier");
      return false;
    }
    extra_tokens(args, 2, name);
    bool defined = macros_.count(std::string(args[1].text)) != 0;
    return name == "ifdef" ? defined : !defined;
  }

  void define(const std::vector<Token>& args, const Token& hash) {
    if (args.size() < 2 || args[1].kind != Tok::kIdentifier) {
      error(args.size() < 2 ? hash.loc : args[1].loc, "macro name must be an identifier");
      return;
    }
    const Token& name = args[1];
    if (args.size() > 2 && args[2].kind == Tok::kLParen && !args[2].space_before) {
      error(args[2].loc, "function-like macros are not supported");
      return;
    }
    Macro m;
    m.loc = name.loc;
    m.body.assign(args.begin() + 2, args.end());
    std::string key(name.text);
    auto it = macros_.find(key);
    if (it != macros_.end() && !same_body(it->second.body, m.body)) {
      diags_.warning(sources_, name.loc, "'" + key + "' macro redefined");
    }
    macros_[key] = std::move(m);
  }

  static bool same_body(const std::vector<Token>& a, const std::vector<Token>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (a[i].text != b[i].text) return false;
    }
    return true;
  }

  // --- #include -----------------------------------------------------------

  void include(std::uint32_t file, const Token& hash, const std::vector<Token>& args) {
    if (args.size() < 2) {
      error(hash.loc, "#include expects \"FILENAME\" or <FILENAME>");
      return;
    }
    std::string name;
    bool quoted = false;
    std::size_t used = 2;
    SourceLoc name_loc = args[1].loc;
    if (args[1].kind == Tok::kString) {
      name = args[1].value;
      quoted = true;
    } else if (args[1].kind == Tok::kLt) {
      std::size_t k = 2;
      while (k < args.size() && args[k].kind != Tok::kGt) ++k;
      if (k == args.size() || args[k].loc.file != args[1].loc.file) {
        error(args[1].loc, "missing '>' in #include");
        return;
      }
      std::string_view text = sources_.text(args[1].loc.file);
      std::size_t begin = args[1].loc.offset + 1;
      name = std::string(text.substr(begin, args[k].loc.offset - begin));
      used = k + 1;
    } else {
      error(args[1].loc, "#include expects \"FILENAME\" or <FILENAME>");
      return;
    }
    extra_tokens(args, used, "include");
    if (name.empty()) {
      error(name_loc, "empty file name in #include");
      return;
    }

    // "name" looks beside the including file first, then at the top of the set.
    std::string resolved;
    const std::string& current = sources_.name(file);
    if (quoted) {
      std::size_t slash = current.rfind('/');
      if (slash != std::string::npos) {
        std::string sibling = current.substr(0, slash + 1) + name;
        if (includes_.count(sibling)) resolved = sibling;
      }
    }
    if (resolved.empty() && includes_.count(name)) resolved = name;
    if (resolved.empty()) {
      error(name_loc, "cannot find include file '" + name +
                          "' (only the stock library and files shipped with the job can be "
                          "included)");
      return;
    }
    if (once_.count(resolved)) return;

    std::vector<std::string> chain;
    for (std::uint32_t f : stack_) chain.push_back(sources_.name(f));
    chain.push_back(current);
    if (std::find(chain.begin(), chain.end(), resolved) != chain.end()) {
      std::string text;
      auto begin = std::find(chain.begin(), chain.end(), resolved);
      for (auto it = begin; it != chain.end(); ++it) text += *it + " -> ";
      error(name_loc, "include cycle: " + text + resolved);
      return;
    }
    if (static_cast<int>(stack_.size()) + 1 > limits_.max_include_depth) {
      error(name_loc,
            "#include nested too deeply (limit " + std::to_string(limits_.max_include_depth) + ")");
      throw Stop{};
    }
    if (++include_count_ > limits_.max_include_files) {
      error(name_loc, "too many #include directives (limit " +
                          std::to_string(limits_.max_include_files) + ")");
      throw Stop{};
    }
    const std::string& text = includes_.find(resolved)->second;
    if (text.size() > limits_.max_source_bytes) {
      error(name_loc, "include file '" + resolved + "' is too large (" +
                          std::to_string(text.size()) + " bytes, limit " +
                          std::to_string(limits_.max_source_bytes) + ")");
      return;
    }
    total_bytes_ += text.size();
    if (total_bytes_ > limits_.max_total_bytes) {
      error(name_loc, "sources too large in total (limit " +
                          std::to_string(limits_.max_total_bytes) + " bytes)");
      throw Stop{};
    }
    std::uint32_t id = sources_.add(resolved, text);
    stack_.push_back(file);
    process_file(id);
    stack_.pop_back();
  }

  // --- #if expressions: integers/floats, defined, ! - * / % + - < > == && || ()

  bool eval_if(const std::vector<Token>& args, const Token& hash) {
    // Expand macros in the condition, keeping `defined X` intact.
    std::vector<Token> expr;
    for (std::size_t k = 1; k < args.size(); ++k) {
      const Token& t = args[k];
      if (t.kind == Tok::kIdentifier && t.text == "defined") {
        std::size_t j = k + 1;
        bool paren = j < args.size() && args[j].kind == Tok::kLParen;
        if (paren) ++j;
        if (j < args.size() && args[j].kind == Tok::kIdentifier) {
          Token v = args[j];
          v.kind = Tok::kNumber;
          v.number = macros_.count(std::string(args[j].text)) ? 1 : 0;
          expr.push_back(v);
          ++j;
          if (paren) {
            if (j < args.size() && args[j].kind == Tok::kRParen) {
              ++j;
            } else {
              error(args[j - 1].loc, "missing ')' after 'defined'");
              return false;
            }
          }
          k = j - 1;
          continue;
        }
        error(t.loc, "macro name missing after 'defined'");
        return false;
      }
      std::size_t before = out_.size();
      expand(t, t.loc, 0);
      for (std::size_t j = before; j < out_.size(); ++j) expr.push_back(out_[j]);
      out_.resize(before);
    }
    if (expr.empty()) {
      error(hash.loc, "#if with no expression");
      return false;
    }
    IfParser p{this, expr, 0, 0, false};
    double v = p.ternary();
    if (!p.failed && p.pos < expr.size()) p.fail(expr[p.pos].loc, "unexpected token in #if");
    return !p.failed && v != 0.0;
  }

  struct IfParser {
    Preprocessor* pp;
    const std::vector<Token>& toks;
    std::size_t pos;
    int depth;
    bool failed;

    void fail(SourceLoc loc, const std::string& message) {
      if (!failed) pp->error(loc, message);
      failed = true;
    }
    bool accept(Tok kind) {
      if (pos < toks.size() && toks[pos].kind == kind) {
        ++pos;
        return true;
      }
      return false;
    }
    SourceLoc here() const { return pos < toks.size() ? toks[pos].loc : toks.back().loc; }
    double ternary() {
      double c = logical_or();
      if (accept(Tok::kQuestion)) {
        double a = ternary();
        if (!accept(Tok::kColon)) fail(here(), "expected ':' in #if");
        double b = ternary();
        return c != 0 ? a : b;
      }
      return c;
    }
    double logical_or() {
      double v = logical_and();
      while (accept(Tok::kOrOr)) {
        double r = logical_and();
        v = (v != 0 || r != 0) ? 1 : 0;
      }
      return v;
    }
    double logical_and() {
      double v = equality();
      while (accept(Tok::kAndAnd)) {
        double r = equality();
        v = (v != 0 && r != 0) ? 1 : 0;
      }
      return v;
    }
    double equality() {
      double v = relational();
      while (true) {
        if (accept(Tok::kEq)) {
          v = v == relational() ? 1 : 0;
        } else if (accept(Tok::kNe)) {
          v = v != relational() ? 1 : 0;
        } else {
          return v;
        }
      }
    }
    double relational() {
      double v = additive();
      while (true) {
        if (accept(Tok::kLt)) {
          v = v < additive() ? 1 : 0;
        } else if (accept(Tok::kLe)) {
          v = v <= additive() ? 1 : 0;
        } else if (accept(Tok::kGt)) {
          v = v > additive() ? 1 : 0;
        } else if (accept(Tok::kGe)) {
          v = v >= additive() ? 1 : 0;
        } else {
          return v;
        }
      }
    }
    double additive() {
      double v = multiplicative();
      while (true) {
        if (accept(Tok::kPlus)) {
          v += multiplicative();
        } else if (accept(Tok::kMinus)) {
          v -= multiplicative();
        } else {
          return v;
        }
      }
    }
    double multiplicative() {
      double v = unary();
      while (true) {
        if (accept(Tok::kStar)) {
          v *= unary();
        } else if (accept(Tok::kSlash) || accept(Tok::kPercent)) {
          bool mod = toks[pos - 1].kind == Tok::kPercent;
          SourceLoc loc = toks[pos - 1].loc;
          double r = unary();
          long long ri = static_cast<long long>(r);
          if (r == 0 || (mod && ri == 0)) {
            fail(loc, "division by zero in #if");
            return 0;
          }
          if (!(v > -1e15 && v < 1e15)) v = 0;
          v = mod ? static_cast<double>(static_cast<long long>(v) % ri) : v / r;
        } else {
          return v;
        }
      }
    }
    double unary() {
      if (++depth > 64) {
        fail(here(), "#if expression nested too deeply");
        pos = toks.size();
        return 0;
      }
      double v;
      if (accept(Tok::kBang)) {
        v = unary() == 0 ? 1 : 0;
      } else if (accept(Tok::kMinus)) {
        v = -unary();
      } else if (accept(Tok::kPlus)) {
        v = unary();
      } else if (accept(Tok::kLParen)) {
        v = ternary();
        if (!accept(Tok::kRParen)) fail(here(), "expected ')' in #if");
      } else if (pos < toks.size() && toks[pos].kind == Tok::kNumber) {
        v = toks[pos++].number;
      } else if (pos < toks.size() && toks[pos].kind == Tok::kIdentifier) {
        ++pos;  // an undefined macro name is 0, as in C
        v = 0;
      } else {
        fail(here(), "expected a value in #if");
        pos = toks.size();
        v = 0;
      }
      --depth;
      // Keep values finite and in a range where the % conversion is defined.
      if (!(v > -1e15 && v < 1e15)) v = 0;
      return v;
    }
  };

  SourceManager& sources_;
  const VirtualFiles& includes_;
  Diagnostics& diags_;
  const Limits& limits_;
  std::map<std::string, Macro> macros_;
  std::vector<std::string> expanding_;
  std::vector<Conditional> conds_;
  std::vector<std::uint32_t> stack_;  // including files, outermost first
  std::set<std::string> once_;
  std::vector<Token> out_;
  std::size_t total_bytes_ = 0;
  int include_count_ = 0;
};

}  // namespace

std::vector<Token> preprocess(SourceManager& sources, std::uint32_t main_file,
                              const VirtualFiles& includes, Diagnostics& diags,
                              const Limits& limits) {
  return Preprocessor(sources, includes, diags, limits).run(main_file);
}

}  // namespace relief::lang
