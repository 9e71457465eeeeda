// Tests of the double-precision noise core: value range, gradients against finite differences,
// C2 continuity across lattice faces, periodicity, cellnoise, special inputs, the floating-point
// error against an independent long-double evaluation, and the re-derivation of every bound
// constant by a rigorous branch-and-bound (docs/noise.md).
//
// Regenerating the constants (prints the literals for noise_core.cpp):
//   build/bin/noise_core_test --gtest_also_run_disabled_tests --gtest_filter='*PrintConstants*'
#include "shaders/range/noise_core.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <queue>
#include <random>
#include <vector>

namespace relief::perlin {
namespace {

// ================================================================================================
// Evaluation helpers: one calling convention for all three dimensions.
// ================================================================================================

template <int D>
double snoise(const std::array<double, D>& p, double* g) {
  if constexpr (D == 1) return snoise1(p[0], g);
  if constexpr (D == 2) return snoise2(p[0], p[1], g);
  if constexpr (D == 3) return snoise3(p[0], p[1], p[2], g);
}

template <int D>
double psnoise(const std::array<double, D>& p, const std::array<double, D>& per, double* g) {
  if constexpr (D == 1) return psnoise1(p[0], per[0], g);
  if constexpr (D == 2) return psnoise2(p[0], p[1], per[0], per[1], g);
  if constexpr (D == 3) return psnoise3(p[0], p[1], p[2], per[0], per[1], per[2], g);
}

template <int D>
double cellnoise(const std::array<double, D>& p) {
  if constexpr (D == 1) return cellnoise1(p[0]);
  if constexpr (D == 2) return cellnoise2(p[0], p[1]);
  if constexpr (D == 3) return cellnoise3(p[0], p[1], p[2]);
}

template <int D>
std::array<double, D> random_point(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  std::array<double, D> p;
  for (double& x : p) x = u(rng);
  return p;
}

// A point that is, on each axis with probability 1/2, within 1e-3 of a lattice face.
template <int D>
std::array<double, D> random_point_near_faces(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-300.0, 300.0), near(-1e-3, 1e-3);
  std::array<double, D> p = random_point<D>(rng, -300.0, 300.0);
  for (double& x : p) {
    if (rng() & 1) x = std::round(u(rng)) + near(rng);
  }
  return p;
}

// ================================================================================================
// Outward-rounded interval arithmetic for the branch-and-bound: every operation rounds to
// nearest and then steps one ulp outward, so the exact real result is always enclosed.
// ================================================================================================

double down(double x) { return std::nextafter(x, -std::numeric_limits<double>::infinity()); }
double up(double x) { return std::nextafter(x, std::numeric_limits<double>::infinity()); }

struct Iv {
  double lo, hi;
};

Iv pt(double x) { return {x, x}; }
Iv operator+(Iv a, Iv b) { return {down(a.lo + b.lo), up(a.hi + b.hi)}; }
Iv operator-(Iv a, Iv b) { return {down(a.lo - b.hi), up(a.hi - b.lo)}; }
Iv operator-(Iv a) { return {-a.hi, -a.lo}; }
Iv operator*(Iv a, Iv b) {
  const double p[4] = {a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi};
  return {down(*std::min_element(p, p + 4)), up(*std::max_element(p, p + 4))};
}
Iv operator*(double c, Iv a) { return pt(c) * a; }
double mag(Iv a) { return std::max(std::fabs(a.lo), std::fabs(a.hi)); }

// An integer multiple of an interval; exact (no widening) for 0 and powers of two.
Iv scale(int g, Iv a) {
  if (g == 0) return pt(0.0);
  const int m = g < 0 ? -g : g;
  Iv r = a;
  if ((m & (m - 1)) == 0) {
    r = {a.lo * m, a.hi * m};
  } else {
    r = static_cast<double>(m) * a;
  }
  return g < 0 ? -r : r;
}

// d^r/dt^r of the quintic fade s(t) = 6t^5 - 15t^4 + 10t^3, for r = 0..4.
Iv fade_deriv(int r, Iv t) {
  switch (r) {
    case 0:
      return t * t * t * (t * (t * pt(6.0) - pt(15.0)) + pt(10.0));
    case 1:
      return pt(30.0) * t * t * (t * (t - pt(2.0)) + pt(1.0));
    case 2:
      return pt(60.0) * t * (t * (pt(2.0) * t - pt(3.0)) + pt(1.0));
    case 3:
      return pt(60.0) + t * (pt(360.0) * t - pt(360.0));
    case 4:
      return pt(720.0) * t - pt(360.0);
  }
  ADD_FAILURE() << "fade derivative order " << r;
  return {-INFINITY, INFINITY};
}

// ================================================================================================
// The noise model used by the bounds. For a cell with fractional position f in [0,1]^D, corner
// c in {0,1}^D has weight w_c(f) = prod_k A_{c_k}(f_k) (A_1 = s, A_0 = 1 - s), offset
// d_c = f - c and gradient g_c; raw n(f) = sum_c w_c(f) g_c . d_c. A derivative D^beta of one
// corner's term is g_c . V_beta,c(f), with the vector (Leibniz, d linear with d/df_k d = e_k)
//   V_beta[m] = (D^beta w) d_m + beta_m (D^(beta - e_m) w).
// ================================================================================================

template <int D>
using Multi = std::array<int, D>;

template <int D>
struct Factors {
  Iv v[D][2][5];  // [axis][corner bit][derivative order]
};

template <int D>
void make_factors(const Iv* x, Factors<D>& f) {
  for (int k = 0; k < D; ++k) {
    for (int r = 0; r < 5; ++r) {
      const Iv s = fade_deriv(r, x[k]);
      f.v[k][1][r] = s;
      f.v[k][0][r] = r == 0 ? pt(1.0) - s : -s;
    }
  }
}

template <int D>
Iv dw(const Factors<D>& f, int corner, const Multi<D>& alpha) {
  Iv p = pt(1.0);
  for (int k = 0; k < D; ++k) {
    p = (k == 0) ? f.v[0][corner & 1][alpha[0]] : p * f.v[k][(corner >> k) & 1][alpha[k]];
  }
  return p;
}

template <int D>
void v_beta(const Factors<D>& f, const Iv* x, int corner, const Multi<D>& beta, Iv* out) {
  const Iv w = dw<D>(f, corner, beta);
  for (int m = 0; m < D; ++m) {
    const Iv dm = x[m] - pt(static_cast<double>((corner >> m) & 1));
    out[m] = w * dm;
    if (beta[m] > 0) {
      Multi<D> b = beta;
      --b[m];
      out[m] = out[m] + scale(beta[m], dw<D>(f, corner, b));
    }
  }
}

template <int D>
Iv dot(const Multi<D>& g, const Iv* v) {
  Iv s = scale(g[0], v[0]);
  for (int m = 1; m < D; ++m) s = s + scale(g[m], v[m]);
  return s;
}

// D^beta raw(f) for explicit corner gradients (gradients[c] for corner bit pattern c).
template <int D>
Iv model(const std::array<double, D>& fpos, const std::vector<Multi<D>>& gradients,
         const Multi<D>& beta) {
  Iv x[D];
  for (int k = 0; k < D; ++k) x[k] = pt(fpos[k]);
  Factors<D> f;
  make_factors<D>(x, f);
  Iv sum = pt(0.0);
  for (int c = 0; c < (1 << D); ++c) {
    Iv v[D];
    v_beta<D>(f, x, c, beta, v);
    sum = sum + dot<D>(gradients[c], v);
  }
  return sum;
}

template <int D>
std::vector<Multi<D>> distinct_gradient_set() {
  std::vector<Multi<D>> g;
  auto add = [&](Multi<D> v) {
    if (std::find(g.begin(), g.end(), v) == g.end()) g.push_back(v);
  };
  if constexpr (D == 1) {
    for (int v : detail::kGrad1) add({v});
  } else if constexpr (D == 2) {
    for (const auto& v : detail::kGrad2) add({v[0], v[1]});
  } else {
    for (const auto& v : detail::kGrad3) add({v[0], v[1], v[2]});
  }
  return g;
}

template <int D>
Multi<D> lattice_gradient(const std::array<int, D>& idx) {
  if constexpr (D == 1) {
    return {detail::kGrad1[detail::grad_index1(idx[0])]};
  } else if constexpr (D == 2) {
    const int* g = detail::kGrad2[detail::grad_index2(idx[0], idx[1])];
    return {g[0], g[1]};
  } else {
    const int* g = detail::kGrad3[detail::grad_index3(idx[0], idx[1], idx[2])];
    return {g[0], g[1], g[2]};
  }
}

// The gradients of the corners of the cell with lower corner cell (wrapped to 0..255).
template <int D>
std::vector<Multi<D>> cell_gradients(const std::array<int, D>& cell) {
  std::vector<Multi<D>> out;
  for (int c = 0; c < (1 << D); ++c) {
    std::array<int, D> idx;
    for (int k = 0; k < D; ++k) idx[k] = (cell[k] + ((c >> k) & 1)) & 255;
    out.push_back(lattice_gradient<D>(idx));
  }
  return out;
}

// ================================================================================================
// Branch-and-bound for sup over f in [0,1]^D and over all gradient assignments of D^beta0 raw.
//
// For fixed f the maximum over assignments separates per corner:
//   F(f) = max_assignments D^beta0 raw(f) = sum_c max_{g in G} g . V_beta0,c(f).
// G is closed under negating any axis, so F is also sup |D^beta0 raw| and F is symmetric under
// f_k -> 1 - f_k: the search runs on [0,1/2]^D (test GradientSetsAreSymmetric checks the
// closure). On a box with centre m and half-widths r, each corner term q = g.V is a polynomial:
//   q(m + delta) = q(m) + grad q(m) . delta + R,   |R| <= 1/2 sum_kl |H_kl(box)| r_k r_l.
// The linear parts make F's linearization a sum of maxima of affine functions, which is convex
// in delta, so its maximum over the box is at one of the 2^D vertices. Hence
//   ub(box) = max_vertices sum_c max_g hi(q_c,g(m) + grad q_c,g(m) . delta) + sum_c max_g R_c,g
// is a rigorous upper bound of F on the box (all terms in outward-rounded intervals), and it is
// second-order tight, so the search converges quickly even where F has kinks.
// lb(box) = sum_c max_g lo(q_c,g(m)) is a rigorous lower bound of F(m) <= sup F.
// ================================================================================================

template <int D>
struct BnbResult {
  double ub;  // rigorous: >= sup F
  double lb;  // rigorous: <= F(arg) <= sup F
  std::array<double, D> arg;
  long boxes;
};

template <int D>
class BranchAndBound {
 public:
  BranchAndBound(const Multi<D>& beta0, std::vector<Multi<D>> grads)
      : beta0_(beta0), grads_(std::move(grads)) {}

