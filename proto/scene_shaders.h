// A scene's shaders compiled the way the renderer compiles them: one shader
// reference with the object's parameters and its object space, and the check
// of every reference a scene's objects make. The coordinator refuses a job
// whose shaders do not compile (check_shaders) without linking the renderer;
// the renderer compiles each object's shaders through compile_ref, so the two
// can never disagree about what compiles.
#pragma once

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
  std::string path;  ///< e.g. "objects[1].displacement"
  std::string file, message, text;
  int line = 0, column = 0;
};

/// What compile_ref throws: the rendered diagnostics as what(), and the
/// diagnostics themselves for their file, line and column.
struct ShaderCompileError : std::runtime_error {
  explicit ShaderCompileError(const lang::Diagnostics& d)
      : std::runtime_error(d.to_string()), diagnostics(d) {}
  lang::Diagnostics diagnostics;
};

/// Compiles the shader `ref` names (with its parameters; "object" and
/// "shader" space are `to_object`, world to object) for `lights` non-ambient
/// lights. A reference that names no shader compiles `fallback` as
/// "builtin.sl". Throws ShaderCompileError when it does not compile.
shading::CompiledShader compile_ref(const Scene& s, const ShaderRef& ref, const char* fallback,
                                    int lights, const Matrix4& to_object);

/// Compiles every shader the scene's objects use, as render would (with
/// their parameters), without building any geometry. Empty: all compile.
std::vector<ShaderError> check_shaders(const Scene& s);

}  // namespace relief::scene
