// Type checker: resolves names and calls, types every expression, inserts the
// implicit conversions and rewrites tuples and casts (see ast.h for the
// canonical form it leaves, which verifier.h checks), and enforces the
// language rules: writability, shader-kind globals, loops, returns, recursion.
#pragma once

#include "shaders/lang/ast.h"
#include "shaders/lang/diagnostics.h"

namespace relief::lang {

/// Checks `program` in place. Returns true if it found no error.
bool check(Program& program, const SourceManager& sources, std::uint32_t main_file,
           Diagnostics& diags);

/// The position of the leftmost token of `e` (where a caret for the whole
/// expression belongs).
SourceLoc start_loc(const Expr& e);

}  // namespace relief::lang
