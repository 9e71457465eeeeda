// The tape evaluator, written once over the value type and explicitly
// instantiated for float, double, Dual, Interval, ReducedAffine and Affine.
//
// Control flow under ranges: a decided condition runs one side; an undecided
// one runs both and merges by hull with kDiscontinuous. A loop whose condition
// is undecided keeps iterating and merges the state at every undecided test
// into its exit state; past `loop_merge_cap` undecided iterations the loop
// variables become unbounded (and flagged), so it never hangs. Every
// evaluation has an instruction budget; running past it is a status
// (try_run) where callers branch on it, or an EvalError (run) where they
// report it.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "shaders/tape/tape.h"

namespace relief::tape {

struct EvalOptions {
  std::uint64_t instruction_budget = 4'000'000;
  int loop_merge_cap = 64;
  std::string shader_name = "shader";  ///< named in errors
};

class EvalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How a run ended: kOverBudget when it stopped past the instruction budget,
/// kIndexOutOfBounds when a point evaluation (float, double, Dual) met an
/// array index outside its array (a kCheckIndex); the outputs then mean
/// nothing. Range evaluations never stop at an index: their candidates are
/// clamped to the array (see docs/shading-language.md, "Arrays").
enum class EvalStatus { kOk, kOverBudget, kIndexOutOfBounds };

template <class T>
class Evaluator {
 public:
  explicit Evaluator(const Tape& tape, EvalOptions options = {});

  /// The register file; inputs go to tape.input_reg(i) before run().
  T& reg(Reg r) { return regs_[r]; }
  const T& reg(Reg r) const { return regs_[r]; }
  void set_input(std::string_view name, const T& value);

  /// Runs the tape. For Affine this resets the fresh-symbol counter first
  /// (inputs must use input symbols, ids below kFirstFreshSymbol). Past the
  /// instruction budget it stops and returns kOverBudget.
  [[nodiscard]] EvalStatus try_run();
  /// The same, throwing an EvalError that names the shader and the budget
  /// past it, or the array index out of bounds and where it is.
  void run();
  /// Why the last run stopped, in words ("" after kOk).
  std::string stop_message() const;
  const Tape& tape() const { return tape_; }
  /// Instructions executed by the last run().
  std::uint64_t ops() const { return ops_; }

 private:
  /// What run_if and run_loop return instead of the next pc once the
  /// budget is spent: every enclosing region stops at once.
  static constexpr std::size_t kStopped = static_cast<std::size_t>(-1);

  void load_constants();
  EvalStatus run_all();
  /// False when it stopped past the budget.
  bool run_region(std::size_t begin, std::size_t end);
  std::size_t run_if(std::size_t pc);
  std::size_t run_loop(std::size_t pc);
  /// Counts n instructions; false once past the budget.
  bool charge(std::uint64_t n) {
    ops_ += n;
    return ops_ <= opt_.instruction_budget;
  }
  /// Throws an EvalError with stop_message().
  [[noreturn]] void throw_stop() const;
  /// dst = b; false (the run stops) when a point-domain index a is out of
  /// its array.
  bool check_index(const Instr& in);

  const Tape& tape_;
  EvalOptions opt_;
  std::vector<T> regs_;
  std::vector<T> acc_;  ///< loop exit accumulators, max_carries deep
  std::vector<T> tmp_;
  std::size_t acc_top_ = 0;
  std::uint64_t ops_ = 0;
  EvalStatus status_ = EvalStatus::kOk;
  std::uint32_t bad_site_ = 0;  ///< the kCheckIndex that stopped the run
  double bad_index_ = 0;
};

}  // namespace relief::tape
