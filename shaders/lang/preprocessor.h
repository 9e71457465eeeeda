// Preprocessor: #include against a virtual file set, object-like #define,
// #undef, #ifdef/#ifndef/#if/#elif/#else/#endif, #pragma once, #error.
// Tokens keep the location of the file they came from, so a diagnostic in an
// included file names that file; macro-expanded tokens carry the location of
// the macro's use.
#pragma once

#include <vector>

#include "shaders/lang/diagnostics.h"
#include "shaders/lang/lexer.h"
#include "shaders/lang/limits.h"
#include "shaders/lang/source.h"

namespace relief::lang {

/// Preprocesses `main_file` (already added to `sources`; included files are
/// added as they are read). Returns the token stream, always ending in kEof.
/// Errors go to `diags`; the stream is still usable for error recovery.
std::vector<Token> preprocess(SourceManager& sources, std::uint32_t main_file,
                              const VirtualFiles& includes, Diagnostics& diags,
                              const Limits& limits);

}  // namespace relief::lang
