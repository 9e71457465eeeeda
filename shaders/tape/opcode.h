// The stable opcode list of the shading tape (libfive's X-macro pattern).
// Append only: tests and stored tapes name opcodes by value. The second field
// is the number of register operands (a, b, c) an opcode reads.
#pragma once

#include <cstdint>
#include <string_view>

namespace relief::tape {

#define RELIEF_OPCODES(X)                                                             \
  X(kCopy, 1)                                                                         \
  X(kNeg, 1)                                                                          \
  X(kAdd, 2)                                                                          \
  X(kSub, 2)                                                                          \
  X(kMul, 2)                                                                          \
  X(kDiv, 2)                                                                          \
  X(kSqr, 1)                                                                          \
  X(kSqrt, 1)                                                                         \
  X(kInverseSqrt, 1)                                                                  \
  X(kExp, 1)                                                                          \
  X(kLog, 1)                                                                          \
  X(kPow, 2)                                                                          \
  X(kSin, 1)                                                                          \
  X(kCos, 1)                                                                          \
  X(kTan, 1)                                                                          \
  X(kAsin, 1)                                                                         \
  X(kAcos, 1)                                                                         \
  X(kAtan, 1)                                                                         \
  X(kAtan2, 2)                                                                        \
  X(kAbs, 1)                                                                          \
  X(kSign, 1)                                                                         \
  X(kFloor, 1)                                                                        \
  X(kCeil, 1)                                                                         \
  X(kRound, 1)                                                                        \
  X(kMod, 2)                                                                          \
  X(kMin, 2)                                                                          \
  X(kMax, 2)                                                                          \
  X(kStep, 2)                                                                         \
  X(kSmoothstep, 3)                                                                   \
  X(kClamp, 3)                                                                        \
  X(kMix, 3)                                                                          \
  X(kRadians, 1)                                                                      \
  X(kDegrees, 1)                                                                      \
  X(kNoise1, 1)                                                                       \
  X(kNoise2, 2)                                                                       \
  X(kNoise3, 3)                                                                       \
  X(kSnoise1, 1)                                                                      \
  X(kSnoise2, 2)                                                                      \
  X(kSnoise3, 3)                                                                      \
  X(kPnoise1, 1) /* periods from immediates[imm..] */                                 \
  X(kPnoise2, 2)                                                                      \
  X(kPnoise3, 3)                                                                      \
  X(kCellnoise1, 1)                                                                   \
  X(kCellnoise2, 2)                                                                   \
  X(kCellnoise3, 3)                                                                   \
  X(kLt, 2) /* booleans are 0 or 1; under ranges undecided is [0,1], discontinuous */ \
  X(kLe, 2)                                                                           \
  X(kEq, 2)                                                                           \
  X(kNe, 2)                                                                           \
  X(kAnd, 2)                                                                          \
  X(kOr, 2)                                                                           \
  X(kNot, 1)                                                                          \
  X(kSelect, 3) /* a ? b : c, both evaluated; undecided: the hull, discontinuous */   \
  X(kDu, 1)     /* derivatives: exact in Dual; unbounded under ranges; 0 in float */  \
  X(kDv, 1)                                                                           \
  X(kIf, 1)      /* a = condition; imm = then length, b = else length, c = phis */    \
  X(kPhi, 2)     /* after an if: dst = a (then) or b (else), or their hull */         \
  X(kLoop, 1)    /* a = condition; imm = cond length, b = body length, c = carries */ \
  X(kCarry, 1)   /* after kLoop: dst = loop variable, a = its initial value */        \
  X(kNext, 1)    /* after the body: dst = loop variable, a = its next value */        \
  X(kTexture, 2) /* texture(): a = s, b = t, imm = index into Tape::textures */       \
  /* dst = b once the index a is checked; imm = slot in Tape::index_checks */         \
  X(kCheckIndex, 2)

enum class Op : std::uint8_t {
#define RELIEF_OP_ENUM(name, arity) name,
  RELIEF_OPCODES(RELIEF_OP_ENUM)
#undef RELIEF_OP_ENUM
      kCount
};

inline constexpr int kOpCount = static_cast<int>(Op::kCount);

/// Number of register operands.
int arity(Op op);
std::string_view op_name(Op op);
/// Control opcodes (kIf .. kNext) structure the tape; the rest compute.
inline bool is_control(Op op) { return op >= Op::kIf && op <= Op::kNext; }
inline bool is_comparison(Op op) { return op >= Op::kLt && op <= Op::kNot; }

}  // namespace relief::tape