  BnbResult<D> run(double rel_tol, long max_boxes) {
    Box root;
    for (int k = 0; k < D; ++k) {
      root.lo[k] = 0.0;
      root.hi[k] = 0.5;
    }
    bound(root);
    BnbResult<D> res{root.ub, root.lb, mid(root), 1};
    std::priority_queue<Box> queue;
    queue.push(root);
    while (!queue.empty()) {
      const Box top = queue.top();
      if (top.ub <= res.lb + rel_tol * std::fabs(res.lb) || res.boxes >= max_boxes) {
        res.ub = std::max(top.ub, res.lb);
        return res;
      }
      queue.pop();
      int axis = 0;
      for (int k = 1; k < D; ++k) {
        if (top.hi[k] - top.lo[k] > top.hi[axis] - top.lo[axis]) axis = k;
      }
      const double m = 0.5 * (top.lo[axis] + top.hi[axis]);  // exact: boxes are dyadic
      Box child[2] = {top, top};
      child[0].hi[axis] = m;
      child[1].lo[axis] = m;
      for (Box& c : child) {
        bound(c);
        ++res.boxes;
        if (c.lb > res.lb) {
          res.lb = c.lb;
          res.arg = mid(c);
        }
      }
      // A box whose upper bound does not exceed the best lower bound cannot hold anything above
      // it; the returned ub is never below res.lb, so dropping such boxes keeps ub rigorous.
      for (const Box& c : child) {
        if (c.ub > res.lb) queue.push(c);
      }
    }
    res.ub = res.lb;
    return res;
  }

 private:
  static constexpr int kCorners = 1 << D;
  static constexpr int kMaxGrads = 16;

  struct Box {
    double lo[D], hi[D];
    double ub = 0.0, lb = 0.0;
    bool operator<(const Box& o) const { return ub < o.ub; }
  };

  static std::array<double, D> mid(const Box& b) {
    std::array<double, D> m;
    for (int k = 0; k < D; ++k) m[k] = 0.5 * (b.lo[k] + b.hi[k]);
    return m;
  }

