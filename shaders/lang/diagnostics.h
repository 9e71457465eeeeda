// Compiler diagnostics: a collector of errors and warnings with structured
// access (file, line, column, message) for the HTTP API, and the text
// rendering that is a contract (docs/shading-language.md, "Diagnostics"):
//
//   file:line:col: error: message
//   <the source line>
//   <spaces, tabs copied from the source line>^
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "shaders/lang/source.h"

namespace relief::lang {

enum class Severity { kError, kWarning };

/// One diagnostic, self-contained: it keeps a copy of its source line so it can
/// be rendered after the sources are gone.
struct Diagnostic {
  Severity severity = Severity::kError;
  std::string file;
  std::uint32_t line = 1;    ///< 1-based
  std::uint32_t column = 1;  ///< 1-based, in bytes; a tab counts as one column
  std::string message;
  std::string source_line;  ///< the text of `line`, without newline

  /// The three-line rendering (two lines when the source line is unknown).
  std::string to_string() const;
};

/// Collects diagnostics of one compilation. Errors beyond `max_errors` are
/// dropped and replaced by a single "too many errors" entry; the front end
/// stops early once `saturated()`.
class Diagnostics {
 public:
  explicit Diagnostics(std::size_t max_errors = 50) : max_errors_(max_errors) {}

  void add(Diagnostic diagnostic);
  /// Reports at `loc`, looking up file name and source line in `sources`.
  void error(const SourceManager& sources, SourceLoc loc, std::string message);
  void warning(const SourceManager& sources, SourceLoc loc, std::string message);

  const std::vector<Diagnostic>& all() const { return list_; }
  std::size_t error_count() const { return errors_; }
  std::size_t warning_count() const { return list_.size() - errors_; }
  bool has_errors() const { return errors_ > 0; }
  /// True once the error limit was hit; later errors are discarded.
  bool saturated() const { return saturated_; }
  /// The first error, or nullptr.
  const Diagnostic* first_error() const;

  /// Every diagnostic rendered, in report order, each ending in a newline.
  std::string to_string() const;
  void clear();

 private:
  void report(Severity severity, const SourceManager& sources, SourceLoc loc, std::string message);

  std::size_t max_errors_;
  std::size_t errors_ = 0;
  bool saturated_ = false;
  std::vector<Diagnostic> list_;
};

}  // namespace relief::lang
