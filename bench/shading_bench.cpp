// The tape against hand-written C++ of the same formula, in the same domain,
// in one run: the wave and dented shaders on their bounding tapes. Writes
// docs/results/shading-language.md (or --out=FILE).
#include <cstdio>
#include <fstream>

#include "bench/bench_common.h"
#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief {
namespace {

// ---- the hand-written shaders (same formulas and defaults as shaders/lib) ----
template <class T>
Vec3<T> wave_by_hand(const Vec3<T>& P, const Vec3<T>& N, const T& s, const T& t) {
  const double Km = 0.05, freq = 30, decay = 3, cs = 0.5, ct = 0.5;
  T ds = s - cs, dt = t - ct;
  T dist = sqrt(ds * ds + dt * dt);
  T amp = exp(dist * -decay) * sin(dist * freq) * Km;
  return P + normalize(N) * amp;
}

template <class T>
Vec3<T> dented_by_hand(const Vec3<T>& P, const Vec3<T>& N) {
  const double Km = 0.5, freq = 4, lacunarity = 2, gain = 0.5;
  Vec3<T> pp = P * freq;
  T magnitude(0.0);
  double amp = 1;
  for (int i = 0; i < 6; ++i) {
    magnitude = magnitude + abs(0.5 - noise(pp.x, pp.y, pp.z)) * amp;
    pp = pp * lacunarity;
    amp *= gain;
  }
  return P - normalize(N) * (magnitude * magnitude * Km);
}

const shading::CompiledShader& shader(const char* file) {
  static std::map<std::string, shading::CompiledShader> cache;
  auto it = cache.find(file);
  if (it == cache.end()) {
    lang::Diagnostics d;
    auto sh =
        shading::compile_shader(file, lang::stock_shaders().at(file), lang::stock_library(), d);
    if (!sh) {
      std::fprintf(stderr, "%s", d.to_string().c_str());
      std::abort();
    }
    it = cache.emplace(file, *sh).first;
  }
  return it->second;
}

/// A cell of the unit patch, as a bounding step of the renderer sees it.
constexpr double kU0 = 0.31, kU1 = 0.32, kV0 = 0.57, kV1 = 0.58;

template <class T>
void tape_bench(benchmark::State& state, const char* file, bool sphere) {
  const shading::CompiledShader& sh = shader(file);
  tape::Evaluator<T> ev(sh.bound);
  geo::ShapeParams shape;
  if (sphere) shape.type = geo::ShapeParams::Type::kSphere;
  SymbolScope<T> symbols;  // the surface's symbols stay its own
  T u = parameter<T>(kU0, kU1, 0), v = parameter<T>(kV0, kV1, 1);
  auto sp = geo::evaluate(shape, u, v);
  geo::bind_globals(ev, sp, u, v, {0, 0, 0});
  symbols.inputs_ready();
  const auto& P = *sh.bound.find_output("P");
  for (auto _ : state) {
    ev.run();
    T z = ev.reg(P[2]);
    benchmark::DoNotOptimize(z);
  }
  state.counters["tape_length"] = double(sh.bound.length());
}

template <class T>
void hand_bench(benchmark::State& state, bool dented) {
  geo::ShapeParams shape;
  if (dented) shape.type = geo::ShapeParams::Type::kSphere;
  T u = parameter<T>(kU0, kU1, 0), v = parameter<T>(kV0, kV1, 1);
  auto sp = geo::evaluate(shape, u, v);
  for (auto _ : state) {
    fp::RangeEvalScope scope;  // as the evaluator does
    AffineSymbols::reset();
    benchmark::DoNotOptimize(sp);
    Vec3<T> p = dented ? dented_by_hand(sp.P, sp.N) : wave_by_hand(sp.P, sp.N, u, v);
    benchmark::DoNotOptimize(p);
  }
}

const char* kDomains[] = {"float", "double", "ReducedAffine", "Interval", "Affine16"};

template <class T>
void register_domain(const char* d) {
  benchmark::RegisterBenchmark((std::string("wave/tape/") + d).c_str(), tape_bench<T>, "wave.sl",
                               false);
  benchmark::RegisterBenchmark((std::string("wave/hand/") + d).c_str(), hand_bench<T>, false);
  benchmark::RegisterBenchmark((std::string("dented/tape/") + d).c_str(), tape_bench<T>,
                               "dented.sl", true);
  benchmark::RegisterBenchmark((std::string("dented/hand/") + d).c_str(), hand_bench<T>, true);
}

void write_table(const std::map<std::string, double>& ns, const std::string& path,
                 const std::string& cmd) {
  std::ofstream out(path);
  out << "# Shading language: tape against hand-written code\n\n"
      << "Produced by `" << cmd << "` on " << bench::today()
      << " (2-core shared machine, RelWithDebInfo; medians of 5).\n"
      << "Each cell: ns per evaluation of the bounding tape (P only) / of hand-written C++ of the\n"
      << "same formula in the same domain, and their ratio. One cell of the unit patch (wave) or\n"
      << "of the unit sphere (dented), u in [0.31, 0.32], v in [0.57, 0.58]. Targets: at most 2x\n"
      << "in ReducedAffine and 3x in float.\n\n"
      << "| shader | tape length |";
  for (const char* d : kDomains) out << " " << d << " |";
  out << "\n|---|---|";
  for (std::size_t i = 0; i < sizeof kDomains / sizeof kDomains[0]; ++i) out << "---|";
  out << "\n";
  for (const char* s : {"wave", "dented"}) {
    out << "| " << s << " | "
        << shader(std::string(s) == "wave" ? "wave.sl" : "dented.sl").bound.length() << " |";
    for (const char* d : kDomains) {
      auto t = ns.find(std::string(s) + "/tape/" + d), h = ns.find(std::string(s) + "/hand/" + d);
      if (t == ns.end() || h == ns.end()) {
        out << " - |";
        continue;
      }
      char cell[96];
      std::snprintf(cell, sizeof cell, " %.0f / %.0f (%.2fx) |", t->second, h->second,
                    t->second / h->second);
      out << cell;
    }
    out << "\n";
  }
  out << "\nThe tape pays for its interpretation (a switch per instruction and register traffic),\n"
      << "which weighs most in float, where each operation is a few cycles; in the range domains\n"
      << "the operations themselves dominate. The hand-written dented keeps its octave counter\n"
      << "and amplitude in plain doubles, where the tape carries them as loop variables of the\n"
      << "domain.\n";
}

}  // namespace
}  // namespace relief

int main(int argc, char** argv) {
  std::string out = RELIEF_SOURCE_DIR "/docs/results/shading-language.md";
  std::string cmd = relief::bench::init(argc, argv, out);
  relief::register_domain<float>("float");
  relief::register_domain<double>("double");
  relief::register_domain<relief::ReducedAffine>("ReducedAffine");
  relief::register_domain<relief::Interval>("Interval");
  relief::register_domain<relief::Affine>("Affine16");
  relief::bench::Collector c;
  benchmark::RunSpecifiedBenchmarks(&c);
  relief::write_table(c.ns, out, cmd);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