  void bound(Box& box) const {
    Iv xm[D], xb[D];
    double r[D];
    for (int k = 0; k < D; ++k) {
      xm[k] = pt(0.5 * (box.lo[k] + box.hi[k]));
      xb[k] = {box.lo[k], box.hi[k]};
      r[k] = 0.5 * (box.hi[k] - box.lo[k]);
    }
    Factors<D> fm, fb;
    make_factors<D>(xm, fm);
    make_factors<D>(xb, fb);
    const int ng = static_cast<int>(grads_.size());

    Iv a[kCorners][kMaxGrads];
    Iv b[kCorners][kMaxGrads][D];
    double rem_sum = 0.0;  // sum_c max_g R_c,g, rounded up
    double lb = 0.0;       // rounded down
    for (int c = 0; c < kCorners; ++c) {
      Iv v0[D], v1[D][D], v2[D][D][D];
      v_beta<D>(fm, xm, c, beta0_, v0);
      for (int l = 0; l < D; ++l) {
        Multi<D> bl = beta0_;
        ++bl[l];
        v_beta<D>(fm, xm, c, bl, v1[l]);
        for (int k = 0; k <= l; ++k) {
          Multi<D> bkl = bl;
          ++bkl[k];
          v_beta<D>(fb, xb, c, bkl, v2[k][l]);
        }
      }
      double rem_max = 0.0, lb_max = -INFINITY;
      for (int gi = 0; gi < ng; ++gi) {
        const Multi<D>& g = grads_[gi];
        a[c][gi] = dot<D>(g, v0);
        for (int l = 0; l < D; ++l) b[c][gi][l] = dot<D>(g, v1[l]);
        Iv rem = pt(0.0);
        for (int l = 0; l < D; ++l) {
          for (int k = 0; k <= l; ++k) {
            const double w = (k == l) ? 0.5 : 1.0;  // off-diagonal terms appear twice
            rem = rem + pt(w * mag(dot<D>(g, v2[k][l]))) * pt(r[k]) * pt(r[l]);
          }
        }
        rem_max = std::max(rem_max, rem.hi);
        lb_max = std::max(lb_max, a[c][gi].lo);
      }
      rem_sum = up(rem_sum + rem_max);
      lb = down(lb + lb_max);
    }

    double best = -INFINITY;
    for (int vert = 0; vert < (1 << D); ++vert) {
      double phi = 0.0;
      for (int c = 0; c < kCorners; ++c) {
        double corner_max = -INFINITY;
        for (int gi = 0; gi < ng; ++gi) {
          double h = a[c][gi].hi;
          for (int l = 0; l < D; ++l) {
            h = up(h + ((vert >> l) & 1 ? up(b[c][gi][l].hi * r[l]) : up(-b[c][gi][l].lo * r[l])));
          }
          corner_max = std::max(corner_max, h);
        }
        phi = up(phi + corner_max);
      }
      best = std::max(best, phi);
    }
    box.ub = up(best + rem_sum);
    box.lb = lb;
  }

  Multi<D> beta0_;
  std::vector<Multi<D>> grads_;
};

// The bounds of one dimension: raw value, first derivative (axis 0 stands for all axes by the
// permutation symmetry of G), and the second derivatives (0,0) and (0,1).
struct DimBounds {
  BnbResult<3> value, grad, hess_diag, hess_mixed;  // only the first D coordinates are used
  double hess_ub() const { return std::max(hess_diag.ub, hess_mixed.ub); }
  double hess_lb() const { return std::max(hess_diag.lb, hess_mixed.lb); }
};

template <int D>
BnbResult<3> widen(const BnbResult<D>& r) {
  BnbResult<3> o{r.ub, r.lb, {0, 0, 0}, r.boxes};
  for (int k = 0; k < D; ++k) o.arg[k] = r.arg[k];
  return o;
}

template <int D>
DimBounds derive_bounds(double rel_tol, long max_boxes) {
  const auto grads = distinct_gradient_set<D>();
  auto run = [&](Multi<D> beta) {
    return widen<D>(BranchAndBound<D>(beta, grads).run(rel_tol, max_boxes));
  };
  DimBounds b;
  Multi<D> e0{}, e00{}, e01{};
  e0[0] = 1;
  e00[0] = 2;
  b.value = run(Multi<D>{});
  b.grad = run(e0);
  b.hess_diag = run(e00);
  if constexpr (D >= 2) {
    e01[0] = 1;
    e01[1] = 1;
    b.hess_mixed = run(e01);
  } else {
    b.hess_mixed = BnbResult<3>{0.0, 0.0, {0, 0, 0}, 0};
  }
  return b;
}

// ================================================================================================
// A priori bound of the floating-point error of the implementation (docs/noise.md, "Evaluation
// error"): mirrors the operation sequence of noise_core.cpp with magnitude bounds. Returns the
// bound for the normalized value and gradient components, in units of absolute error.
// ================================================================================================

double a_priori_eval_error(int d) {
  const double u = 0x1p-53;
  const double ds_max = 15.0 / 8.0;        // max of fade' = 30 t^2 (1-t)^2
  const double e_s = 67 * u + ds_max * u;  // fade, including the error of f
  const double e_ds = 182 * u + 5.78 * u;  // fade', including the error of f (|fade''|<5.78)
  const double vmax[3] = {4, 3, 2};        // max |g . d| per corner
  const double gmax[3] = {4, 2, 1};        // max |g_j|
  const double e_dot[3] = {12 * u, 9 * u, 6 * u};  // corner dot product, incl. errors of d
  const double v = vmax[d - 1];
  double ev = e_dot[d - 1];  // value error so far
  double eg = 0.0;           // gradient error so far (corner gradients are exact)
  double gam = gmax[d - 1];  // gradient magnitude bound so far
  for (int level = 0; level < d; ++level) {
    // r.v = a.v + t (b.v - a.v)
    const double ev_next = ev + 2 * v * e_s + 5 * v * u;
    // r.g[j] = a.g + t (b.g - a.g), then r.g[k] += dt * (b.v - a.v)
    const double e_lerp = eg + 2 * gam * e_s + 5 * gam * u;
    const double e_extra = 2 * v * e_ds + ds_max * (2 * ev + 2 * v * u) + ds_max * 2 * v * u;
    const double gam_next = gam + 2 * v * ds_max;
    eg = e_lerp + e_extra + gam_next * u;
    gam = gam_next;
    ev = ev_next;
  }
  const double scale = kNoiseScale[d - 1];
  const double value_err = scale * ev + u;  // |snoise| <= 1
  const double grad_err = scale * eg + scale * gam * u;
  return 1.01 * std::max(value_err, grad_err);  // 1% covers the neglected second-order terms
}

// ================================================================================================
// An independent evaluation in long double (64-bit significand) of the same function, written
// as the direct corner sum rather than nested lerps.
// ================================================================================================

template <int D>
long double reference(const std::array<double, D>& p, long double* grad) {
  std::array<int, D> cell;
  std::array<long double, D> f, s, ds;
  for (int k = 0; k < D; ++k) {
    const long double fl = std::floor(static_cast<long double>(p[k]));
    f[k] = static_cast<long double>(p[k]) - fl;
    cell[k] = static_cast<int>(static_cast<std::int64_t>(std::fmod(fl, 256.0L) + 256.0L) & 255);
    const long double t = f[k];
    s[k] = t * t * t * (t * (t * 6 - 15) + 10);
    ds[k] = 30 * t * t * (1 - t) * (1 - t);
  }
  const auto gs = cell_gradients<D>(cell);
  long double value = 0;
  std::array<long double, D> g{};
  for (int c = 0; c < (1 << D); ++c) {
    long double w = 1, gd = 0;
    std::array<long double, D> fac, dfac;
    for (int k = 0; k < D; ++k) {
      const int bit = (c >> k) & 1;
      fac[k] = bit ? s[k] : 1 - s[k];
      dfac[k] = bit ? ds[k] : -ds[k];
      w *= fac[k];
      gd += gs[c][k] * (f[k] - bit);
    }
    value += w * gd;
    for (int j = 0; j < D; ++j) {
      long double dwj = dfac[j];
      for (int k = 0; k < D; ++k) {
        if (k != j) dwj *= fac[k];
      }
      g[j] += dwj * gd + w * gs[c][j];
    }
  }
  const long double scale = kNoiseScale[D - 1];
  for (int j = 0; j < D; ++j) grad[j] = g[j] * scale;
  return value * scale;
}

// ================================================================================================
// Tests
// ================================================================================================

template <int D>
void check_value_bound_and_mean() {
  std::mt19937_64 rng(1234 + D);
  const int n = 1000000;
  double sum = 0.0, sum2 = 0.0, maxabs = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto p =
        (i & 3) ? random_point<D>(rng, -1000.0, 1000.0) : random_point_near_faces<D>(rng);
    const double v = snoise<D>(p, nullptr);
    ASSERT_LE(std::fabs(v), 1.0) << "dimension " << D;
    sum += v;
    sum2 += v * v;
    maxabs = std::max(maxabs, std::fabs(v));
  }
  const double mean = sum / n, rms = std::sqrt(sum2 / n);
  std::printf("snoise%d: %d random points: mean %+.5f, rms %.4f, max |value| %.4f\n", D, n, mean,
              rms, maxabs);
  EXPECT_LT(std::fabs(mean), 0.01);
  EXPECT_GT(rms, 0.1);
}

