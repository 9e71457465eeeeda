// Preprocessor: directives are recognised by a '#' token that starts a logical
// line; a directive runs to the next token that starts a line. The text
// between two directives is one run: it is macro-expanded as a whole, so a
// function-like macro's arguments may span lines.
//
// Expansion is Prosser's algorithm (the one the C standard's rescanning rules
// describe): every token carries a hide set, the macros whose expansion
// produced it, and a macro name in its own hide set is not expanded again.
#include "shaders/lang/preprocessor.h"

#include <algorithm>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <string>

namespace relief::lang {
namespace {

enum class Builtin { kNone, kLine, kFile };

struct Macro {
  bool function_like = false;
  bool variadic = false;            // the last parameter is __VA_ARGS__
  std::vector<std::string> params;  // function-like only
  std::vector<Token> body;
  SourceLoc loc;
  Builtin builtin = Builtin::kNone;
};

struct Conditional {
  bool parent_active;  // were we emitting when this #if began?
  bool active;         // is the current branch emitting?
  bool taken;          // has some branch of this chain been taken?
  bool seen_else;
  SourceLoc loc;
};

/// A token during expansion, with its hide set (an index into the table).
struct PTok {
  Token t;
  std::uint32_t hs = 0;
};

// Thrown to abandon preprocessing (a hard limit was hit); already reported.
struct Stop {};

/// Identifiers and keywords: both can name macros and parameters, as in C.
bool is_word(Tok kind) {
  return kind == Tok::kIdentifier || (static_cast<int>(kind) >= static_cast<int>(Tok::kFloat) &&
                                      static_cast<int>(kind) <= static_cast<int>(Tok::kImager));
}

class Preprocessor {
 public:
  Preprocessor(SourceManager& sources, const VirtualFiles& includes, Diagnostics& diags,
               const Limits& limits)
      : sources_(sources), includes_(includes), diags_(diags), limits_(limits) {
    hs_sets_.emplace_back();
    hs_ids_[{}] = 0;
    Macro line;
    line.builtin = Builtin::kLine;
    macros_["__LINE__"] = line;
    Macro file;
    file.builtin = Builtin::kFile;
    macros_["__FILE__"] = file;
  }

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

  [[noreturn]] void too_many_tokens(SourceLoc loc) {
    error(loc, "too many tokens (limit " + std::to_string(limits_.max_tokens) + ")");
    throw Stop{};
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
      // A run of text up to the next directive.
      std::size_t end = i;
      while (end < tokens.size() && !(tokens[end].kind == Tok::kHash && tokens[end].line_start)) {
        ++end;
      }
      if (active()) {
        std::deque<PTok> in;
        for (std::size_t k = i; k < end; ++k) in.push_back(PTok{tokens[k], 0});
        std::vector<PTok> run;
        expand(in, run);
        for (PTok& t : run) out_.push_back(std::move(t.t));
      }
      i = end;
    }
    while (conds_.size() > cond_base) {
      error(conds_.back().loc, "unterminated conditional directive");
      conds_.pop_back();
    }
  }

  void emit(std::vector<PTok>& out, PTok tok) {
    if (out_.size() + out.size() >= limits_.max_tokens) too_many_tokens(tok.t.loc);
    out.push_back(std::move(tok));
  }

  // --- hide sets ------------------------------------------------------------

