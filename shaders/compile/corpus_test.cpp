// The public RenderMan displacement shaders in tests/rsl-corpus, kept
// unmodified: each either compiles or fails with the error its row of
// tests/rsl-corpus/expected.tsv names, and each that compiles is sound: its
// range box holds densely sampled displaced points, on a plane and on a
// sphere, in every range domain. RELIEF_LONG_TESTS=1 samples 100x more cells.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/tape/eval.h"
#include "worker/shape.h"

namespace relief::shading {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(RELIEF_SOURCE_DIR) / "tests/rsl-corpus";

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Expectation {
  std::string status;  // ok, texture, fails
  std::string message;
};

/// expected.tsv: `path <TAB> status <TAB> message` (message: a substring of
/// the first error, for texture and fails).
std::map<std::string, Expectation> expectations() {
  std::map<std::string, Expectation> out;
  std::istringstream in(read(kCorpus / "expected.tsv"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    std::string file, status, message;
    std::getline(row, file, '\t');
    std::getline(row, status, '\t');
    std::getline(row, message);
    out[file] = {status, message};
  }
  return out;
}

/// The job's include set: the stock library plus the headers beside the
/// shader, as `relief shader check` builds it.
lang::VirtualFiles includes_beside(const fs::path& shader) {
  lang::VirtualFiles job;
  for (const auto& e : fs::directory_iterator(shader.parent_path())) {
    if (e.path().extension() == ".h") job.emplace(e.path().filename().string(), read(e.path()));
  }
  return lang::include_set(job);
}

std::vector<fs::path> corpus_shaders() {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(kCorpus)) {
    if (e.path().extension() == ".sl") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string rel(const fs::path& p) { return fs::relative(p, kCorpus).generic_string(); }

TEST(RslCorpus, EveryShaderCompilesOrFailsAsRecorded) {
  auto want = expectations();
  auto files = corpus_shaders();
  ASSERT_GE(files.size(), 20u);
  int ok = 0;
  for (const fs::path& f : files) {
    SCOPED_TRACE(rel(f));
    auto it = want.find(rel(f));
    ASSERT_NE(it, want.end()) << "not listed in expected.tsv";
    lang::Diagnostics d;
    auto sh = compile_shader(rel(f), read(f), includes_beside(f), d);
    if (it->second.status == "ok") {
      EXPECT_TRUE(sh.has_value()) << d.to_string();
      ok += sh.has_value();
    } else {
      EXPECT_FALSE(sh.has_value());
      const lang::Diagnostic* e = d.first_error();
      ASSERT_NE(e, nullptr);
      EXPECT_NE(e->message.find(it->second.message), std::string::npos) << e->message;
    }
  }
  EXPECT_EQ(want.size(), files.size()) << "expected.tsv lists a file that is not in the corpus";
  std::printf("rsl-corpus: %d of %zu shaders compile\n", ok, files.size());
}

template <class T>
std::array<T, 3> displaced(tape::Evaluator<T>& ev, const tape::Tape& t, const geo::ShapeParams& sh,
                           double u0, double u1, double v0, double v1) {
  SymbolScope<T> symbols;  // the surface's symbols stay its own
  T u = parameter<T>(u0, u1, 0), v = parameter<T>(v0, v1, 1);
  auto sp = geo::evaluate(sh, u, v);
  geo::bind_globals(ev, sp, u, v, {0, 0, 0});
  symbols.inputs_ready();
  ev.run();
  const auto& P = *t.find_output("P");
  return {ev.reg(P[0]), ev.reg(P[1]), ev.reg(P[2])};
}

template <class T>
class RslCorpusSoundness : public ::testing::Test {};
using RangeDomains = ::testing::Types<Interval, ReducedAffine, Affine>;
TYPED_TEST_SUITE(RslCorpusSoundness, RangeDomains);

TYPED_TEST(RslCorpusSoundness, BoxesHoldTheSampledSurface) {
  const char* env = std::getenv("RELIEF_LONG_TESTS");
  const int cells = env && std::string(env) == "1" ? 1200 : 12;
  auto want = expectations();
  for (const fs::path& f : corpus_shaders()) {
    if (want[rel(f)].status != "ok") continue;
    SCOPED_TRACE(rel(f));
    lang::Diagnostics d;
    auto sh = compile_shader(rel(f), read(f), includes_beside(f), d);
    ASSERT_TRUE(sh.has_value()) << d.to_string();
    for (auto type : {geo::ShapeParams::Type::kPatch, geo::ShapeParams::Type::kSphere}) {
      geo::ShapeParams shape;
      shape.type = type;
      tape::Evaluator<TypeParam> ev(sh->bound);
      tape::Evaluator<double> pt(sh->bound);
      std::mt19937_64 rng(11);
      std::uniform_real_distribution<double> uni(0.0, 1.0);
      long bad = 0, samples = 0;
      std::string first;
      for (int i = 0; i < cells; ++i) {
        double w = std::pow(10.0, -5.0 * uni(rng));
        double u0 = uni(rng) * (1 - w), v0 = uni(rng) * (1 - w);
        auto box = displaced<TypeParam>(ev, sh->bound, shape, u0, u0 + w, v0, v0 + w);
        Interval r[3] = {range_of(box[0]), range_of(box[1]), range_of(box[2])};
        const int grid = 12;
        for (int a = 0; a < grid; ++a)
          for (int b = 0; b < grid; ++b) {
            double u = u0 + w * a / (grid - 1), v = v0 + w * b / (grid - 1);
            auto p = displaced<double>(pt, sh->bound, shape, u, u, v, v);
            for (int k = 0; k < 3; ++k) {
              ++samples;
              if (std::isnan(p[k]) && r[k].maybe_nan()) continue;
              if (!r[k].contains(p[k]) && !bad++) {
                char buf[256];
                std::snprintf(buf, sizeof buf,
                              "cell u[%.17g,+%g] v[%.17g] P[%d]=%.17g not in [%.17g,%.17g]", u0, w,
                              v0, k, p[k], r[k].lo, r[k].hi);
                first = buf;
              }
            }
          }
      }
      EXPECT_EQ(bad, 0) << (type == geo::ShapeParams::Type::kPatch ? "patch: " : "sphere: ")
                        << first;
      EXPECT_EQ(samples, static_cast<long>(cells) * 12 * 12 * 3);
    }
  }
}

}  // namespace
}  // namespace relief::shading