TEST(NoiseCore, ValueBoundAndMean1D) { check_value_bound_and_mean<1>(); }
TEST(NoiseCore, ValueBoundAndMean2D) { check_value_bound_and_mean<2>(); }
TEST(NoiseCore, ValueBoundAndMean3D) { check_value_bound_and_mean<3>(); }

// Random search plus hill-climbing on the implementation itself, to report how close the
// normalization is to the values the actual permutation produces. The noise has period 256.
template <int D>
double sampled_max(long samples, int starts, std::array<double, D>* where = nullptr) {
  std::mt19937_64 rng(99 + D);
  using Sample = std::pair<double, std::array<double, D>>;
  auto greater = [](const Sample& a, const Sample& b) { return a.first > b.first; };
  std::priority_queue<Sample, std::vector<Sample>, decltype(greater)> top(greater);  // min-heap
  for (long i = 0; i < samples; ++i) {
    const auto p = random_point<D>(rng, 0.0, 256.0);
    const double v = std::fabs(snoise<D>(p, nullptr));
    if (static_cast<int>(top.size()) < starts) {
      top.push({v, p});
    } else if (v > top.top().first) {
      top.pop();
      top.push({v, p});
    }
  }
  std::vector<Sample> best;
  for (; !top.empty(); top.pop()) best.push_back(top.top());
  double overall = 0.0;
  for (const Sample& start : best) {
    auto p = start.second;
    double g[D];
    double v = snoise<D>(p, g);
    const double sign = v < 0 ? -1.0 : 1.0;
    double step = 1e-2;
    for (int it = 0; it < 4000 && step > 1e-12; ++it) {
      double norm = 0.0;
      for (int k = 0; k < D; ++k) norm += g[k] * g[k];
      norm = std::sqrt(norm);
      if (norm == 0.0) break;
      auto q = p;
      for (int k = 0; k < D; ++k) q[k] += sign * step * g[k] / norm;
      double gq[D];
      const double vq = snoise<D>(q, gq);
      if (sign * vq > sign * v) {
        p = q;
        v = vq;
        std::copy(gq, gq + D, g);
        step *= 1.5;
      } else {
        step *= 0.5;
      }
    }
    if (std::fabs(v) > overall) {
      overall = std::fabs(v);
      if (where != nullptr) *where = p;
    }
  }
  return overall;
}

TEST(NoiseCore, SampledMaximumVersusNormalization) {
  const double m1 = sampled_max<1>(100000, 50);
  const double m2 = sampled_max<2>(1000000, 100);
  const double m3 = sampled_max<3>(2000000, 200);
  std::printf(
      "largest |snoise| by random search + hill climbing (bound 1):\n"
      "  1D %.6f   2D %.6f   3D %.6f\n",
      m1, m2, m3);
  for (double m : {m1, m2, m3}) {
    EXPECT_LE(m, 1.0);
    EXPECT_GT(m, 0.7);  // a much smaller maximum would mean a broken (or far too loose) scale
  }
}

// The long search quoted in docs/noise.md (about 20 s; not run by default).
TEST(NoiseCore, DISABLED_SampledMaximumLong3D) {
  std::array<double, 3> where;
  const double m = sampled_max<3>(200000000, 3000, &where);
  std::printf("3D, 2e8 samples + 3000 climbs: largest |snoise3| %.6f at (%.6f, %.6f, %.6f)\n", m,
              where[0], where[1], where[2]);
  EXPECT_LE(m, 1.0);
}

template <int D>
void check_gradient_against_differences() {
  std::mt19937_64 rng(777 + D);
  const double h = 1e-5;
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const auto p = (i & 1) ? random_point<D>(rng, -500.0, 500.0) : random_point_near_faces<D>(rng);
    double g[D];
    snoise<D>(p, g);
    for (int k = 0; k < D; ++k) {
      auto pp = p, pm = p;
      pp[k] += h;
      pm[k] -= h;
      const double fd = (snoise<D>(pp, nullptr) - snoise<D>(pm, nullptr)) / (pp[k] - pm[k]);
      worst = std::max(worst, std::fabs(fd - g[k]));
      ASSERT_NEAR(fd, g[k], 1e-6) << "dimension " << D << " axis " << k;
    }
  }
  std::printf("snoise%d: max |central difference - gradient| = %.3g\n", D, worst);
}

TEST(NoiseCore, GradientMatchesCentralDifferences1D) { check_gradient_against_differences<1>(); }
TEST(NoiseCore, GradientMatchesCentralDifferences2D) { check_gradient_against_differences<2>(); }
TEST(NoiseCore, GradientMatchesCentralDifferences3D) { check_gradient_against_differences<3>(); }

// Finite-difference Hessian of the analytic gradient, and the gradient itself, against the
// bound constants. Also hill-climbs the gradient to report how close the constants get.
template <int D>
void check_derivative_bounds() {
  std::mt19937_64 rng(4242 + D);
  const double h = 1e-6;
  double max_grad = 0.0, max_hess = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const auto p = (i & 1) ? random_point<D>(rng, -500.0, 500.0) : random_point_near_faces<D>(rng);
    double g[D];
    snoise<D>(p, g);
    for (int j = 0; j < D; ++j) {
      max_grad = std::max(max_grad, std::fabs(g[j]));
      ASSERT_LE(std::fabs(g[j]), kGradBound[D - 1] + kEvalError[D - 1]);
    }
    for (int k = 0; k < D; ++k) {
      auto pp = p, pm = p;
      pp[k] += h;
      pm[k] -= h;
      double gp[D], gm[D];
      snoise<D>(pp, gp);
      snoise<D>(pm, gm);
      for (int j = 0; j < D; ++j) {
        const double hjk = (gp[j] - gm[j]) / (pp[k] - pm[k]);
        max_hess = std::max(max_hess, std::fabs(hjk));
        // slack: the difference quotient's truncation (h^2 x third derivative) and rounding
        ASSERT_LE(std::fabs(hjk), kHessBound[D - 1] * (1 + 1e-6) + 1e-4);
      }
    }
  }
  std::printf(
      "snoise%d: sampled max |grad_j| %.4f (kGradBound %.4f), max |H_jk| %.4f "
      "(kHessBound %.4f)\n",
      D, max_grad, kGradBound[D - 1], max_hess, kHessBound[D - 1]);
}

