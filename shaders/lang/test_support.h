// Helpers shared by the lang/*_test.cpp files (tests only).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "shaders/lang/checker.h"
#include "shaders/lang/frontend.h"
#include "shaders/lang/parser.h"
#include "shaders/lang/preprocessor.h"
#include "shaders/lang/stock_library.h"
#include "shaders/lang/verifier.h"

namespace relief::lang::testing {

/// One front-end run over `source` named "test.sl".
struct Run {
  Diagnostics diags;
  std::optional<CheckedProgram> program;

  bool ok() const { return program.has_value(); }
  /// "line:col: message" of every error, in order.
  std::vector<std::string> errors() const {
    std::vector<std::string> out;
    for (const Diagnostic& d : diags.all()) {
      if (d.severity == Severity::kError) {
        out.push_back(std::to_string(d.line) + ":" + std::to_string(d.column) + ": " + d.message);
      }
    }
    return out;
  }
  std::string text() const { return diags.to_string(); }
};

inline std::unique_ptr<Run> compile(std::string_view source,
                                    const VirtualFiles& files = stock_library(),
                                    const Limits& limits = {}, std::string_view name = "test.sl") {
  auto run = std::make_unique<Run>();
  run->program = compile_frontend(name, source, files, run->diags, limits);
  // Every program that checks must be in the canonical form of ast.h.
  if (run->program) {
    std::string problem = verify_checked(*run->program->program);
    if (!problem.empty()) ADD_FAILURE() << "not canonical: " << problem << "\n" << source;
  }
  return run;
}

/// Parse only (no checking): the unchecked program plus its sources.
struct Parsed {
  SourceManager sources;
  Diagnostics diags;
  std::unique_ptr<Program> program;
};

inline std::unique_ptr<Parsed> parse_only(std::string_view source, const Limits& limits = {}) {
  auto p = std::make_unique<Parsed>();
  std::uint32_t file = p->sources.add("test.sl", source);
  std::vector<Token> tokens = preprocess(p->sources, file, stock_library(), p->diags, limits);
  p->program = parse(tokens, p->sources, p->diags, limits);
  return p;
}

/// The first statement of the shader body.
inline const Stmt& first_stmt(const CheckedProgram& p) { return *p.shader().body->stmts.at(0); }

}  // namespace relief::lang::testing
