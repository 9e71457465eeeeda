// Flags carried by every range value: where a bound stops meaning "the
// function is continuous here" or "every point has a real value".
#pragma once

#include <cstdint>

namespace relief {

/// Bit set kept through arithmetic (the result's flags are the OR of the
/// operands' flags and whatever the operation adds).
enum RangeFlag : std::uint8_t {
  kNoFlags = 0,
  /// A discontinuous function (step, floor, mod, cellnoise, a comparison, a
  /// merged branch) has a jump inside this range. The intersector reports a
  /// hit on a flagged box that stops shrinking (docs/render.md, the wall rule).
  kDiscontinuous = 1,
  /// Some point of the input range may produce NaN (sqrt or log of a negative,
  /// 0/0, inf-inf, asin outside [-1,1]). The bound covers the real-valued
  /// points only.
  kMaybeNaN = 2,
};

/// Stored in 64 bits: a byte-wide field next to doubles makes the compiler
/// copy structs with wide loads over a narrow store, which stalls store
/// forwarding on every operation (measured: about 2x on the affine
/// built-ins).
using RangeFlags = std::uint64_t;

}  // namespace relief
