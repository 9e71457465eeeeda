// Parser: preprocessed tokens to an unchecked Program (ast.h). Recursive
// descent with a nesting limit; on a syntax error it reports, skips to the next
// ';' or '}' and goes on, so one run reports several errors.
#pragma once

#include <memory>
#include <vector>

#include "shaders/lang/ast.h"
#include "shaders/lang/diagnostics.h"
#include "shaders/lang/lexer.h"
#include "shaders/lang/limits.h"

namespace relief::lang {

/// `tokens` must end in kEof. Always returns a program (possibly partial);
/// diags.has_errors() says whether it is complete.
std::unique_ptr<Program> parse(const std::vector<Token>& tokens, const SourceManager& sources,
                               Diagnostics& diags, const Limits& limits);

}  // namespace relief::lang
