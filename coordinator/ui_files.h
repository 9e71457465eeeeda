// The dashboard's static files (coordinator/ui/), embedded in the binary at
// build time by cmake/EmbedFiles.cmake: the coordinator serves them at / and
// /ui/NAME with no file on disk and nothing fetched from a network.
#pragma once

#include <cstddef>
#include <string>

namespace relief::coordinator {

struct UiFile {
  const char* name;          ///< e.g. "app.js"
  const char* content_type;  ///< e.g. "text/javascript; charset=utf-8"
  const char* data;
  std::size_t size;
};

/// The embedded file of that name; nullptr when there is none.
const UiFile* find_ui_file(const std::string& name);

}  // namespace relief::coordinator
