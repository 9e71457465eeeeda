// A scene's shaders compiled the way the renderer compiles them: one shader
// reference with the object's parameters and its object space, and the check
// of every reference a scene's objects make. The coordinator refuses a job
// whose shaders do not compile (check_shaders) without linking the renderer;
// the renderer compiles each object's shaders through compile_ref, so the two
// can never disagree about what compiles. compile_ref also refuses what would
// compile but crash or hang a worker: a shader of the wrong kind for its
// slot, a parameter the shader does not declare or of the wrong type, and a
// shader whose probe evaluations run past the instruction budget.
#pragma once

#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "proto/scene.h"
#include "shaders/compile/compile.h"
#include "shaders/lang/diagnostics.h"
#include "shaders/range/transform.h"

namespace relief::scene {

/// One shader error found by check_shaders: the object and slot it belongs
/// to, and the compiler's diagnostic (file, line, column, rendered text).
struct ShaderError {
  std::string path;  ///< e.g. "objects[1].displacement", "objects[0].surface.params.Km"
  std::string file, message, text;
  int line = 0, column = 0;
};

/// What compile_ref throws: the rendered diagnostics as what(), and the
/// diagnostics themselves for their file, line and column.
struct ShaderCompileError : std::runtime_error {
  explicit ShaderCompileError(const lang::Diagnostics& d, std::string where_in_ref = "")
      : std::runtime_error(d.to_string()), diagnostics(d), where(std::move(where_in_ref)) {}
  lang::Diagnostics diagnostics;
  /// The JSON path of the bad value below the shader reference, e.g.
  /// ".params.Km" or ".shader"; empty when the shader's text is at fault.
  std::string where;
};

/// How many instructions one evaluation of a shader may run: the evaluators'
/// budget (tape::EvalOptions), which the probe uses too, so that what the
/// probe accepts the renderer runs.
std::uint64_t instruction_budget();

/// Compiles the shader `ref` names (with its parameters; "object" and
/// "shader" space are `to_object`, world to object) for `lights` non-ambient
/// lights, for the slot of kind `slot`. A reference that names no shader
/// compiles `fallback` as "builtin.sl". Throws ShaderCompileError when it
/// does not compile, when the shader is not of kind `slot`, when a parameter
/// is not one the shader declares or not of its type (a number for float, a
/// number or 3 numbers for point, vector, normal and color, a string for
/// string), and when probe evaluations (a few points, in double, under
/// instruction_budget()) run past the budget: then the diagnostic points at
/// the loop that ran away. `probed` (nullptr: always probe) holds the
/// references already probed, by shader, slot and parameters: objects that
/// share them are probed once, so that 10,000 objects do not cost 50,000
/// probe evaluations.
shading::CompiledShader compile_ref(const Scene& s, const ShaderRef& ref, const char* fallback,
                                    int lights, const Matrix4& to_object, lang::ShaderKind slot,
                                    std::set<std::string>* probed = nullptr);

/// Compiles every shader the scene's objects use, as render would (with
/// their parameters, kinds and probes), without building any geometry.
/// Empty: all compile.
std::vector<ShaderError> check_shaders(const Scene& s);

}  // namespace relief::scene