  bool hs_has(std::uint32_t hs, const std::string& name) const {
    const std::vector<std::string>& s = hs_sets_[hs];
    return std::binary_search(s.begin(), s.end(), name);
  }
  std::uint32_t hs_intern(std::vector<std::string> s) {
    auto it = hs_ids_.find(s);
    if (it != hs_ids_.end()) return it->second;
    std::uint32_t id = static_cast<std::uint32_t>(hs_sets_.size());
    hs_sets_.push_back(s);
    hs_ids_.emplace(std::move(s), id);
    return id;
  }
  std::uint32_t hs_union(std::uint32_t a, std::uint32_t b) {
    if (a == b || b == 0) return a;
    if (a == 0) return b;
    std::vector<std::string> s;
    std::set_union(hs_sets_[a].begin(), hs_sets_[a].end(), hs_sets_[b].begin(), hs_sets_[b].end(),
                   std::back_inserter(s));
    return hs_intern(std::move(s));
  }
  std::uint32_t hs_meet(std::uint32_t a, std::uint32_t b) {
    if (a == b) return a;
    std::vector<std::string> s;
    std::set_intersection(hs_sets_[a].begin(), hs_sets_[a].end(), hs_sets_[b].begin(),
                          hs_sets_[b].end(), std::back_inserter(s));
    return hs_intern(std::move(s));
  }
  std::uint32_t hs_add(std::uint32_t hs, const std::string& name) {
    std::vector<std::string> s = hs_sets_[hs];
    s.insert(std::lower_bound(s.begin(), s.end(), name), name);
    return hs_intern(std::move(s));
  }

  // --- expansion ------------------------------------------------------------

  /// Counts tokens produced by expansion (arguments included), so that
  /// nested argument pre-expansion cannot run away before the output grows.
  void spend(std::size_t n, SourceLoc loc) {
    work_ += n;
    if (work_ > 8 * limits_.max_tokens) too_many_tokens(loc);
  }

  /// Lexes `text` (made by `#` or `##`) as tokens that report at `loc`; false
  /// when it has lexical errors. The text lives in the source manager, as the
  /// tokens' spellings point into it.
  bool lex_made(const std::string& text, SourceLoc loc, std::vector<Token>& toks) {
    std::uint32_t f = sources_.add("<macro expansion>", text);
    Diagnostics local;
    lex_file(sources_, f, local, toks, 8);
    for (Token& t : toks) {
      t.loc = loc;
      t.line_start = false;
    }
    return !local.has_errors();
  }

  Token builtin_token(Builtin b, const Token& use) {
    SourceManager::Presumed where = sources_.presumed(use.loc);
    std::string text;
    if (b == Builtin::kLine) {
      text = std::to_string(where.line);
    } else {
      text = "\"";
      for (char c : where.name) {
        if (c == '"' || c == '\\') text += '\\';
        text += c;
      }
      text += "\"";
    }
    std::vector<Token> toks;
    lex_made(text, use.loc, toks);
    Token t = toks.at(0);
    t.line_start = use.line_start;
    t.space_before = use.space_before;
    return t;
  }

  /// Expands `in` to `out`, as C does: a macro's replacement is rescanned
  /// together with the rest of the input.
  void expand(std::deque<PTok>& in, std::vector<PTok>& out) {
    while (!in.empty()) {
      PTok pt = std::move(in.front());
      in.pop_front();
      if (!is_word(pt.t.kind)) {
        emit(out, std::move(pt));
        continue;
      }
      std::string name(pt.t.text);
      auto it = macros_.find(name);
      if (it == macros_.end() || hs_has(pt.hs, name)) {
        emit(out, std::move(pt));
        continue;
      }
      const Macro& m = it->second;
      if (m.builtin != Builtin::kNone) {
        emit(out, PTok{builtin_token(m.builtin, pt.t), pt.hs});
        continue;
      }
      std::vector<PTok> result;
      if (!m.function_like) {
        result = subst(m, name, {}, hs_add(pt.hs, name), pt.t);
      } else {
        if (in.empty() || in.front().t.kind != Tok::kLParen) {
          emit(out, std::move(pt));  // a function-like macro's name alone is not a use
          continue;
        }
        std::vector<std::vector<PTok>> args;
        std::uint32_t rparen_hs = 0;
        if (!collect_args(in, m, name, pt.t, args, rparen_hs)) continue;
        result = subst(m, name, args, hs_add(hs_meet(pt.hs, rparen_hs), name), pt.t);
      }
      if (!result.empty()) {
        if (hs_sets_[result.front().hs].size() >
            static_cast<std::size_t>(limits_.max_macro_depth)) {
          error(pt.t.loc, "macro expansion nested too deeply (limit " +
                              std::to_string(limits_.max_macro_depth) + ")");
          throw Stop{};
        }
        result.front().t.line_start = pt.t.line_start;
        result.front().t.space_before = pt.t.space_before;
      }
      if (in.size() + result.size() >= limits_.max_tokens) too_many_tokens(pt.t.loc);
      in.insert(in.begin(), std::make_move_iterator(result.begin()),
                std::make_move_iterator(result.end()));
    }
  }

