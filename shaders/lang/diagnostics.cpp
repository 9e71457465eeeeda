// Diagnostics collector and its text rendering.
#include "shaders/lang/diagnostics.h"

namespace relief::lang {

std::string Diagnostic::to_string() const {
  std::string out = file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " +
                    (severity == Severity::kError ? "error: " : "warning: ") + message + "\n";
  out += source_line;
  out += "\n";
  // Copy tabs so the caret lines up whatever the terminal's tab width, and
  // skip UTF-8 continuation bytes so a multi-byte character takes one cell.
  std::size_t n = column > 0 ? column - 1 : 0;
  for (std::size_t i = 0; i < n; ++i) {
    unsigned char c = i < source_line.size() ? static_cast<unsigned char>(source_line[i]) : ' ';
    if (c == '\t') {
      out += '\t';
    } else if ((c & 0xC0) != 0x80) {
      out += ' ';
    }
  }
  out += "^\n";
  return out;
}

void Diagnostics::add(Diagnostic diagnostic) {
  if (diagnostic.severity == Severity::kError) {
    if (saturated_) return;
    if (errors_ >= max_errors_) {
      saturated_ = true;
      diagnostic.message = "too many errors (limit " + std::to_string(max_errors_) + "), stopping";
    }
    ++errors_;
  } else if (saturated_) {
    return;
  }
  list_.push_back(std::move(diagnostic));
}

void Diagnostics::report(Severity severity, const SourceManager& sources, SourceLoc loc,
                         std::string message) {
  Diagnostic d;
  d.severity = severity;
  d.message = std::move(message);
  if (loc.file < sources.size()) {
    const std::uint32_t physical = loc.line == 0 ? 1 : loc.line;
    SourceManager::Presumed where = sources.presumed(SourceLoc{loc.file, physical, 0, 0});
    d.file = where.name;
    d.line = where.line;
    d.column = loc.column == 0 ? 1 : loc.column;
    d.source_line = std::string(sources.line_text(loc.file, physical));
  } else {
    d.file = "<unknown>";
  }
  add(std::move(d));
}

void Diagnostics::error(const SourceManager& sources, SourceLoc loc, std::string message) {
  report(Severity::kError, sources, loc, std::move(message));
}

void Diagnostics::warning(const SourceManager& sources, SourceLoc loc, std::string message) {
  report(Severity::kWarning, sources, loc, std::move(message));
}

const Diagnostic* Diagnostics::first_error() const {
  for (const Diagnostic& d : list_) {
    if (d.severity == Severity::kError) return &d;
  }
  return nullptr;
}

std::string Diagnostics::to_string() const {
  std::string out;
  for (const Diagnostic& d : list_) out += d.to_string();
  return out;
}

void Diagnostics::clear() {
  list_.clear();
  errors_ = 0;
  saturated_ = false;
}

}  // namespace relief::lang
