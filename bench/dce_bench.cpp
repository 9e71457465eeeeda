// What dead-code elimination per pass saves: for each stock displacement
// shader, the tape lengths of the full tape (every output), of the hit tape
// (P and N) and of the bounding tape (P only); the time of one reduced-affine
// box evaluation on the full and the bounding tape; and the time of one Newton
// step's Dual evaluation on the hit tape and on the bounding tape (which the
// intersector runs: Newton needs P and its derivatives, not N), all measured
// side by side. Prints CSV:
//   shader,full_len,bound_len,full_ns,bound_ns,hit_len,hit_dual_ns,bound_dual_ns
//   build/bin/dce_bench [ITERATIONS]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <type_traits>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief {
namespace {

template <class T>
double ns_per_eval(const tape::Tape& tape, int iterations) {
  tape::Evaluator<T> ev(tape);
  geo::ShapeParams patch;
  geo::GlobalInputs in(tape);
  double best = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < iterations; ++i) {
      double u0 = (i % 97) / 100.0, v0 = (i % 89) / 100.0;
      T u, v;
      if constexpr (std::is_same_v<T, Dual>) {
        u = Dual::variable(u0 + 0.005, 0);
        v = Dual::variable(v0 + 0.005, 1);
      } else {
        u = parameter<T>(u0, u0 + 0.01, 0);
        v = parameter<T>(v0, v0 + 0.01, 1);
      }
      SymbolScope<T> symbols;  // the patch's symbols stay its own
      auto sp = geo::evaluate(patch, u, v);
      geo::bind_globals(ev, in, sp, u, v, {0, 0, 0});
      symbols.inputs_ready();
      ev.run();
    }
    double ns =
        std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    best = std::min(best, ns / iterations);
  }
  return best;
}

}  // namespace
}  // namespace relief

int main(int argc, char** argv) {
  using namespace relief;
  int iterations = argc > 1 ? std::atoi(argv[1]) : 20000;
  std::printf("shader,full_len,bound_len,full_ns,bound_ns,hit_len,hit_dual_ns,bound_dual_ns\n");
  for (const char* name : {"wave", "dented", "nail", "ufo", "threads"}) {
    std::ifstream in(std::string(RELIEF_SOURCE_DIR) + "/shaders/lib/" + name + ".sl");
    std::stringstream ss;
    ss << in.rdbuf();
    lang::Diagnostics d;
    auto sh =
        shading::compile_shader(std::string(name) + ".sl", ss.str(), lang::stock_library(), d);
    if (!sh) {
      std::fprintf(stderr, "%s", d.to_string().c_str());
      return 1;
    }
    double full = ns_per_eval<ReducedAffine>(sh->full, iterations);
    double bound = ns_per_eval<ReducedAffine>(sh->bound, iterations);
    double hit_dual = ns_per_eval<Dual>(sh->hit, iterations);
    double bound_dual = ns_per_eval<Dual>(sh->bound, iterations);
    std::printf("%s,%zu,%zu,%.1f,%.1f,%zu,%.1f,%.1f\n", name, sh->full.length(), sh->bound.length(),
                full, bound, sh->hit.length(), hit_dual, bound_dual);
  }
  return 0;
}