TEST(NoiseCore, DerivativesWithinBounds1D) { check_derivative_bounds<1>(); }
TEST(NoiseCore, DerivativesWithinBounds2D) { check_derivative_bounds<2>(); }
TEST(NoiseCore, DerivativesWithinBounds3D) { check_derivative_bounds<3>(); }

// Value and gradient agree on both sides of a lattice face (C1), and so do the one-sided
// difference quotients of the gradient (C2). A cubic fade would fail the last check: its second
// derivative jumps by O(1) at faces.
template <int D>
void check_continuity_across_faces() {
  std::mt19937_64 rng(31337 + D);
  const double h = 1e-6;
  double worst_v = 0.0, worst_g = 0.0, worst_h = 0.0;
  for (int i = 0; i < 20000; ++i) {
    auto p = random_point<D>(rng, -200.0, 200.0);
    const int k = static_cast<int>(rng() % D);
    p[k] = std::round(p[k]);
    auto left = p;
    left[k] = std::nextafter(p[k], -INFINITY);
    double gl[D], gr[D];
    const double vl = snoise<D>(left, gl), vr = snoise<D>(p, gr);
    worst_v = std::max(worst_v, std::fabs(vl - vr));
    for (int j = 0; j < D; ++j) worst_g = std::max(worst_g, std::fabs(gl[j] - gr[j]));
    auto pl = p, pr = p;
    pl[k] -= h;
    pr[k] += h;
    double gpl[D], gpr[D];
    snoise<D>(pl, gpl);
    snoise<D>(pr, gpr);
    for (int j = 0; j < D; ++j) {
      const double h_left = (gr[j] - gpl[j]) / h, h_right = (gpr[j] - gr[j]) / h;
      worst_h = std::max(worst_h, std::fabs(h_left - h_right));
    }
  }
  std::printf("snoise%d across faces: max jump value %.3g, gradient %.3g, one-sided Hessian %.3g\n",
              D, worst_v, worst_g, worst_h);
  EXPECT_LT(worst_v, 1e-12);
  EXPECT_LT(worst_g, 1e-10);
  EXPECT_LT(worst_h, 1e-2);
}

TEST(NoiseCore, ContinuousAcrossLatticeFaces1D) { check_continuity_across_faces<1>(); }
TEST(NoiseCore, ContinuousAcrossLatticeFaces2D) { check_continuity_across_faces<2>(); }
TEST(NoiseCore, ContinuousAcrossLatticeFaces3D) { check_continuity_across_faces<3>(); }

// The use the range-domain noise makes of the constants: along any segment from c to x (even
// across several cells, and for the periodic variant) n(x) lies in n(c) + grad(c).(x-c) +- 1/2
// sum_jk H |dx_j| |dx_k|, widened by the evaluation error of n(x), n(c) and grad(c).
template <int D>
void check_taylor_enclosure_across_cells() {
  std::mt19937_64 rng(2718 + D);
  std::uniform_real_distribution<double> len(-1.5, 1.5);
  double tightest = 0.0;  // largest |remainder| / bound seen
  for (int i = 0; i < 200000; ++i) {
    const auto c = random_point<D>(rng, -100.0, 100.0);
    auto x = c;
    double l1 = 0.0;
    const double scale = std::pow(10.0, -3.0 * std::uniform_real_distribution<double>(0, 1)(rng));
    for (int k = 0; k < D; ++k) {
      x[k] = c[k] + scale * len(rng);
      l1 += std::fabs(x[k] - c[k]);
    }
    // Every fourth segment uses a small period: wrapping keeps the noise C2.
    std::array<double, D> per;
    for (double& q : per) q = (i & 3) ? 256.0 : static_cast<double>(1 + rng() % 4);
    double gc[D];
    const double nc = psnoise<D>(c, per, gc), nx = psnoise<D>(x, per, nullptr);
    double lin = nc;
    for (int k = 0; k < D; ++k) lin += gc[k] * (x[k] - c[k]);
    const double bound = 0.5 * kHessBound[D - 1] * l1 * l1;
    const double slack = (2 + l1) * kEvalError[D - 1] + 1e-14;  // + rounding of lin, l1
    ASSERT_LE(std::fabs(nx - lin), bound + slack) << "dimension " << D;
    if (bound > 1e-9) tightest = std::max(tightest, std::fabs(nx - lin) / bound);
  }
  std::printf("snoise%d: largest Taylor remainder / Hessian bound over segments: %.3f\n", D,
              tightest);
}

TEST(NoiseCore, TaylorEnclosureAcrossCells1D) { check_taylor_enclosure_across_cells<1>(); }
TEST(NoiseCore, TaylorEnclosureAcrossCells2D) { check_taylor_enclosure_across_cells<2>(); }
TEST(NoiseCore, TaylorEnclosureAcrossCells3D) { check_taylor_enclosure_across_cells<3>(); }

template <int D>
void check_periodic() {
  std::mt19937_64 rng(5150 + D);
  std::uniform_int_distribution<int> per(1, 40), shift(-3, 3);
  for (int i = 0; i < 50000; ++i) {
    std::array<double, D> period;
    for (double& q : period) q = per(rng);
    // Coordinates on a 2^-30 grid so that adding a multiple of the period is exact.
    auto p = random_point<D>(rng, -100.0, 100.0);
    for (double& x : p) x = std::ldexp(std::round(std::ldexp(x, 30)), -30);
    double g0[D];
    const double v0 = psnoise<D>(p, period, g0);
    ASSERT_LE(std::fabs(v0), 1.0);
    for (int k = 0; k < D; ++k) {
      auto q = p;
      q[k] += shift(rng) * period[k];
      double g1[D];
      const double v1 = psnoise<D>(q, period, g1);
      ASSERT_EQ(v0, v1) << "dimension " << D << " axis " << k << " period " << period[k];
      for (int j = 0; j < D; ++j) ASSERT_EQ(g0[j], g1[j]);
    }
  }
  // Rounding of periods, degenerate periods, and the period-256 identity.
  for (int i = 0; i < 1000; ++i) {
    const auto p = random_point<D>(rng, -1000.0, 1000.0);
    std::array<double, D> p3, p34, p256, pbig, pnan, pzero, pneg, pone;
    for (int k = 0; k < D; ++k) {
      p3[k] = 3.0;
      p34[k] = 3.4;
      p256[k] = 256.0;
      pbig[k] = 1e300;
      pnan[k] = NAN;
      pzero[k] = 0.2;
      pneg[k] = -5.0;
      pone[k] = 1.0;
    }
    EXPECT_EQ(psnoise<D>(p, p3, nullptr), psnoise<D>(p, p34, nullptr));
    EXPECT_EQ(psnoise<D>(p, p256, nullptr), snoise<D>(p, nullptr));
    EXPECT_EQ(psnoise<D>(p, pbig, nullptr), snoise<D>(p, nullptr));
    EXPECT_EQ(psnoise<D>(p, pnan, nullptr), psnoise<D>(p, pone, nullptr));
    EXPECT_EQ(psnoise<D>(p, pzero, nullptr), psnoise<D>(p, pone, nullptr));
    EXPECT_EQ(psnoise<D>(p, pneg, nullptr), psnoise<D>(p, pone, nullptr));
    EXPECT_LE(std::fabs(psnoise<D>(p, pone, nullptr)), 1.0);
  }
}

