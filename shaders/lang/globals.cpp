// The table of shader globals per kind (RISpec 3.2, trimmed to what relief
// renders).
#include "shaders/lang/globals.h"

#include <array>

namespace relief::lang {
namespace {

constexpr std::uint8_t kD = kind_bit(ShaderKind::kDisplacement);
constexpr std::uint8_t kS = kind_bit(ShaderKind::kSurface);
constexpr std::uint8_t kL = kind_bit(ShaderKind::kLight);

constexpr std::array<GlobalInfo, static_cast<std::size_t>(GlobalId::kCount)> kGlobals = {{
    {GlobalId::kP, "P", Type::kPoint, Detail::kVarying, kD | kS | kL, kD, false},
    {GlobalId::kN, "N", Type::kNormal, Detail::kVarying, kD | kS | kL, kD | kS, false},
    {GlobalId::kNg, "Ng", Type::kNormal, Detail::kVarying, kD | kS, 0, false},
    {GlobalId::kI, "I", Type::kVector, Detail::kVarying, kD | kS, 0, false},
    {GlobalId::kE, "E", Type::kPoint, Detail::kUniform, kD | kS | kL, 0, false},
    {GlobalId::kU, "u", Type::kFloat, Detail::kVarying, kD | kS | kL, 0, false},
    {GlobalId::kV, "v", Type::kFloat, Detail::kVarying, kD | kS | kL, 0, false},
    {GlobalId::kDu, "du", Type::kFloat, Detail::kVarying, kD | kS, 0, false},
    {GlobalId::kDv, "dv", Type::kFloat, Detail::kVarying, kD | kS, 0, false},
    {GlobalId::kS, "s", Type::kFloat, Detail::kVarying, kD | kS | kL, 0, false},
    {GlobalId::kT, "t", Type::kFloat, Detail::kVarying, kD | kS | kL, 0, false},
    {GlobalId::kDPdu, "dPdu", Type::kVector, Detail::kVarying, kD | kS, 0, false},
    {GlobalId::kDPdv, "dPdv", Type::kVector, Detail::kVarying, kD | kS, 0, false},
    {GlobalId::kCs, "Cs", Type::kColor, Detail::kVarying, kS, 0, false},
    {GlobalId::kOs, "Os", Type::kColor, Detail::kVarying, kS, 0, false},
    {GlobalId::kCi, "Ci", Type::kColor, Detail::kVarying, kS, kS, false},
    {GlobalId::kOi, "Oi", Type::kColor, Detail::kVarying, kS, kS, false},
    {GlobalId::kL, "L", Type::kVector, Detail::kVarying, kS | kL, kL, true},
    {GlobalId::kCl, "Cl", Type::kColor, Detail::kVarying, kS | kL, kL, true},
    {GlobalId::kOl, "Ol", Type::kColor, Detail::kVarying, kL, kL, false},
    {GlobalId::kPs, "Ps", Type::kPoint, Detail::kVarying, kL, 0, false},
    {GlobalId::kTime, "time", Type::kFloat, Detail::kUniform, kD | kS | kL, 0, false},
}};

}  // namespace

std::string_view shader_kind_name(ShaderKind kind) {
  switch (kind) {
    case ShaderKind::kDisplacement:
      return "displacement";
    case ShaderKind::kSurface:
      return "surface";
    case ShaderKind::kLight:
      return "light";
  }
  return "?";
}

std::span<const GlobalInfo> all_globals() { return kGlobals; }

const GlobalInfo& global_info(GlobalId id) { return kGlobals.at(static_cast<std::size_t>(id)); }

std::optional<GlobalId> find_global(std::string_view name) {
  for (const GlobalInfo& g : kGlobals) {
    if (g.name == name) return g.id;
  }
  return std::nullopt;
}

}  // namespace relief::lang
