// The shading tape: a flat SSA program over scalar registers, with structured
// control flow (if/else with phis, loops with carried values) so that range
// evaluators can decide conditions, or run both sides and merge.
//
// Registers: [0, constants) hold constants, [constants, constants + inputs)
// the inputs (globals and non-folded parameters, scalarized: a point is three
// registers), the rest are computed, each written once per evaluation of its
// instruction (inside a loop, once per iteration).
//
// Layout of the structured parts:
//   kIf  a=cond imm=T b=E c=F | T then-instructions | E else-instructions | F kPhi
//   kLoop a=cond imm=C b=B c=V | V kCarry | C condition instructions | B body | V kNext
// A loop runs while its condition (computed from the loop variables at the top
// of each iteration) holds; the loop variables hold the exit state afterwards.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "shaders/range/interval.h"
#include "shaders/range/texture_bounds.h"
#include "shaders/tape/opcode.h"

namespace relief::tape {

using Reg = std::uint32_t;
inline constexpr Reg kNoReg = 0xffffffffu;

struct Instr {
  Op op = Op::kCopy;
  Reg dst = kNoReg;
  Reg a = kNoReg, b = kNoReg, c = kNoReg;
  std::uint32_t imm = 0;
};

/// A constant in every flavour the domains load: the double and float results
/// of folding (so that folding changes no bit of a float evaluation) and a
/// rigorous enclosure for the range domains.
struct Constant {
  double d = 0.0;
  float f = 0.0f;
  Interval iv;
};

/// What a kCheckIndex guards: an array of `length` elements, and where it is
/// indexed ("'w' at wave.sl:12:9"), for the error of an index out of bounds.
/// `dst = kCheckIndex(index, value)` is `value` once `index` is checked: the
/// lowering passes the index itself (the select tree compares the checked
/// index) or, where no comparison is needed, the element, so the check lives
/// as long as the element read or written does.
struct IndexCheck {
  std::uint32_t length = 0;
  std::string where;
};

struct Tape {
  std::vector<Constant> constants;
  std::vector<std::string> input_names;  ///< e.g. "P.x", "u"
  std::vector<double> immediates;        ///< pnoise periods
  std::vector<texture::Slot> textures;   ///< kTexture lookups (imm indexes)
  std::vector<IndexCheck> index_checks;  ///< kCheckIndex sites (imm indexes)
  std::vector<Instr> code;
  std::uint32_t num_regs = 0;
  /// Named outputs, e.g. "P" -> 3 registers.
  std::vector<std::pair<std::string, std::vector<Reg>>> outputs;
  int max_loop_depth = 0;
  int max_carries = 0;  ///< sum of carries along the deepest loop nest

  Reg input_reg(std::size_t i) const { return static_cast<Reg>(constants.size() + i); }
  /// The input register named `name`, or kNoReg.
  Reg find_input(std::string_view name) const;
  const std::vector<Reg>* find_output(std::string_view name) const;
  /// Number of instructions (the "tape length").
  std::size_t length() const { return code.size(); }
  /// A readable listing, one instruction a line.
  std::string dump() const;
};

/// Builds a tape: constant folding and common-subexpression elimination as
/// instructions are emitted, structured regions by begin/end calls.
class Builder {
 public:
  Builder();
  ~Builder();
  Builder(const Builder&) = delete;
  Builder& operator=(const Builder&) = delete;

  Reg constant(double v);
  Reg input(const std::string& name);
  /// A computing instruction (not control). Folds when every operand is a
  /// constant, and reuses an identical instruction visible from here.
  Reg emit(Op op, Reg a, Reg b = kNoReg, Reg c = kNoReg, std::uint32_t imm = 0);
  std::uint32_t immediate(double v);
  /// A texture lookup's slot (the imm of its kTexture).
  std::uint32_t texture(texture::Slot slot);
  /// An array index check's slot (the imm of its kCheckIndex).
  std::uint32_t index_check(IndexCheck check);
  bool is_constant(Reg r) const;
  double constant_value(Reg r) const;

  /// How a register got its value, for the lowering's symbolic derivatives:
  /// a constant, an input (with its name), a computing instruction (with its
  /// operands), or an opaque one (a phi or a loop variable).
  struct Definition {
    enum class Kind { kConstant, kInput, kComputed, kOpaque } kind = Kind::kOpaque;
    Instr ins{};
    std::string input;
  };
  Definition definition(Reg r) const;

  // if (cond) { ... } else { ... }: values of the two sides merge by phi.
  void begin_if(Reg cond);
  void begin_else();
  /// Ends the if; returns one register per (then, else) pair.
  std::vector<Reg> end_if(const std::vector<std::pair<Reg, Reg>>& merges);

  // while (cond) { ... } with carried variables.
  std::vector<Reg> begin_loop(const std::vector<Reg>& init);
  void loop_condition(Reg cond);  ///< ends the condition region, starts the body
  void end_loop(const std::vector<Reg>& next);

  void set_output(const std::string& name, std::vector<Reg> regs);

  /// The finished tape, with dead code removed against `live_outputs` (all
  /// outputs when empty). May be called again for another set of outputs:
  /// that is how each pass gets its own tape.
  Tape finish(const std::vector<std::string>& live_outputs = {});

  struct Node;
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace relief::tape