  /// Reads the parenthesised arguments of a use of `m` from the front of `in`
  /// (which starts with '('). False, with an error, when they are unbalanced
  /// or their number is wrong.
  bool collect_args(std::deque<PTok>& in, const Macro& m, const std::string& name, const Token& use,
                    std::vector<std::vector<PTok>>& args, std::uint32_t& rparen_hs) {
    in.pop_front();  // '('
    int depth = 1;
    std::vector<PTok> current;
    const std::size_t named = m.variadic ? m.params.size() - 1 : m.params.size();
    while (true) {
      if (in.empty()) {
        error(use.loc, "unterminated argument list invoking macro '" + name + "'");
        return false;
      }
      PTok t = std::move(in.front());
      in.pop_front();
      if (t.t.kind == Tok::kLParen) {
        ++depth;
      } else if (t.t.kind == Tok::kRParen && --depth == 0) {
        rparen_hs = t.hs;
        args.push_back(std::move(current));
        break;
      } else if (t.t.kind == Tok::kComma && depth == 1 && !(m.variadic && args.size() == named)) {
        args.push_back(std::move(current));
        current.clear();
        continue;
      }
      current.push_back(std::move(t));
    }
    spend(0, use.loc);
    if (m.params.empty() && args.size() == 1 && args[0].empty()) args.clear();
    if (m.variadic && args.size() == named) args.emplace_back();  // empty __VA_ARGS__
    if (args.size() != m.params.size()) {
      std::string want = std::to_string(named) + (m.variadic ? " or more" : "");
      error(use.loc, "macro '" + name + "' takes " + want + " argument" +
                         (named == 1 && !m.variadic ? "" : "s") + ", but " +
                         std::to_string(args.size()) + " given");
      return false;
    }
    return true;
  }

