// One fuzz input run through the whole front end, shared by the libFuzzer
// target (lang_fuzz.cpp) and the corpus replay test (so a crash the fuzzer
// found stays fixed in ordinary builds).
//
// Input format: the main shader text, optionally followed by extra job files,
// each introduced by a line "//@file NAME"; they join the stock library as
// includable files, so the fuzzer can build include graphs and cycles.
#pragma once

#include <cstdlib>
#include <string>
#include <string_view>

#include "shaders/lang/checker.h"
#include "shaders/lang/const_eval.h"
#include "shaders/lang/frontend.h"
#include "shaders/lang/stock_library.h"
#include "shaders/lang/verifier.h"

namespace relief::lang {

/// Runs one input; aborts (a crash for the fuzzer) if an invariant breaks.
inline void run_fuzz_input(std::string_view input) {
  VirtualFiles files = stock_library();
  std::string_view main = input;
  constexpr std::string_view kMarker = "\n//@file ";
  std::size_t at = input.find(kMarker);
  if (at != std::string_view::npos) {
    main = input.substr(0, at);
    std::string_view rest = input.substr(at);
    while (!rest.empty()) {
      rest.remove_prefix(kMarker.size());
      std::size_t eol = rest.find('\n');
      std::string name(rest.substr(0, eol));
      rest = eol == std::string_view::npos ? std::string_view{} : rest.substr(eol + 1);
      std::size_t next = rest.find(kMarker);
      files[name] = std::string(rest.substr(0, next));
      rest = next == std::string_view::npos ? std::string_view{} : rest.substr(next);
    }
  }

  Diagnostics diags;
  std::optional<CheckedProgram> program = compile_frontend("fuzz.sl", main, files, diags);
  std::string text = diags.to_string();  // exercises the renderer
  for (const Diagnostic& d : diags.all()) {
    if (d.line == 0 || d.column == 0 || d.message.empty() || d.file.empty()) std::abort();
  }
  if (program.has_value() == diags.has_errors()) std::abort();
  if (!program) return;
  if (!verify_checked(*program->program).empty()) std::abort();
  for (const ParamInfo& p : program->info.params) {
    if (p.default_value) text += to_string(*p.default_value);
  }
  text += dump(*program->shader().body);
  if (text.empty()) std::abort();
}

}  // namespace relief::lang
