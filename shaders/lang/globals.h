// The shader globals (P, N, s, t, Ci, ...) of each shader kind: their types,
// and which kinds may read and write them.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "shaders/lang/types.h"

namespace relief::lang {

enum class ShaderKind : std::uint8_t { kDisplacement, kSurface, kLight };

std::string_view shader_kind_name(ShaderKind kind);

/// Stable ids of the globals; the lowering switches on these. Append only.
enum class GlobalId : std::uint8_t {
  kP,
  kN,
  kNg,
  kI,
  kE,
  kU,
  kV,
  kDu,
  kDv,
  kS,
  kT,
  kDPdu,
  kDPdv,
  kCs,
  kOs,
  kCi,
  kOi,
  kL,
  kCl,
  kOl,
  kPs,
  kTime,  ///< uniform float: the frame's time (frame / fps), a constant per render
  kCount,
};

inline constexpr std::uint8_t kind_bit(ShaderKind k) {
  return static_cast<std::uint8_t>(1u << static_cast<unsigned>(k));
}

struct GlobalInfo {
  GlobalId id;
  std::string_view name;
  Type type;
  Detail detail;
  std::uint8_t readable;  ///< kind_bit()s of the kinds where it exists
  std::uint8_t writable;  ///< kind_bit()s of the kinds where it may be assigned
  /// In surface shaders, exists only inside an illuminance block (L, Cl).
  bool illuminance_only;
};

std::span<const GlobalInfo> all_globals();
const GlobalInfo& global_info(GlobalId id);
/// The global named `name`, whatever the kind; nullopt if there is none.
std::optional<GlobalId> find_global(std::string_view name);

/// A set of globals as a bit mask.
struct GlobalSet {
  std::uint32_t bits = 0;
  void insert(GlobalId g) { bits |= 1u << static_cast<unsigned>(g); }
  bool contains(GlobalId g) const { return (bits >> static_cast<unsigned>(g)) & 1u; }
  bool empty() const { return bits == 0; }
  GlobalSet& operator|=(GlobalSet o) {
    bits |= o.bits;
    return *this;
  }
  bool operator==(const GlobalSet&) const = default;
};

}  // namespace relief::lang