TEST(NoiseCore, PeriodicWithIntegerPeriod1D) { check_periodic<1>(); }
TEST(NoiseCore, PeriodicWithIntegerPeriod2D) { check_periodic<2>(); }
TEST(NoiseCore, PeriodicWithIntegerPeriod3D) { check_periodic<3>(); }

TEST(NoiseCore, PeriodicValueBound) {
  std::mt19937_64 rng(8080);
  std::uniform_real_distribution<double> per(0.0, 12.0);
  for (int i = 0; i < 300000; ++i) {
    const auto p = random_point<3>(rng, -50.0, 50.0);
    const double v1 = psnoise1(p[0], per(rng), nullptr);
    const double v2 = psnoise2(p[0], p[1], per(rng), per(rng), nullptr);
    const double v3 = psnoise3(p[0], p[1], p[2], per(rng), per(rng), per(rng), nullptr);
    ASSERT_LE(std::fabs(v1), 1.0);
    ASSERT_LE(std::fabs(v2), 1.0);
    ASSERT_LE(std::fabs(v3), 1.0);
  }
}

template <int D>
void check_cellnoise() {
  std::mt19937_64 rng(606 + D);
  std::uniform_real_distribution<double> frac(0.0, 1.0);
  int equal_neighbours = 0, trials = 20000;
  double sum = 0.0;
  for (int i = 0; i < trials; ++i) {
    auto cell = random_point<D>(rng, -1e6, 1e6);
    for (double& x : cell) x = std::floor(x);
    const double v = cellnoise<D>(cell);
    ASSERT_GE(v, 0.0);
    ASSERT_LT(v, 1.0);
    sum += v;
    for (int j = 0; j < 8; ++j) {
      auto q = cell;
      for (double& x : q) x += frac(rng);
      ASSERT_EQ(cellnoise<D>(q), v);
    }
    auto q = cell;
    const int k = static_cast<int>(rng() % D);
    q[k] += (rng() & 1) ? 1.0 : -1.0;
    if (cellnoise<D>(q) == v) ++equal_neighbours;
  }
  EXPECT_LT(equal_neighbours, trials / 100);
  EXPECT_NEAR(sum / trials, 0.5, 0.01);
  // The cell is [i, i+1): the value changes exactly at the integer, not just before it.
  std::array<double, D> a{}, b{};
  for (int k = 0; k < D; ++k) {
    a[k] = 5.0;
    b[k] = 5.0;
  }
  b[0] = std::nextafter(5.0, 0.0);
  EXPECT_NE(cellnoise<D>(a), cellnoise<D>(b));
}

TEST(NoiseCore, Cellnoise1D) { check_cellnoise<1>(); }
TEST(NoiseCore, Cellnoise2D) { check_cellnoise<2>(); }
TEST(NoiseCore, Cellnoise3D) { check_cellnoise<3>(); }

TEST(NoiseCore, SpecialInputsAreDefined) {
  const double inf = std::numeric_limits<double>::infinity();
  const double specials[] = {NAN,          inf,    -inf,    1e300,   -1e300,   0x1p60,     -0x1p60,
                             0x1p60 + 256, 0x1p62, -0x1p63, DBL_MAX, -DBL_MAX, 0x1p52 + 1, -1e-20,
                             -0x1p-1074,   -0.0,   0x1p40,  -0x1p40, 4.5e15,   -3.7e18};
  const double ordinary[] = {0.3, -7.25, 1e5 + 0.5};
  for (double s : specials) {
    for (double o : ordinary) {
      double g[3] = {7, 7, 7};
      auto check = [&](double v, int d) {
        EXPECT_LE(std::fabs(v), 1.0) << s;
        EXPECT_FALSE(std::isnan(v)) << s;
        for (int j = 0; j < d; ++j) EXPECT_TRUE(std::isfinite(g[j])) << s;
      };
      check(snoise1(s, g), 1);
      check(snoise2(s, o, g), 2);
      check(snoise2(o, s, g), 2);
      check(snoise3(s, o, o, g), 3);
      check(snoise3(o, o, s, g), 3);
      check(psnoise1(s, 7.0, g), 1);
      check(psnoise2(s, o, 3.0, s, g), 2);
      check(psnoise3(o, s, o, s, 5.0, 1e200, g), 3);
      for (double c : {cellnoise1(s), cellnoise2(s, o), cellnoise3(o, s, o)}) {
        EXPECT_GE(c, 0.0) << s;
        EXPECT_LT(c, 1.0) << s;
      }
    }
  }
  // The documented values: non-finite coordinates give 0 and a zero gradient; cellnoise treats
  // them as 0.
  double g[3] = {7, 7, 7};
  EXPECT_EQ(snoise3(NAN, 0.5, 0.5, g), 0.0);
  EXPECT_EQ(g[0], 0.0);
  EXPECT_EQ(g[1], 0.0);
  EXPECT_EQ(g[2], 0.0);
  EXPECT_EQ(snoise1(inf, nullptr), 0.0);
  EXPECT_EQ(psnoise2(0.5, -inf, 4, 4, nullptr), 0.0);
  EXPECT_EQ(cellnoise2(NAN, 3.5), cellnoise2(0.0, 3.5));
  EXPECT_EQ(cellnoise1(inf), cellnoise1(0.5));
  // Beyond 2^52 coordinates are integers: lattice points, where 1D noise is 0.
  EXPECT_EQ(snoise1(1e300, nullptr), 0.0);
  EXPECT_EQ(snoise3(1e300, -1e300, 0x1p60, nullptr), 0.0);
  // Period 256 equals no period even where floor(x) no longer fits an int64.
  EXPECT_EQ(psnoise2(1e300, 0.25, 256, 256, nullptr), snoise2(1e300, 0.25, nullptr));
  EXPECT_EQ(psnoise2(0x1p61 + 512, 0.25, 3, 256, nullptr),
            psnoise2(std::fmod(0x1p61 + 512, 3.0), 0.25, 3, 256, nullptr));
}

