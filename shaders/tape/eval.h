// The tape evaluator, written once over the value type and explicitly
// instantiated for float, double, Dual, Interval, ReducedAffine and Affine.
//
// Control flow under ranges: a decided condition runs one side; an undecided
// one runs both and merges by hull with kDiscontinuous. A loop whose condition
// is undecided keeps iterating and merges the state at every undecided test
// into its exit state; past `loop_merge_cap` undecided iterations the loop
// variables become unbounded (and flagged), so it never hangs. Every
// evaluation has an instruction budget; running past it is an EvalError.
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

template <class T>
class Evaluator {
 public:
  explicit Evaluator(const Tape& tape, EvalOptions options = {});

  /// The register file; inputs go to tape.input_reg(i) before run().
  T& reg(Reg r) { return regs_[r]; }
  const T& reg(Reg r) const { return regs_[r]; }
  void set_input(std::string_view name, const T& value);

  /// Runs the tape. For Affine this resets the fresh-symbol counter first
  /// (inputs must use input symbols, ids below kFirstFreshSymbol).
  void run();
  const Tape& tape() const { return tape_; }
  /// Instructions executed by the last run().
  std::uint64_t ops() const { return ops_; }

 private:
  void load_constants();
  void run_all();
  void run_region(std::size_t begin, std::size_t end);
  std::size_t run_if(std::size_t pc);
  std::size_t run_loop(std::size_t pc);
  void charge(std::uint64_t n) {
    ops_ += n;
    if (ops_ > opt_.instruction_budget) [[unlikely]]
      over_budget();
  }
  [[noreturn]] void over_budget() const;

  const Tape& tape_;
  EvalOptions opt_;
  std::vector<T> regs_;
  std::vector<T> acc_;  ///< loop exit accumulators, max_carries deep
  std::vector<T> tmp_;
  std::size_t acc_top_ = 0;
  std::uint64_t ops_ = 0;
};

}  // namespace relief::tape