  /// The replacement of one use of `m`: parameters substituted (expanded,
  /// except next to `#` and `##`), `#` and `##` applied, every token given
  /// hide set `hs`. Body tokens report at `use`; argument tokens keep theirs.
  std::vector<PTok> subst(const Macro& m, const std::string& name,
                          const std::vector<std::vector<PTok>>& args, std::uint32_t hs,
                          const Token& use) {
    std::vector<PTok> os;
    std::vector<std::optional<std::vector<PTok>>> expanded(args.size());
    auto param = [&](const Token& t) -> int {
      if (!m.function_like || !is_word(t.kind)) return -1;
      for (std::size_t k = 0; k < m.params.size(); ++k) {
        if (m.params[k] == t.text) return static_cast<int>(k);
      }
      return -1;
    };
    auto body_tok = [&](const Token& bt) {
      Token t = bt;
      t.loc = use.loc;
      t.line_start = false;
      return PTok{t, 0};
    };
    auto expanded_arg = [&](int k) -> const std::vector<PTok>& {
      if (!expanded[k]) {
        std::deque<PTok> in(args[k].begin(), args[k].end());
        std::vector<PTok> v;
        expand(in, v);
        expanded[k] = std::move(v);
      }
      return *expanded[k];
    };
    // True while the output ends in an empty argument that a `##` follows:
    // the C standard's placemarker, which pastes with nothing.
    bool placemarker = false;
    const std::vector<Token>& body = m.body;
    for (std::size_t i = 0; i < body.size(); ++i) {
      const Token& bt = body[i];
      int k = -1;
      if (m.function_like && bt.kind == Tok::kHash && i + 1 < body.size() &&
          (k = param(body[i + 1])) >= 0) {
        os.push_back(PTok{stringize(args[k], use), 0});
        placemarker = false;
        ++i;
        continue;
      }
      if (bt.kind == Tok::kHashHash && i + 1 < body.size()) {
        const Token& rhs = body[++i];
        std::vector<PTok> right;
        if ((k = param(rhs)) >= 0) {
          right = args[k];
        } else {
          right.push_back(body_tok(rhs));
        }
        if (right.empty()) continue;  // pasting with a placemarker changes nothing
        if (placemarker || os.empty()) {
          os.insert(os.end(), right.begin(), right.end());
          placemarker = false;
          continue;
        }
        std::optional<Token> pasted = paste(os.back().t, right.front().t, use);
        if (pasted) {
          os.back().t = *pasted;
          os.insert(os.end(), right.begin() + 1, right.end());
        } else {
          os.insert(os.end(), right.begin(), right.end());
        }
        continue;
      }
      if ((k = param(bt)) >= 0) {
        bool before_paste = i + 1 < body.size() && body[i + 1].kind == Tok::kHashHash;
        const std::vector<PTok>& a = before_paste ? args[k] : expanded_arg(k);
        std::size_t first = os.size();
        os.insert(os.end(), a.begin(), a.end());
        if (os.size() > first) os[first].t.space_before = bt.space_before;
        placemarker = before_paste && a.empty();
        continue;
      }
      os.push_back(body_tok(bt));
      placemarker = false;
    }
    spend(os.size(), use.loc);
    (void)name;
    for (PTok& t : os) t.hs = hs_union(t.hs, hs);
    return os;
  }

  /// `#param`: the argument's spelling as a string literal.
  Token stringize(const std::vector<PTok>& arg, const Token& use) {
    std::string text = "\"";
    for (std::size_t k = 0; k < arg.size(); ++k) {
      const Token& t = arg[k].t;
      if (k > 0 && t.space_before) text += ' ';
      for (char c : t.text) {
        if (t.kind == Tok::kString && (c == '"' || c == '\\')) text += '\\';
        text += c;
      }
    }
    text += "\"";
    std::vector<Token> toks;
    if (!lex_made(text, use.loc, toks) || toks.size() != 1) {
      error(use.loc, "'#' makes an invalid string literal");
    }
    if (toks.empty()) {
      Token t = use;
      t.kind = Tok::kString;
      return t;
    }
    return toks[0];
  }

  /// `a ## b`: one token spelled as both together; an error otherwise.
  std::optional<Token> paste(const Token& a, const Token& b, const Token& use) {
    std::string text = std::string(a.text) + std::string(b.text);
    std::vector<Token> toks;
    if (!lex_made(text, use.loc, toks) || toks.size() != 1) {
      error(use.loc, "pasting '" + std::string(a.text) + "' and '" + std::string(b.text) +
                         "' does not give a valid token");
      return std::nullopt;
    }
    Token t = toks[0];
    t.loc = a.loc;
    t.space_before = a.space_before;
    return t;
  }

  /// The tokens of a directive's arguments from `from` on, macro-expanded.
  std::vector<Token> expand_args(const std::vector<Token>& args, std::size_t from) {
    std::deque<PTok> in;
    for (std::size_t k = from; k < args.size(); ++k) in.push_back(PTok{args[k], 0});
    std::vector<PTok> out;
    expand(in, out);
    std::vector<Token> toks;
    for (PTok& t : out) toks.push_back(std::move(t.t));
    return toks;
  }

  // --- directives -----------------------------------------------------------