template <int D>
void check_eval_error() {
  std::mt19937_64 rng(9001 + D);
  std::uniform_real_distribution<double> expo(-20.0, 40.0);
  double worst_v = 0.0, worst_g = 0.0;
  for (int i = 0; i < 300000; ++i) {
    std::array<double, D> p;
    for (double& x : p) {
      // magnitudes from 1e-6 to 2^40, both signs, and some exact lattice neighbourhoods
      const double m = std::ldexp(std::uniform_real_distribution<double>(0.5, 1.0)(rng),
                                  static_cast<int>(expo(rng)));
      x = (rng() & 1) ? m : -m;
      if ((rng() & 7) == 0) x = std::round(x) + std::ldexp(1.0, -static_cast<int>(rng() % 60));
      x = std::clamp(x, -kMaxExactCoord, kMaxExactCoord);
    }
    double g[D];
    long double gr[D];
    const double v = snoise<D>(p, g);
    const long double vr = reference<D>(p, gr);
    worst_v = std::max(worst_v, static_cast<double>(std::fabs(v - vr)));
    for (int j = 0; j < D; ++j)
      worst_g = std::max(worst_g, static_cast<double>(std::fabs(g[j] - gr[j])));
  }
  std::printf(
      "snoise%d vs long double: max error value %.3g, gradient %.3g; kEvalError %.3g "
      "(a priori derivation %.3g)\n",
      D, worst_v, worst_g, kEvalError[D - 1], a_priori_eval_error(D));
  EXPECT_LE(worst_v, kEvalError[D - 1]);
  EXPECT_LE(worst_g, kEvalError[D - 1]);
  EXPECT_GE(kEvalError[D - 1], a_priori_eval_error(D));
}

TEST(NoiseCore, EvalErrorAgainstLongDouble1D) { check_eval_error<1>(); }
TEST(NoiseCore, EvalErrorAgainstLongDouble2D) { check_eval_error<2>(); }
TEST(NoiseCore, EvalErrorAgainstLongDouble3D) { check_eval_error<3>(); }

// ------------------------------------------------------------------------------------------------
// The bound model against the implementation, and the bound constants against the B&B.
// ------------------------------------------------------------------------------------------------

template <int D>
bool closed_under_symmetries(const std::vector<Multi<D>>& set) {
  auto has = [&](const Multi<D>& v) { return std::find(set.begin(), set.end(), v) != set.end(); };
  for (const auto& g : set) {
    for (int k = 0; k < D; ++k) {
      Multi<D> r = g;
      r[k] = -r[k];
      if (!has(r)) return false;
    }
    for (int k = 0; k + 1 < D; ++k) {
      Multi<D> r = g;
      std::swap(r[k], r[k + 1]);  // adjacent transpositions generate all permutations
      if (!has(r)) return false;
    }
  }
  return true;
}

TEST(NoiseBounds, GradientSetsAreSymmetric) {
  EXPECT_TRUE(closed_under_symmetries<1>(distinct_gradient_set<1>()));
  EXPECT_TRUE(closed_under_symmetries<2>(distinct_gradient_set<2>()));
  EXPECT_TRUE(closed_under_symmetries<3>(distinct_gradient_set<3>()));
  EXPECT_EQ(distinct_gradient_set<3>().size(), 12u);
  EXPECT_EQ(distinct_gradient_set<2>().size(), 8u);
  EXPECT_EQ(distinct_gradient_set<1>().size(), 8u);
}

// The B&B's model of the raw noise and its derivatives is the implemented function.
template <int D>
void check_model_matches_implementation() {
  std::mt19937_64 rng(1111 + D);
  const double h = 1e-6;
  for (int i = 0; i < 3000; ++i) {
    const auto p = random_point<D>(rng, -300.0, 300.0);
    std::array<int, D> cell;
    std::array<double, D> f;
    for (int k = 0; k < D; ++k) {
      const double fl = std::floor(p[k]);
      f[k] = p[k] - fl;
      cell[k] = static_cast<int>(static_cast<std::int64_t>(fl) & 255);
    }
    const auto gs = cell_gradients<D>(cell);
    const double s = kNoiseScale[D - 1];
    double g[D];
    const double v = snoise<D>(p, g);
    const Iv mv = model<D>(f, gs, Multi<D>{});
    ASSERT_NEAR(v, 0.5 * (mv.lo + mv.hi) * s, 1e-12);
    for (int j = 0; j < D; ++j) {
      Multi<D> ej{};
      ej[j] = 1;
      const Iv mg = model<D>(f, gs, ej);
      ASSERT_NEAR(g[j], 0.5 * (mg.lo + mg.hi) * s, 1e-11);
      for (int k = 0; k < D; ++k) {
        Multi<D> ejk = ej;
        ++ejk[k];
        if (f[k] < 2 * h || f[k] > 1 - 2 * h) continue;
        auto pp = p, pm = p;
        pp[k] += h;
        pm[k] -= h;
        double gp[D], gm[D];
        snoise<D>(pp, gp);
        snoise<D>(pm, gm);
        const Iv mh = model<D>(f, gs, ejk);
        ASSERT_NEAR((gp[j] - gm[j]) / (pp[k] - pm[k]), 0.5 * (mh.lo + mh.hi) * s, 1e-5);
      }
    }
  }
}

TEST(NoiseBounds, ModelMatchesImplementation1D) { check_model_matches_implementation<1>(); }
TEST(NoiseBounds, ModelMatchesImplementation2D) { check_model_matches_implementation<2>(); }
TEST(NoiseBounds, ModelMatchesImplementation3D) { check_model_matches_implementation<3>(); }

// The point the value B&B found, with the maximizing gradient per corner, reaches lb: the bound
// is attained by an actual gradient assignment (so it cannot be tightened by the per-corner
// argument, only by knowing the permutation).
template <int D>
void check_lower_bound_attained(const BnbResult<3>& r) {
  const auto grads = distinct_gradient_set<D>();
  std::array<double, D> f;
  for (int k = 0; k < D; ++k) f[k] = r.arg[k];
  std::vector<Multi<D>> best(1 << D);
  for (int c = 0; c < (1 << D); ++c) {
    double bv = -INFINITY;
    for (const auto& g : grads) {
      std::vector<Multi<D>> one(1 << D, Multi<D>{});
      one[c] = g;
      const Iv q = model<D>(f, one, Multi<D>{});
      if (q.lo > bv) {
        bv = q.lo;
        best[c] = g;
      }
    }
  }
  EXPECT_GE(model<D>(f, best, Multi<D>{}).hi, r.lb);
}

double round_up_sig(double x, int digits) {
  const double e = std::pow(10.0, digits - 1 - std::floor(std::log10(x)));
  return std::ceil(x * e) / e;
}

