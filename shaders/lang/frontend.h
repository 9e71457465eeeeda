// The front end's single entry point: source text in, a type-checked AST and a
// ShaderInfo summary out (or diagnostics). No filesystem access: includes
// resolve against the VirtualFiles the caller passes (see stock_library.h).
//
//   relief::lang::Diagnostics diags;
//   auto program = relief::lang::compile_frontend("wave.sl", text,
//                                                 relief::lang::stock_library(), diags);
//   if (!program) { std::cerr << diags.to_string(); return 1; }
//   program->info.kind, program->info.params, program->program->shader->body ...
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "shaders/lang/ast.h"
#include "shaders/lang/const_eval.h"
#include "shaders/lang/diagnostics.h"
#include "shaders/lang/limits.h"
#include "shaders/lang/source.h"

namespace relief::lang {

struct ParamInfo {
  std::string name;
  Type type = Type::kFloat;
  Detail detail = Detail::kDefault;
  bool is_output = false;
  /// The default folded to a constant; nullopt when it is not foldable (it
  /// reads a global, uses noise, a named space, ...): the lowering then
  /// evaluates `decl->default_value`.
  std::optional<ConstValue> default_value;
  /// For an array parameter (`float w[4] = {...}`): its length (-1 for a
  /// non-array), and the default's elements folded, when every one folds.
  int array_size = -1;
  std::optional<std::vector<ConstValue>> default_elements;
  const ParamDecl* decl = nullptr;
  const Symbol* symbol = nullptr;
};

struct ShaderInfo {
  ShaderKind kind = ShaderKind::kDisplacement;
  std::string name;
  std::vector<ParamInfo> params;
  /// Globals read and written by the shader, including through the user
  /// functions it calls.
  GlobalSet reads, writes;
  /// User functions reachable from the shader body, in source order.
  std::vector<const FunctionDecl*> functions;

  const ParamInfo* find_param(std::string_view name) const;
};

/// The result of a successful front-end run. Movable; the AST points into
/// `sources` (for locations) and into `program->symbols`.
struct CheckedProgram {
  SourceManager sources;
  std::unique_ptr<Program> program;
  ShaderInfo info;

  const ShaderDecl& shader() const { return *program->shader; }
};

/// Preprocesses, parses and checks `source` (named `file_name` in messages).
/// Returns nullopt when there was any error; warnings alone do not fail.
/// Errors and warnings go to `diags` either way.
std::optional<CheckedProgram> compile_frontend(std::string_view file_name, std::string_view source,
                                               const VirtualFiles& includes, Diagnostics& diags,
                                               const Limits& limits = {});

}  // namespace relief::lang
