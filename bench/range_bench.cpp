// ns per operation of every range domain, and each domain's cost as a ratio to
// Interval measured in the same run. Writes the table to
// docs/results/range-arithmetic.md (or the path given with --out=FILE).
//
//   build/bin/range_bench [--out=docs/results/range-arithmetic.md] [benchmark flags]
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "shaders/range/range.h"

namespace relief {
namespace {

/// Operands as they look inside a bounding evaluation: functions of the
/// cell's (u, v) that have been through a few operations already.
template <class T>
struct Operands;
template <>
struct Operands<double> {
  static double x() { return 0.61; }
  static double y() { return 1.37; }
};
template <>
struct Operands<float> {
  static float x() { return 0.61f; }
  static float y() { return 1.37f; }
};
template <>
struct Operands<Dual> {
  static Dual x() { return Dual::variable(0.61, 0) * 0.9 + Dual::variable(0.2, 1) * 0.1; }
  static Dual y() { return exp(Dual::variable(0.3, 1)); }
};
template <>
struct Operands<Interval> {
  static Interval x() { return Interval(0.60, 0.62); }
  static Interval y() { return Interval(1.36, 1.38); }
};
template <>
struct Operands<ReducedAffine> {
  static ReducedAffine x() {
    return sin(ReducedAffine::variable(0.6, 0.62, 0) + ReducedAffine::variable(0.1, 0.12, 1));
  }
  static ReducedAffine y() { return exp(ReducedAffine::variable(0.3, 0.32, 1)) * 1.1; }
};
template <>
struct Operands<Affine> {
  // A few fresh symbols each, as after a handful of non-affine operations.
  static Affine x() {
    Affine u = Affine::variable(0.6, 0.62, kSymbolU), v = Affine::variable(0.1, 0.12, kSymbolV);
    return sin(u + v) + sqrt(u) * 0.1;
  }
  static Affine y() {
    Affine v = Affine::variable(0.3, 0.32, kSymbolV);
    return exp(v) * 1.1 + cos(v) * 0.2;
  }
};

enum class BOp { kAdd, kMul, kDiv, kSqrt, kExp, kSin, kNoise };
const char* bop_name(BOp o) {
  static const char* n[] = {"add", "mul", "div", "sqrt", "exp", "sin", "noise3"};
  return n[static_cast<int>(o)];
}

template <class T>
T run(BOp op, const T& x, const T& y) {
  switch (op) {
    case BOp::kAdd:
      return x + y;
    case BOp::kMul:
      return x * y;
    case BOp::kDiv:
      return x / y;
    case BOp::kSqrt:
      return sqrt(x);
    case BOp::kExp:
      return exp(x);
    case BOp::kSin:
      return sin(x);
    case BOp::kNoise:
      return noise(x, y, x);
  }
  return x;
}

template <class T>
void bench(benchmark::State& state, BOp op) {
  AffineSymbols::reset();
  T x = Operands<T>::x(), y = Operands<T>::y();
  for (auto _ : state) {
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(y);
    T r = run(op, x, y);
    benchmark::DoNotOptimize(r);
    // Affine symbols would grow without bound over millions of iterations.
    if constexpr (is_affine_form<T>::value && !std::is_same_v<T, ReducedAffine>) {
      AffineSymbols::reset();
    }
  }
}

const char* kDomains[] = {"float", "double", "Dual", "Interval", "ReducedAffine", "Affine16"};

void register_all() {
  for (int o = 0; o <= static_cast<int>(BOp::kNoise); ++o) {
    BOp op = static_cast<BOp>(o);
    std::string n = bop_name(op);
    benchmark::RegisterBenchmark((n + "/float").c_str(), bench<float>, op);
    benchmark::RegisterBenchmark((n + "/double").c_str(), bench<double>, op);
    benchmark::RegisterBenchmark((n + "/Dual").c_str(), bench<Dual>, op);
    benchmark::RegisterBenchmark((n + "/Interval").c_str(), bench<Interval>, op);
    benchmark::RegisterBenchmark((n + "/ReducedAffine").c_str(), bench<ReducedAffine>, op);
    benchmark::RegisterBenchmark((n + "/Affine16").c_str(), bench<Affine>, op);
  }
}

void write_table(const std::map<std::string, double>& ns, const std::string& path,
                 const std::string& cmd) {
  std::ofstream out(path);
  out << "# Range arithmetic: cost per operation\n\n"
      << "Produced by `" << cmd << "` on " << bench::today()
      << " (2-core shared machine, RelWithDebInfo, Debian's libbenchmark;\n"
      << "medians of 5 repetitions).\n"
      << "Each cell is ns per operation, and in brackets the ratio to `Interval` for the same\n"
      << "operation in the same run. Operands are realistic mid-evaluation values: functions of\n"
      << "the cell's (u, v) that have been through a few operations (see "
         "`bench/range_bench.cpp`).\n"
      << "Targets: ReducedAffine <= 4x Interval, Affine (K=16) <= 20x Interval.\n\n"
      << "| op |";
  for (const char* d : kDomains) out << " " << d << " |";
  out << "\n|---|";
  for (size_t i = 0; i < sizeof kDomains / sizeof kDomains[0]; ++i) out << "---|";
  out << "\n";
  double worst_ra = 0, worst_af = 0;
  for (int o = 0; o <= static_cast<int>(BOp::kNoise); ++o) {
    std::string n = bop_name(static_cast<BOp>(o));
    auto it = ns.find(n + "/Interval");
    double base = it == ns.end() ? 0.0 : it->second;
    out << "| " << n << " |";
    for (const char* d : kDomains) {
      auto jt = ns.find(n + "/" + d);
      if (jt == ns.end()) {
        out << " - |";
        continue;
      }
      char cell[64];
      std::snprintf(cell, sizeof cell, " %.1f (%.2fx) |", jt->second,
                    base > 0 ? jt->second / base : 0.0);
      out << cell;
      if (base > 0 && std::string(d) == "ReducedAffine")
        worst_ra = std::max(worst_ra, jt->second / base);
      if (base > 0 && std::string(d) == "Affine16")
        worst_af = std::max(worst_af, jt->second / base);
    }
    out << "\n";
  }
  char summary[256];
  std::snprintf(summary, sizeof summary,
                "\nWorst ratio to Interval: ReducedAffine %.2fx (target 4x, %s), Affine16 %.2fx "
                "(target 20x, %s).\n",
                worst_ra, worst_ra <= 4 ? "met" : "MISSED", worst_af,
                worst_af <= 20 ? "met" : "MISSED");
  out << summary
      << "\nWhere a target is missed, why: `Interval` sqrt and div are one correctly rounded\n"
      << "IEEE operation per end plus a one-ulp widening. An affine form first needs its\n"
      << "operand's range (a sum of absolute coefficients), then f at both ends, a slope (one\n"
      << "more division or square root), and an error account for every rounded quantity of\n"
      << "the line (about 60 flops); the dependent chain sqrt/div -> slope -> error terms is the\n"
      << "floor. For `Affine16` the cost also grows with the number of terms merged (the\n"
      << "operands here carry 7 and 6 symbols, so add/mul merge 13), and each inexact\n"
      << "operation appends a fresh symbol, so long evaluations condense at K = 16.\n"
      << "\nNo operation allocates: `range_alloc_test` replaces the global `operator new` with a\n"
      << "counting one and runs every operation of every domain under it (expects 0).\n";
  std::printf("%s", summary);
}

}  // namespace
}  // namespace relief

int main(int argc, char** argv) {
  std::string out = RELIEF_SOURCE_DIR "/docs/results/range-arithmetic.md";
  std::string cmd = relief::bench::init(argc, argv, out);
  relief::register_all();
  relief::bench::Collector c;
  benchmark::RunSpecifiedBenchmarks(&c);
  relief::write_table(c.ns, out, cmd);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