template <int D>
void check_constants(const DimBounds& b, double seconds) {
  const int i = D - 1;
  const double s = kNoiseScale[i];
  std::printf(
      "D=%d (%.2f s): sup|raw| in [%.6f, %.6f] (%ld boxes); kRawBound %.6g\n"
      "      sup|d raw| in [%.6f, %.6f] (%ld); sup|d2 raw| diag [%.6f, %.6f] (%ld) "
      "mixed [%.6f, %.6f] (%ld)\n",
      D, seconds, b.value.lb, b.value.ub, b.value.boxes, kRawBound[i], b.grad.lb, b.grad.ub,
      b.grad.boxes, b.hess_diag.lb, b.hess_diag.ub, b.hess_diag.boxes, b.hess_mixed.lb,
      b.hess_mixed.ub, b.hess_mixed.boxes);
  // Normalization: rigorous and within 1%.
  EXPECT_GE(kRawBound[i], b.value.ub);
  EXPECT_LE(kRawBound[i], 1.01 * b.value.lb);
  EXPECT_LE(s, up(1.0 / kRawBound[i]));
  // |computed snoise| <= S sup|raw| + kEvalError <= 1: rounding cannot leave [-1, 1].
  EXPECT_LE(up(up(s * b.value.ub) + kEvalError[i]), 1.0);
  // Derivative constants: rigorous and within 1%, for the normalized noise.
  EXPECT_GE(kGradBound[i], up(s * b.grad.ub));
  EXPECT_LE(kGradBound[i], 1.01 * s * b.grad.lb);
  EXPECT_GE(kHessBound[i], up(s * b.hess_ub()));
  EXPECT_LE(kHessBound[i], 1.01 * s * b.hess_lb());
  check_lower_bound_attained<D>(b.value);
}

// F_beta(f) = sum_c max_g g . V_beta,c(f) at one point (upper end of its enclosure), with the
// fade factors f of that point precomputed.
template <int D>
double separable_max(const Iv* x, const Factors<D>& f, const std::vector<Multi<D>>& grads,
                     const Multi<D>& beta) {
  double sum = 0.0;
  for (int c = 0; c < (1 << D); ++c) {
    Iv v[D];
    v_beta<D>(f, x, c, beta, v);
    double m = -INFINITY;
    for (const auto& g : grads) m = std::max(m, dot<D>(g, v).hi);
    sum = up(sum + m);
  }
  return sum;
}

template <int D>
void check_bounds_dominate_grid(const DimBounds& b, int n) {
  const auto grads = distinct_gradient_set<D>();
  int total = 1;
  for (int k = 0; k < D; ++k) total *= n + 1;
  double worst[3] = {0, 0, 0};  // largest F / ub per order
  for (int idx = 0; idx < total; ++idx) {
    Iv x[D];
    for (int k = 0, rest = idx; k < D; ++k, rest /= n + 1) {
      x[k] = pt(static_cast<double>(rest % (n + 1)) / n);
    }
    Factors<D> f;
    make_factors<D>(x, f);
    const double v = separable_max<D>(x, f, grads, Multi<D>{});
    ASSERT_LE(v, b.value.ub);
    worst[0] = std::max(worst[0], v / b.value.ub);
    for (int j = 0; j < D; ++j) {
      Multi<D> ej{};
      ej[j] = 1;
      const double g = separable_max<D>(x, f, grads, ej);
      ASSERT_LE(g, b.grad.ub) << "axis " << j;
      worst[1] = std::max(worst[1], g / b.grad.ub);
      for (int k = 0; k < D; ++k) {
        Multi<D> ejk = ej;
        ++ejk[k];
        const double h = separable_max<D>(x, f, grads, ejk);
        ASSERT_LE(h, j == k ? b.hess_diag.ub : b.hess_mixed.ub) << "axes " << j << "," << k;
        worst[2] = std::max(worst[2], h / b.hess_ub());
      }
    }
  }
  std::printf("      grid %d^%d over [0,1]^%d: max F/ub value %.4f, gradient %.4f, Hessian %.4f\n",
              n + 1, D, D, worst[0], worst[1], worst[2]);
}

template <int D>
void derive_and_check(double rel_tol) {
  const auto t0 = std::chrono::steady_clock::now();
  const DimBounds b = derive_bounds<D>(rel_tol, 2000000);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  check_constants<D>(b, sec);
  check_bounds_dominate_grid<D>(b, D == 1 ? 4000 : D == 2 ? 200 : 24);
}

// Test tolerance 1e-4 (relative gap between the B&B's bounds). The constants carry a 0.05%
// margin over the tight (1e-7) derivation, so they pass this looser re-derivation and still sit
// within 1% of values that gradient assignments attain.
TEST(NoiseBounds, ConstantsMatchBranchAndBound1D) { derive_and_check<1>(1e-4); }
TEST(NoiseBounds, ConstantsMatchBranchAndBound2D) { derive_and_check<2>(1e-4); }
TEST(NoiseBounds, ConstantsMatchBranchAndBound3D) { derive_and_check<3>(1e-4); }

// Prints the constants for noise_core.cpp from a tight derivation. Not run by default.
template <int D>
void print_constants() {
  const auto t0 = std::chrono::steady_clock::now();
  const DimBounds b = derive_bounds<D>(1e-7, 20000000);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double margin = 1.0005;
  const double raw = round_up_sig(b.value.ub * margin, 6);
  const double s = 1.0 / raw;
  std::printf("D=%d (%.1f s, tol 1e-7)\n", D, sec);
  std::printf("  sup|raw|    in [%.9f, %.9f] at f=(%.6f, %.6f, %.6f), %ld boxes\n", b.value.lb,
              b.value.ub, b.value.arg[0], b.value.arg[1], b.value.arg[2], b.value.boxes);
  std::printf("  sup|d raw|  in [%.9f, %.9f] at f=(%.6f, %.6f, %.6f), %ld boxes\n", b.grad.lb,
              b.grad.ub, b.grad.arg[0], b.grad.arg[1], b.grad.arg[2], b.grad.boxes);
  std::printf("  sup|d2 raw| diag  in [%.9f, %.9f] at f=(%.6f, %.6f, %.6f), %ld boxes\n",
              b.hess_diag.lb, b.hess_diag.ub, b.hess_diag.arg[0], b.hess_diag.arg[1],
              b.hess_diag.arg[2], b.hess_diag.boxes);
  std::printf("  sup|d2 raw| mixed in [%.9f, %.9f] at f=(%.6f, %.6f, %.6f), %ld boxes\n",
              b.hess_mixed.lb, b.hess_mixed.ub, b.hess_mixed.arg[0], b.hess_mixed.arg[1],
              b.hess_mixed.arg[2], b.hess_mixed.boxes);
  std::printf("  kRawBound %.6g   (scale %.17g)\n", raw, s);
  std::printf("  kGradBound %.6g\n", round_up_sig(s * b.grad.ub * margin, 6));
  std::printf("  kHessBound %.6g\n", round_up_sig(s * b.hess_ub() * margin, 6));
  std::printf("  a priori eval error %.4g\n", a_priori_eval_error(D));
}

TEST(NoiseBounds, DISABLED_PrintConstants) {
  print_constants<1>();
  print_constants<2>();
  print_constants<3>();
}

}  // namespace
}  // namespace relief::perlin
