// The generic tape evaluator and its explicit instantiations.
#include "shaders/tape/eval.h"

#include <cstdio>

#include "shaders/range/range.h"
#include "shaders/range/texture_eval.h"
#include "shaders/tape/compute.h"

namespace relief::tape {

namespace {
template <class T>
T load(const Constant& c) {
  if constexpr (std::is_same_v<T, float>) {
    return c.f;
  } else if constexpr (std::is_same_v<T, double>) {
    return c.d;
  } else if constexpr (is_range_domain_v<T>) {
    return c.iv.is_point() ? T(c.iv.lo) : T::from_interval(c.iv);
  } else {
    return T(c.d);
  }
}

template <class T>
T unbounded_flagged() {
  if constexpr (is_range_domain_v<T>) {
    return T::from_interval(Interval::entire(kDiscontinuous));
  } else {
    return T(0.0);
  }
}
}  // namespace

template <class T>
Evaluator<T>::Evaluator(const Tape& tape, EvalOptions options)
    : tape_(tape), opt_(std::move(options)) {
  regs_.resize(tape.num_regs);
  acc_.resize(static_cast<std::size_t>(tape.max_carries));
  tmp_.resize(static_cast<std::size_t>(tape.max_carries));
  load_constants();
}

template <class T>
void Evaluator<T>::load_constants() {
  for (std::size_t i = 0; i < tape_.constants.size(); ++i) regs_[i] = load<T>(tape_.constants[i]);
}

template <class T>
void Evaluator<T>::set_input(std::string_view name, const T& value) {
  Reg r = tape_.find_input(name);
  if (r != kNoReg) regs_[r] = value;
}

template <class T>
[[gnu::noinline, gnu::cold]] void Evaluator<T>::throw_stop() const {
  throw EvalError(stop_message());
}

template <class T>
bool Evaluator<T>::check_index(const Instr& in) {
  regs_[in.dst] = regs_[in.b];
  if constexpr (is_range_domain_v<T>) {
    return true;  // a range's candidates are clamped to the array
  } else {
    double i;
    if constexpr (std::is_floating_point_v<T>) {
      i = static_cast<double>(regs_[in.a]);
    } else {
      i = regs_[in.a].v;
    }
    std::uint32_t n = in.imm < tape_.index_checks.size() ? tape_.index_checks[in.imm].length : 0;
    if (i >= 0 && i < static_cast<double>(n)) return true;
    status_ = EvalStatus::kIndexOutOfBounds;
    bad_site_ = in.imm;
    bad_index_ = i;
    return false;
  }
}

template <class T>
std::string Evaluator<T>::stop_message() const {
  switch (status_) {
    case EvalStatus::kOk:
      return "";
    case EvalStatus::kOverBudget:
      return opt_.shader_name + ": instruction budget of " +
             std::to_string(opt_.instruction_budget) + " exceeded (a runaway loop?)";
    case EvalStatus::kIndexOutOfBounds: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", bad_index_);
      const IndexCheck* c =
          bad_site_ < tape_.index_checks.size() ? &tape_.index_checks[bad_site_] : nullptr;
      return opt_.shader_name + ": array index " + buf + " is out of bounds" +
             (c ? " for " + c->where + " (" + std::to_string(c->length) +
                      (c->length == 1 ? " element)" : " elements)")
                : "");
    }
  }
  return "";
}

template <class T>
EvalStatus Evaluator<T>::try_run() {
  if constexpr (is_range_domain_v<T>) {
    fp::RangeEvalScope scope;  // bounds need gradual underflow
    return run_all();
  } else {
    return run_all();
  }
}

template <class T>
void Evaluator<T>::run() {
  if (try_run() != EvalStatus::kOk) [[unlikely]]
    throw_stop();
}

template <class T>
EvalStatus Evaluator<T>::run_all() {
  if constexpr (takes_fresh_symbols_v<T>) {
    AffineSymbols::restart();  // after the inputs' own (AffineSymbols::Evaluation)
    load_constants();          // non-point constants carry fresh symbols
  }
  ops_ = 0;
  acc_top_ = 0;
  status_ = EvalStatus::kOk;
  if (!run_region(0, tape_.code.size()) && status_ == EvalStatus::kOk)
    status_ = EvalStatus::kOverBudget;
  return status_;
}

