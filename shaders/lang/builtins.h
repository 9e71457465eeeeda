// The built-in function table: one entry per built-in with its name, a stable
// id (the tape lowering switches on it), flags, and every overload's signature.
// The checker resolves a call to (BuiltinId, overload index); the overload
// index is the position in Builtin::overloads and is stable too as long as
// signatures are only appended.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "shaders/lang/types.h"

namespace relief::lang {

/// Stable ids. Append only; never reorder (tapes and tests depend on them).
enum class BuiltinId : std::uint16_t {
  // math
  kSqrt,
  kInverseSqrt,
  kPow,
  kExp,
  kLog,
  kSin,
  kCos,
  kTan,
  kAsin,
  kAcos,
  kAtan,
  kRadians,
  kDegrees,
  kAbs,
  kSign,
  kMin,
  kMax,
  kFloor,
  kCeil,
  kRound,
  kMod,
  kStep,
  kSmoothstep,
  kFilterstep,
  kClamp,
  kMix,
  kSpline,
  // geometry
  kXcomp,
  kYcomp,
  kZcomp,
  kComp,
  kSetxcomp,
  kSetycomp,
  kSetzcomp,
  kSetcomp,
  kDot,
  kCross,
  kLength,
  kNormalize,
  kDistance,
  kFaceforward,
  kReflect,
  kRefract,
  kPtlined,
  kTransform,
  kVtransform,
  kNtransform,
  // derivatives
  kDu,
  kDv,
  kDeriv,
  kArea,
  kCalculatenormal,
  // noise
  kNoise,
  kSnoise,
  kPnoise,
  kCellnoise,
  // lighting (surface shaders)
  kAmbient,
  kDiffuse,
  kSpecular,
  kPhong,
  // textures
  kTexture,
  // added later: appended, so that the ids above keep their numbers
  kCtransform,
  kRandom,
  kArraylength,
  kRotate,
  kAttribute,
  kTextureinfo,
  kCount,
};

/// How an argument is passed and checked.
enum class ParamClass : std::uint8_t {
  kValue,
  kOutput,  ///< written by the call: the argument must be a writable variable
  kSpace,   ///< a string naming a coordinate space; literals are validated
  kBasis,   ///< a string naming a spline basis; literals are validated
  /// texture()'s optional tail: "name", value pairs; the names are string
  /// literals from texture_options(), each value of the type its name takes.
  kOptions,
  /// A whole array of the parameter's type, of any length ("T[]"): the
  /// argument must name an array of exactly that element type.
  kArray,
};

struct BuiltinParam {
  Type type;
  ParamClass cls = ParamClass::kValue;
};

struct BuiltinOverload {
  Type result;
  std::vector<BuiltinParam> params;
  std::size_t min_args;  ///< fewer than params.size() when trailing params are optional
  bool variadic;         ///< the last parameter repeats: one or more arguments of its type
  /// e.g. "float pow(float, float)", "point spline(string basis, float, point, point, point,
  /// point...)".
  std::string signature(std::string_view name) const;
};

/// Flag bits of Builtin::flags.
enum BuiltinFlag : std::uint32_t {
  kPure = 1u << 0,           ///< no side effects (everything except setxcomp & co.)
  kDiscontinuous = 1u << 1,  ///< may jump: range evaluators set the discontinuity flag
  kDerivative = 1u << 2,     ///< needs derivatives of its argument (Dual evaluation)
  kSurfaceOnly = 1u << 3,    ///< loops over lights: surface shaders only
  kNoise = 1u << 4,
};

struct Builtin {
  BuiltinId id;
  std::string_view name;
  std::uint32_t flags;
  std::vector<BuiltinOverload> overloads;
};

/// Every built-in, indexed by BuiltinId.
std::span<const Builtin> all_builtins();
const Builtin& builtin(BuiltinId id);
/// nullptr if `name` is not a built-in.
const Builtin* find_builtin(std::string_view name);

/// Coordinate spaces accepted by transform & co. and by point "space" (...).
std::span<const std::string_view> coordinate_spaces();
/// Color spaces accepted by color "space" (...).
std::span<const std::string_view> color_spaces();
/// Bases accepted by spline().
std::span<const std::string_view> spline_bases();
/// Option names texture() accepts, and whether the option's value is a
/// string ("filter", "wrap", ...) rather than a float.
std::span<const std::string_view> texture_options();
bool texture_option_is_string(std::string_view name);

}  // namespace relief::lang
