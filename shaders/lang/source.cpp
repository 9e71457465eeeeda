// SourceManager: file table and line lookup for diagnostics.
#include "shaders/lang/source.h"

namespace relief::lang {

std::uint32_t SourceManager::add(std::string name, std::string_view text) {
  auto file = std::make_unique<File>();
  file->name = std::move(name);
  file->text = std::string(text);
  file->line_starts.push_back(0);
  for (std::size_t i = 0; i < file->text.size(); ++i) {
    if (file->text[i] == '\n') file->line_starts.push_back(static_cast<std::uint32_t>(i + 1));
  }
  files_.push_back(std::move(file));
  return static_cast<std::uint32_t>(files_.size() - 1);
}

std::string_view SourceManager::line_text(std::uint32_t file, std::uint32_t line) const {
  if (file >= files_.size()) return {};
  const File& f = *files_[file];
  if (line == 0 || line > f.line_starts.size()) return {};
  std::size_t begin = f.line_starts[line - 1];
  std::size_t end = line < f.line_starts.size() ? f.line_starts[line] : f.text.size();
  std::string_view view(f.text);
  view = view.substr(begin, end - begin);
  while (!view.empty() && (view.back() == '\n' || view.back() == '\r')) view.remove_suffix(1);
  return view;
}

void SourceManager::add_line_mark(std::uint32_t file, std::uint32_t from_line,
                                  std::uint32_t presumed_line, std::string presumed_name) {
  if (file >= files_.size()) return;
  files_[file]->marks.push_back(LineMark{from_line, presumed_line, std::move(presumed_name)});
}

SourceManager::Presumed SourceManager::presumed(SourceLoc loc) const {
  Presumed p;
  if (loc.file >= files_.size()) return p;
  const File& f = *files_[loc.file];
  p.name = f.name;
  p.line = loc.line;
  // The last mark at or before this line decides.
  for (const LineMark& m : f.marks) {
    if (m.from_line > loc.line) break;
    p.name = m.presumed_name;
    p.line = m.presumed_line + (loc.line - m.from_line);
  }
  return p;
}

}  // namespace relief::lang
