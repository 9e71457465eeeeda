// What dead-code elimination per pass saves: for each stock displacement
// shader, the tape lengths of the full tape (every output) and of the
// bounding tape (P only), and the time of one reduced-affine box evaluation
// on each, measured side by side. Prints CSV:
//   shader,full_len,bound_len,full_ns,bound_ns
//   build/bin/dce_bench [ITERATIONS]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief {
namespace {

double ns_per_box(const tape::Tape& tape, int iterations) {
  tape::Evaluator<ReducedAffine> ev(tape);
  geo::ShapeParams patch;
  geo::GlobalInputs in(tape);
  double best = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < iterations; ++i) {
      double u0 = (i % 97) / 100.0, v0 = (i % 89) / 100.0;
      ReducedAffine u = parameter<ReducedAffine>(u0, u0 + 0.01, 0);
      ReducedAffine v = parameter<ReducedAffine>(v0, v0 + 0.01, 1);
      auto sp = geo::evaluate(patch, u, v);
      geo::bind_globals(ev, in, sp, u, v, 0.01, 0.01, {0, 0, 0});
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
  std::printf("shader,full_len,bound_len,full_ns,bound_ns\n");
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
    double full = ns_per_box(sh->full, iterations), bound = ns_per_box(sh->bound, iterations);
    std::printf("%s,%zu,%zu,%.1f,%.1f\n", name, sh->full.length(), sh->bound.length(), full, bound);
  }
  return 0;
}
