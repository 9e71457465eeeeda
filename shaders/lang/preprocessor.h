// Preprocessor: the C preprocessor as RenderMan shader compilers use it.
// #include against a virtual file set (never the filesystem), object-like and
// function-like #define (with `#`, `##` and `...`/__VA_ARGS__), #undef,
// #ifdef/#ifndef/#if/#elif/#else/#endif with C constant expressions and
// `defined`, #line, #pragma once, #error, __LINE__ and __FILE__.
//
// Expansion follows the C standard's rescanning rules (Prosser's hide-set
// algorithm), so a macro never expands inside its own expansion.
//
// Locations: a token keeps the file, line and column it was written at. A
// token that comes from a macro's body reports at the outermost use of the
// macro in the file being read, and a token passed as a macro argument keeps
// its own place, so a diagnostic always points into the user's text.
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
