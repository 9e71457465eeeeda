// Shader compilation: source -> checked AST (shaders/lang) -> specialized tape
// (shaders/tape), with one dead-code-eliminated tape per pass:
//   bound  P only              (bounding boxes, range domains)
//   hit    P and N             (the hit point and its normal, Dual)
//   shade  Ci and Oi           (surface shading, float)
// Lowering inlines user functions, folds the instance's parameter values,
// scalarizes triples and turns break/continue/return into flags so that all
// control flow is structured.
#pragma once

#include <array>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "shaders/lang/diagnostics.h"
#include "shaders/lang/globals.h"
#include "shaders/lang/source.h"
#include "shaders/lang/types.h"
#include "shaders/range/texture_bounds.h"
#include "shaders/range/transform.h"
#include "shaders/tape/tape.h"

namespace relief::shading {

/// The shader globals du and dv (the filter widths that filterwidth(),
/// filterstep() and area() scale derivatives by): one constant, folded into
/// every tape, so that a shader that reads them defines one surface in every
/// evaluation, range or point, direct or tessellated, which its cells' boxes
/// bound.
inline constexpr double kFilterWidth = 1e-3;

using relief::identity4;
using relief::inverse4;
using relief::Matrix4;

/// A parameter value given by the scene (overrides the shader's default).
struct ParamValue {
  std::vector<double> v;  ///< 1 value for float, 3 for triples
  std::string text;       ///< for string parameters
};

struct CompileOptions {
  std::map<std::string, ParamValue, std::less<>> params;
  /// What attribute(name, v) finds: the object's "attributes" of the scene
  /// (docs/scene-format.md).
  std::map<std::string, ParamValue, std::less<>> attributes;
  /// Named spaces as current(world)-to-space matrices: "object", "shader",
  /// "camera". Missing ones are the identity.
  std::map<std::string, Matrix4, std::less<>> to_space;
  /// Number of non-ambient lights seen by illuminance/diffuse/specular.
  int lights = 0;
  /// Largest tape the lowering may emit (inlining can blow up).
  std::size_t max_instructions = 200000;
  /// The caller binds N of unit length to a displacement shader (every base
  /// shape of the renderer does): normalize(N) of the unchanged global then
  /// lowers to N itself, 9 instructions less, and under ranges no
  /// widening by a second normalization.
  bool unit_normal = false;
  /// The global `time` (the scene's frame / fps): folded in as a constant.
  double time = 0;
  /// Binds a texture() file name: sets slot.map (and the scene's default
  /// options for it) or returns false with `error` (a missing or unreadable
  /// file). Unset: lookups compile without maps and read 0, which is what
  /// checks that evaluate no texels (shader check, job validation) want.
  std::function<bool(const std::string& name, texture::Slot& slot, std::string& error)> textures;
};

struct CompiledShader {
  lang::ShaderKind kind = lang::ShaderKind::kDisplacement;
  std::string name;
  tape::Tape full;   ///< every output
  tape::Tape bound;  ///< P only
  tape::Tape hit;    ///< P and N
  tape::Tape shade;  ///< Ci and Oi
  bool uses_derivatives = false;
};

/// Compiles one shader file. Errors (front end and lowering) go to `diags`
/// in the `file:line:col: error: message` format; nullopt when any occurred.
std::optional<CompiledShader> compile_shader(std::string_view file_name, std::string_view source,
                                             const lang::VirtualFiles& includes,
                                             lang::Diagnostics& diags,
                                             const CompileOptions& options = {});

/// Input names the lowering uses: "P.x" "P.y" "P.z", "u", "du", ...; lights:
/// "L0.x" (vector from P to light 0), "Cl0.x" (its colour, shadowed), and
/// "ambient.x".
std::string component_name(std::string_view base, int component);

}  // namespace relief::shading
