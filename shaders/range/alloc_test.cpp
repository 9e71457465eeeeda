// No operation of any domain allocates: the global operator new is replaced
// by a counting one, and every operation runs under it.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "shaders/compile/compile.h"
#include "shaders/lang/stock_library.h"
#include "shaders/range/range.h"
#include "shaders/range/test_ops.h"
#include "shaders/tape/eval.h"

namespace {
std::atomic<long> g_allocations{0};
bool g_counting = false;
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(n ? n : 1);
}
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace relief::testing {
namespace {

template <class T>
long allocations_for_all_ops(T x, T y) {
  volatile double sink = 0;
  g_allocations = 0;
  g_counting = true;
  for (int o = 0; o < static_cast<int>(Op::kLast); ++o) {
    if (static_cast<Op>(o) == Op::kLastUnary) continue;
    T r = apply_op(static_cast<Op>(o), x, y);
    sink = sink + range_of(r).lo;
  }
  g_counting = false;
  return g_allocations.load();
}

TEST(NoAllocation, EveryOperationInEveryDomain) {
  // The counter itself must see an allocation, or this test could not fail.
  g_allocations = 0;
  g_counting = true;
  void* probe = ::operator new(16);  // a direct call: not elided like a new-expression
  g_counting = false;
  ::operator delete(probe);
  ASSERT_EQ(g_allocations.load(), 1);

  AffineSymbols::reset();
  EXPECT_EQ(allocations_for_all_ops(Interval(0.2, 0.7), Interval(1.1, 1.4)), 0);
  EXPECT_EQ(allocations_for_all_ops(ReducedAffine::variable(0.2, 0.7, 0),
                                    ReducedAffine::variable(1.1, 1.4, 1)),
            0);
  EXPECT_EQ(allocations_for_all_ops(Affine::variable(0.2, 0.7, kSymbolU),
                                    Affine::variable(1.1, 1.4, kSymbolV)),
            0);
  EXPECT_EQ(allocations_for_all_ops(Dual::variable(0.3, 0), Dual::variable(1.2, 1)), 0);
  EXPECT_EQ(allocations_for_all_ops(0.3, 1.2), 0);
  EXPECT_EQ(allocations_for_all_ops(0.3f, 1.2f), 0);
}

template <class T>
long allocations_for_a_run(const tape::Tape& t, T value) {
  tape::Evaluator<T> ev(t);
  for (std::size_t i = 0; i < t.input_names.size(); ++i) ev.reg(t.input_reg(i)) = value;
  ev.run();  // warm
  g_allocations = 0;
  g_counting = true;
  ev.run();
  g_counting = false;
  return g_allocations.load();
}

TEST(NoAllocation, TapeEvaluationInEveryDomain) {
  for (const char* file : {"wave.sl", "dented.sl", "nail.sl", "threads.sl"}) {
    lang::Diagnostics d;
    auto sh =
        shading::compile_shader(file, lang::stock_shaders().at(file), lang::stock_library(), d);
    ASSERT_TRUE(sh) << d.to_string();
    EXPECT_EQ(allocations_for_a_run(sh->bound, ReducedAffine::variable(0.2, 0.3, 0)), 0) << file;
    EXPECT_EQ(allocations_for_a_run(sh->bound, Affine::variable(0.2, 0.3, kSymbolU)), 0) << file;
    EXPECT_EQ(allocations_for_a_run(sh->bound, Interval(0.2, 0.3)), 0) << file;
    EXPECT_EQ(allocations_for_a_run(sh->hit, Dual::variable(0.25, 0)), 0) << file;
    EXPECT_EQ(allocations_for_a_run(sh->bound, 0.25), 0) << file;
  }
}

}  // namespace
}  // namespace relief::testing
