// Value types of the shading language and the implicit conversions between them.
#pragma once

#include <cstdint>
#include <string_view>

namespace relief::lang {

/// kBool is the type of comparisons and of ! && ||; it is never spelled in
/// source and converts implicitly to float (0 or 1). kError marks an
/// expression that already failed to check: it converts to anything silently
/// so one mistake gives one message.
enum class Type : std::uint8_t {
  kVoid,
  kBool,
  kFloat,
  kPoint,
  kVector,
  kNormal,
  kColor,
  kString,
  kError,
};

/// `uniform` / `varying` as written; kDefault when neither was.
enum class Detail : std::uint8_t { kDefault, kUniform, kVarying };

std::string_view type_name(Type type);
std::string_view detail_name(Detail detail);

/// point, vector, normal or color.
inline bool is_triple(Type t) {
  return t == Type::kPoint || t == Type::kVector || t == Type::kNormal || t == Type::kColor;
}
/// point, vector or normal: the spatial triples, which convert to one another
/// freely (RSL semantics; only the tag changes).
inline bool is_spatial(Type t) {
  return t == Type::kPoint || t == Type::kVector || t == Type::kNormal;
}
/// float or bool: usable as a condition and in float arithmetic.
inline bool is_scalar(Type t) { return t == Type::kFloat || t == Type::kBool; }

/// Cost of converting `from` to `to` implicitly (assignment, argument, return):
/// 0 identical, 1 bool->float or between spatial triples, 2 float->triple,
/// 3 bool->triple, -1 not allowed. Overload resolution picks the lowest sum.
int conversion_cost(Type from, Type to);

}  // namespace relief::lang
