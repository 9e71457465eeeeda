// Constant folding of checked expressions: the values of shader parameter
// defaults for ShaderInfo, and a reference for the lowering's folder.
#pragma once

#include <optional>
#include <string>

#include "shaders/lang/ast.h"
#include "shaders/range/vec3.h"

namespace relief::lang {

/// A compile-time value: a float or bool (v[0]), a triple (v), or a string.
struct ConstValue {
  Type type = Type::kFloat;
  Vec3<double> v;
  std::string text;

  bool operator==(const ConstValue&) const = default;
};

/// Folds a *checked* expression made of literals, PI, operators, conversions,
/// constructors in the current space and pure math built-ins. Returns nullopt
/// for anything else (variables, derivatives, noise, named spaces) and for
/// results that are not finite.
std::optional<ConstValue> fold_constant(const Expr& e);

/// "0.1", "(1, 2, 3)", "\"rgb\"".
std::string to_string(const ConstValue& value);

}  // namespace relief::lang
