// Type names and the implicit conversion table.
#include "shaders/lang/types.h"

namespace relief::lang {

std::string_view type_name(Type type) {
  switch (type) {
    case Type::kVoid:
      return "void";
    case Type::kBool:
      return "bool";
    case Type::kFloat:
      return "float";
    case Type::kPoint:
      return "point";
    case Type::kVector:
      return "vector";
    case Type::kNormal:
      return "normal";
    case Type::kColor:
      return "color";
    case Type::kString:
      return "string";
    case Type::kError:
      return "<error>";
  }
  return "?";
}

std::string_view detail_name(Detail detail) {
  switch (detail) {
    case Detail::kDefault:
      return "";
    case Detail::kUniform:
      return "uniform";
    case Detail::kVarying:
      return "varying";
  }
  return "";
}

int conversion_cost(Type from, Type to) {
  if (from == to) return 0;
  if (from == Type::kError || to == Type::kError) return 0;
  if (from == Type::kBool && to == Type::kFloat) return 1;
  if (is_spatial(from) && is_spatial(to)) return 1;
  if (from == Type::kFloat && is_triple(to)) return 2;
  if (from == Type::kBool && is_triple(to)) return 3;
  return -1;
}

}  // namespace relief::lang
