// libFuzzer target for the whole compiler and evaluator: any input that
// compiles is lowered, evaluated in double and in ReducedAffine over a cell of
// the unit patch, and the double P at a point of the cell must lie inside the
// ReducedAffine box (a soundness oracle). Built with -DRELIEF_FUZZ=ON (clang).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace {

template <class T>
bool run_cell(const relief::tape::Tape& t, relief::tape::Evaluator<T>& ev, const T& u, const T& v,
              double du) {
  using namespace relief;
  geo::ShapeParams shape;
  SymbolScope<T> symbols;  // the patch's symbols stay its own
  auto sp = geo::evaluate(shape, u, v);
  geo::bind_globals(ev, sp, u, v, {0, 0, -1});
  symbols.inputs_ready();
  try {
    ev.run();
  } catch (const tape::EvalError&) {
    return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace relief;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  lang::Diagnostics diags;
  shading::CompileOptions co;
  co.lights = 1;
  co.max_instructions = 20000;
  auto sh = shading::compile_shader("fuzz.sl", text, lang::stock_library(), diags, co);
  if (!sh) return 0;
  tape::EvalOptions eo;
  eo.instruction_budget = 200000;
  tape::Evaluator<double> pd(sh->full, eo);
  tape::Evaluator<Dual> pdual(sh->hit, eo);
  run_cell<Dual>(sh->hit, pdual, Dual::variable(0.25, 0), Dual::variable(0.25, 1), 0.1);
  if (!run_cell<double>(sh->full, pd, 0.25, 0.25, 0.1)) return 0;
  if (sh->kind != lang::ShaderKind::kDisplacement) return 0;
  tape::Evaluator<ReducedAffine> ra(sh->bound, eo);
  tape::Evaluator<double> pb(sh->bound, eo);
  if (!run_cell<ReducedAffine>(sh->bound, ra, ReducedAffine::variable(0.2, 0.3, 0),
                               ReducedAffine::variable(0.2, 0.3, 1), 0.1)) {
    return 0;
  }
  if (!run_cell<double>(sh->bound, pb, 0.25, 0.25, 0.1)) return 0;
  const auto& P = *sh->bound.find_output("P");
  for (tape::Reg r : P) {
    Interval box = range_of(ra.reg(r));
    double p = pb.reg(r);
    if (std::isnan(p) && box.maybe_nan()) continue;
    if (std::isnan(p) || !box.contains(p)) {
      // Du/Dv are 0 in double and unknown under ranges: not a violation.
      if (sh->uses_derivatives && !box.bounded()) continue;
      std::abort();  // a bound that misses the value
    }
  }
  return 0;
}
