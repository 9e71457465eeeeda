// The checked-form verifier: an independent pass over a program the checker
// accepted, confirming the canonical form ast.h promises and the lowering
// relies on. For tests, the fuzzer, and as an assertion in later passes.
#pragma once

#include <string>

#include "shaders/lang/ast.h"

namespace relief::lang {

/// Checks that a successfully checked program is in the canonical form ast.h
/// promises (every type resolved, conversions explicit, operand types equal,
/// calls resolved, no tuples or casts left). Returns "" or the first
/// violation.
std::string verify_checked(const Program& program);

}  // namespace relief::lang
