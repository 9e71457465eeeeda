// Source files of one compilation: the main file and everything it includes.
// The compiler never touches the filesystem; includes resolve only against a
// caller-provided VirtualFiles map (the stock library plus a job's own files).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace relief::lang {

/// A set of include files by name ("relief.h" -> its text). Names are plain
/// keys: "a/b.h" is just a string, and nothing is read from disk.
using VirtualFiles = std::map<std::string, std::string, std::less<>>;

/// A position in a source file. `file` indexes SourceManager; line and column
/// are 1-based, the column counts bytes (a tab is one column). A default
/// location (line 0) means "no location".
struct SourceLoc {
  std::uint32_t file = 0;
  std::uint32_t line = 0;
  std::uint32_t column = 0;
  std::uint32_t offset = 0;  ///< byte offset into the file's text

  bool valid() const { return line != 0; }
};

/// Owns the text of every file loaded during one compilation and maps
/// locations back to file names and source lines.
class SourceManager {
 public:
  /// Adds a file; returns its id. The text is copied and stays at a stable
  /// address for the manager's lifetime (tokens hold string_views into it).
  std::uint32_t add(std::string name, std::string_view text);

  std::size_t size() const { return files_.size(); }
  const std::string& name(std::uint32_t file) const { return files_.at(file)->name; }
  std::string_view text(std::uint32_t file) const { return files_.at(file)->text; }

  /// The text of line `line` (1-based) of `file`, without its newline; empty
  /// when out of range.
  std::string_view line_text(std::uint32_t file, std::uint32_t line) const;

  /// `#line`: from physical line `from_line` of `file` on, lines count from
  /// `presumed_line` and the file is called `presumed_name` in messages.
  void add_line_mark(std::uint32_t file, std::uint32_t from_line, std::uint32_t presumed_line,
                     std::string presumed_name);

  /// The file name and line a diagnostic at `loc` reports: the physical ones,
  /// unless a `#line` directive renumbered them.
  struct Presumed {
    std::string name;
    std::uint32_t line = 0;
  };
  Presumed presumed(SourceLoc loc) const;

 private:
  struct LineMark {
    std::uint32_t from_line;
    std::uint32_t presumed_line;
    std::string presumed_name;
  };
  struct File {
    std::string name;
    std::string text;
    std::vector<std::uint32_t> line_starts;  // byte offset of each line's first char
    std::vector<LineMark> marks;             // #line directives, in order of from_line
  };
  std::vector<std::unique_ptr<File>> files_;
};

}  // namespace relief::lang