  void directive(std::uint32_t file, const Token& hash, const std::vector<Token>& args,
                 std::size_t cond_base) {
    if (args.empty()) return;  // the null directive
    const Token& name_tok = args[0];
    std::string name(name_tok.text);
    if (!is_word(name_tok.kind)) {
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
      if (args.size() < 2 || !is_word(args[1].kind)) {
        error(args.size() < 2 ? hash.loc : args[1].loc, "macro name must be an identifier");
        return;
      }
      extra_tokens(args, 2, name);
      std::string key(args[1].text);
      if (key == "__LINE__" || key == "__FILE__") {
        error(args[1].loc, "cannot undefine '" + key + "'");
        return;
      }
      macros_.erase(key);
    } else if (name == "line") {
      line_directive(file, hash, args);
    } else if (name == "pragma") {
      if (args.size() >= 2 && args[1].text == "once") once_.insert(sources_.name(file));
      // Other pragmas are ignored, as in C.
    } else if (name == "error" || name == "warning") {
      std::string text;
      for (std::size_t k = 1; k < args.size(); ++k) {
        if (k > 1 && args[k].space_before) text += ' ';
        text += std::string(args[k].text);
      }
      if (name == "error") {
        error(hash.loc, "#error " + text);
      } else {
        diags_.warning(sources_, hash.loc, "#warning " + text);
      }
    } else if (name == "ident" || name == "sccs") {
      // Version strings for the object file, in C; nothing to do here.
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
    if (args.size() < 2 || !is_word(args[1].kind)) {
      error(args.size() < 2 ? hash.loc : args[1].loc, "macro name must be an identifier");
      return false;
    }
    extra_tokens(args, 2, name);
    bool defined = macros_.count(std::string(args[1].text)) != 0;
    return name == "ifdef" ? defined : !defined;
  }

  void define(const std::vector<Token>& args, const Token& hash) {
    if (args.size() < 2 || !is_word(args[1].kind)) {
      error(args.size() < 2 ? hash.loc : args[1].loc, "macro name must be an identifier");
      return;
    }
    const Token& name = args[1];
    std::string key(name.text);
    if (key == "defined" || key == "__LINE__" || key == "__FILE__") {
      error(name.loc, "'" + key + "' cannot be defined as a macro");
      return;
    }
    Macro m;
    m.loc = name.loc;
    std::size_t body = 2;
    if (args.size() > 2 && args[2].kind == Tok::kLParen && !args[2].space_before) {
      m.function_like = true;
      std::size_t k = 3;
      bool closed = false;
      while (k < args.size()) {
        const Token& t = args[k];
        if (t.kind == Tok::kRParen && m.params.empty()) {
          closed = true;
          ++k;
          break;
        }
        if (k + 2 < args.size() && t.kind == Tok::kDot && args[k + 1].kind == Tok::kDot &&
            args[k + 2].kind == Tok::kDot) {
          m.variadic = true;
          m.params.push_back("__VA_ARGS__");
          k += 3;
        } else if (is_word(t.kind) && t.text != "__VA_ARGS__") {
          if (std::find(m.params.begin(), m.params.end(), t.text) != m.params.end()) {
            error(t.loc, "duplicate macro parameter '" + std::string(t.text) + "'");
            return;
          }
          m.params.emplace_back(t.text);
          ++k;
        } else {
          error(t.loc, "expected a parameter name in macro parameter list");
          return;
        }
        if (k < args.size() && args[k].kind == Tok::kRParen) {
          closed = true;
          ++k;
          break;
        }
        if (k < args.size() && args[k].kind == Tok::kComma && !m.variadic) {
          ++k;
          continue;
        }
        error(k < args.size() ? args[k].loc : t.loc,
              m.variadic ? "expected ')' after '...'" : "expected ',' or ')' in macro parameters");
        return;
      }
      if (!closed) {
        error(args[2].loc, "missing ')' in macro parameter list");
        return;
      }
      body = k;
    }
    m.body.assign(args.begin() + static_cast<std::ptrdiff_t>(body), args.end());
    if (!m.body.empty() &&
        (m.body.front().kind == Tok::kHashHash || m.body.back().kind == Tok::kHashHash)) {
      const Token& at = m.body.front().kind == Tok::kHashHash ? m.body.front() : m.body.back();
      error(at.loc, "'##' cannot appear at either end of a macro expansion");
      return;
    }
    if (m.function_like) {
      for (std::size_t k = 0; k < m.body.size(); ++k) {
        const Token& t = m.body[k];
        bool param_next = k + 1 < m.body.size() && std::find(m.params.begin(), m.params.end(),
                                                             m.body[k + 1].text) != m.params.end();
        if (t.kind == Tok::kHash && !param_next) {
          error(t.loc, "'#' is not followed by a macro parameter");
          return;
        }
      }
    }
    for (const Token& t : m.body) {
      if (t.text == "__VA_ARGS__" && !m.variadic) {
        error(t.loc, "__VA_ARGS__ can only appear in the expansion of a variadic macro");
        return;
      }
    }
    auto it = macros_.find(key);
    if (it != macros_.end() && !same_macro(it->second, m)) {
      diags_.warning(sources_, name.loc, "'" + key + "' macro redefined");
    }
    macros_[key] = std::move(m);
  }

  static bool same_macro(const Macro& a, const Macro& b) {
    if (a.function_like != b.function_like || a.params != b.params) return false;
    if (a.body.size() != b.body.size()) return false;
    for (std::size_t i = 0; i < a.body.size(); ++i) {
      if (a.body[i].text != b.body[i].text) return false;
      if (i > 0 && a.body[i].space_before != b.body[i].space_before) return false;
    }
    return true;
  }

  /// `#line N ["file"]`: the next line is line N (of "file").
  void line_directive(std::uint32_t file, const Token& hash, const std::vector<Token>& args) {
    std::vector<Token> e = expand_args(args, 1);
    if (e.empty() || e[0].kind != Tok::kNumber ||
        e[0].text.find_first_not_of("0123456789") != std::string_view::npos) {
      error(e.empty() ? hash.loc : e[0].loc, "#line expects a positive line number");
      return;
    }
    double n = e[0].number;
    if (!(n >= 1 && n <= 2147483647)) {
      error(e[0].loc, "#line number out of range");
      return;
    }
    std::string name = sources_.presumed(hash.loc).name;
    if (e.size() >= 2) {
      if (e[1].kind != Tok::kString) {
        error(e[1].loc, "invalid file name in #line");
        return;
      }
      name = e[1].value;
      if (e.size() > 2) {
        diags_.warning(sources_, e[2].loc, "extra tokens at end of #line directive");
      }
    }
    std::uint32_t last_line = args.back().loc.file == file ? args.back().loc.line : hash.loc.line;
    sources_.add_line_mark(file, last_line + 1, static_cast<std::uint32_t>(n), name);
  }

  // --- #include -----------------------------------------------------------

  void include(std::uint32_t file, const Token& hash, const std::vector<Token>& args,
               bool expanded = false) {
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
      while (k < args.size() && args[k].kind != Tok::kGt) {
        if (k > 2 && args[k].space_before) name += ' ';
        name += std::string(args[k].text);
        ++k;
      }
      if (k == args.size()) {
        error(args[1].loc, "missing '>' in #include");
        return;
      }
      used = k + 1;
    } else if (is_word(args[1].kind) && !expanded) {
      // #include MACRO: the macro's expansion names the file.
      std::vector<Token> e = expand_args(args, 1);
      e.insert(e.begin(), args[0]);
      if (e.size() < 2) {
        error(args[1].loc, "#include expects \"FILENAME\" or <FILENAME>");
        return;
      }
      return include(file, hash, e, true);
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

  // --- #if expressions: C constant expressions (values are doubles, so 1.5 works
  // too; the bitwise operators and % use their integer parts), and `defined`.

  bool eval_if(const std::vector<Token>& args, const Token& hash) {
    // `defined X` and `defined(X)` first, then macro expansion of the rest.
    std::deque<PTok> in;
    for (std::size_t k = 1; k < args.size(); ++k) {
      const Token& t = args[k];
      if (t.kind == Tok::kIdentifier && t.text == "defined") {
        std::size_t j = k + 1;
        bool paren = j < args.size() && args[j].kind == Tok::kLParen;
        if (paren) ++j;
        if (j < args.size() && is_word(args[j].kind)) {
          Token v = args[j];
          v.kind = Tok::kNumber;
          v.number = macros_.count(std::string(args[j].text)) ? 1 : 0;
          in.push_back(PTok{v, 0});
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
      in.push_back(PTok{t, 0});
    }
    std::vector<PTok> expanded;
    expand(in, expanded);
    std::vector<Token> expr;
    for (PTok& t : expanded) expr.push_back(std::move(t.t));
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
      double v = bit_or();
      while (accept(Tok::kAndAnd)) {
        double r = bit_or();
        v = (v != 0 && r != 0) ? 1 : 0;
      }
      return v;
    }
    // The bitwise operators work on the values as integers, as C's do.
    static long long as_int(double v) { return static_cast<long long>(v); }
    double bit_or() {
      double v = bit_xor();
      while (accept(Tok::kPipe)) v = static_cast<double>(as_int(v) | as_int(bit_xor()));
      return v;
    }
    double bit_xor() {
      double v = bit_and();
      while (accept(Tok::kCaret)) v = static_cast<double>(as_int(v) ^ as_int(bit_and()));
      return v;
    }
    double bit_and() {
      double v = equality();
      while (accept(Tok::kAmp)) v = static_cast<double>(as_int(v) & as_int(equality()));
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
      double v = shift();
      while (true) {
        if (accept(Tok::kLt)) {
          v = v < shift() ? 1 : 0;
        } else if (accept(Tok::kLe)) {
          v = v <= shift() ? 1 : 0;
        } else if (accept(Tok::kGt)) {
          v = v > shift() ? 1 : 0;
        } else if (accept(Tok::kGe)) {
          v = v >= shift() ? 1 : 0;
        } else {
          return v;
        }
      }
    }
    double shift() {
      double v = additive();
      while (true) {
        bool left = accept(Tok::kShl);
        if (!left && !accept(Tok::kShr)) return v;
        long long by = as_int(additive());
        if (by < 0 || by > 62) {
          fail(toks[pos - 1].loc, "shift count out of range in #if");
          return 0;
        }
        v = static_cast<double>(left ? as_int(v) * (1LL << by) : as_int(v) >> by);
        if (!(v > -1e15 && v < 1e15)) v = 0;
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
      } else if (accept(Tok::kTilde)) {
        v = static_cast<double>(~as_int(unary()));
      } else if (accept(Tok::kLParen)) {
        v = ternary();
        if (!accept(Tok::kRParen)) fail(here(), "expected ')' in #if");
      } else if (pos < toks.size() && toks[pos].kind == Tok::kNumber) {
        v = toks[pos++].number;
      } else if (pos < toks.size() && is_word(toks[pos].kind)) {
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
  std::vector<std::vector<std::string>> hs_sets_;  // hide sets by id; 0 is empty
  std::map<std::vector<std::string>, std::uint32_t> hs_ids_;
  std::vector<Conditional> conds_;
  std::vector<std::uint32_t> stack_;  // including files, outermost first
  std::set<std::string> once_;
  std::vector<Token> out_;
  std::size_t total_bytes_ = 0;
  std::size_t work_ = 0;
  int include_count_ = 0;
};

}  // namespace

std::vector<Token> preprocess(SourceManager& sources, std::uint32_t main_file,
                              const VirtualFiles& includes, Diagnostics& diags,
                              const Limits& limits) {
  return Preprocessor(sources, includes, diags, limits).run(main_file);
}

}  // namespace relief::lang