template <class T>
bool Evaluator<T>::run_region(std::size_t pc, std::size_t end) {
  const Instr* code = tape_.code.data();
  const double* imm = tape_.immediates.data();
  T* regs = regs_.data();
  while (pc < end) {
    const Instr& in = code[pc];
    switch (in.op) {
      case Op::kIf:
        pc = run_if(pc);
        if (pc == kStopped) [[unlikely]]
          return false;
        continue;
      case Op::kLoop:
        pc = run_loop(pc);
        if (pc == kStopped) [[unlikely]]
          return false;
        continue;
      case Op::kTexture: {
        static const texture::Slot kNone;  // a tape built without its slots reads 0
        const texture::Slot& slot = in.imm < tape_.textures.size() ? tape_.textures[in.imm] : kNone;
        ++ops_;
        regs[in.dst] = texture::lookup<T>(slot, regs[in.a], regs[in.b]);
        ++pc;
        continue;
      }
      case Op::kCheckIndex:
        ++ops_;
        if (!check_index(in)) [[unlikely]]
          return false;
        ++pc;
        continue;
      default:
        break;
    }
    // Straight-line code is bounded by the tape's length; the budget is
    // checked where code can repeat (each loop iteration).
    ++ops_;
    // Unused operands point at register 0 (renumber() guarantees a valid
    // index), so the loads need no test.
    regs[in.dst] =
        compute<T>(in.op, regs[in.a], regs[in.b], regs[in.c], imm ? imm + in.imm : nullptr);
    ++pc;
  }
  return true;
}

template <class T>
std::size_t Evaluator<T>::run_if(std::size_t pc) {
  const Instr& h = tape_.code[pc];
  if (!charge(1)) [[unlikely]]
    return kStopped;
  std::size_t t0 = pc + 1, e0 = t0 + h.imm, p0 = e0 + h.b, end = p0 + h.c;
  Truth t = truth(regs_[h.a]);
  if (t != Truth::kFalse && !run_region(t0, e0)) return kStopped;
  if (t != Truth::kTrue && !run_region(e0, p0)) return kStopped;
  RangeFlags cf = flags_of(regs_[h.a]);
  for (std::size_t i = p0; i < end; ++i) {
    const Instr& p = tape_.code[i];
    if (t == Truth::kTrue) {
      regs_[p.dst] = regs_[p.a];
    } else if (t == Truth::kFalse) {
      regs_[p.dst] = regs_[p.b];
    } else {
      regs_[p.dst] = merge(regs_[p.a], regs_[p.b]);
    }
    add_flags(regs_[p.dst], cf & kMaybeNaN);
  }
  return end;
}

template <class T>
std::size_t Evaluator<T>::run_loop(std::size_t pc) {
  const Instr& h = tape_.code[pc];
  std::size_t nvars = h.c;
  std::size_t carry0 = pc + 1, cond0 = carry0 + nvars, body0 = cond0 + h.imm, next0 = body0 + h.b,
              end = next0 + nvars;
  for (std::size_t i = 0; i < nvars; ++i) {
    const Instr& c = tape_.code[carry0 + i];
    regs_[c.dst] = regs_[c.a];
  }
  T* acc = acc_.data() + acc_top_;
  T* tmp = tmp_.data() + acc_top_;
  acc_top_ += nvars;
  bool have_exit = false;
  int undecided = 0;
  // A stop past the budget leaves acc_top_ raised: the next run resets it.
  for (;;) {
    if (!charge(1)) [[unlikely]]
      return kStopped;
    if (!run_region(cond0, body0)) return kStopped;
    Truth t = truth(regs_[h.a]);
    if (t != Truth::kTrue) {
      // Some (or all) executions leave the loop here: merge their state.
      for (std::size_t i = 0; i < nvars; ++i) {
        const T& v = regs_[tape_.code[carry0 + i].dst];
        acc[i] = have_exit ? merge(acc[i], v) : v;
      }
      have_exit = true;
      if (t == Truth::kFalse) break;
      if (++undecided > opt_.loop_merge_cap) {
        for (std::size_t i = 0; i < nvars; ++i) acc[i] = unbounded_flagged<T>();
        break;
      }
    }
    if (!run_region(body0, next0)) return kStopped;
    for (std::size_t i = 0; i < nvars; ++i) tmp[i] = regs_[tape_.code[next0 + i].a];
    for (std::size_t i = 0; i < nvars; ++i) regs_[tape_.code[next0 + i].dst] = tmp[i];
  }
  for (std::size_t i = 0; i < nvars; ++i) {
    T v = acc[i];
    if (undecided) add_flags(v, kDiscontinuous);
    regs_[tape_.code[carry0 + i].dst] = v;
  }
  acc_top_ -= nvars;
  return end;
}

template class Evaluator<float>;
template class Evaluator<double>;
template class Evaluator<Dual>;
template class Evaluator<Interval>;
template class Evaluator<ReducedAffine>;
template class Evaluator<Affine>;

}  // namespace relief::tape
