// Randomized containment of texture() bounds: random images (odd sizes, one
// to four channels, values of every sign and scale), random wrap modes and
// blurs, random (s, t) ranges as affine functions of the cell's u and v; the
// bound of every range domain must hold the float and double lookups at
// adversarial points (corners, texel centres and cell edges nudged by an
// ulp, wrap seams) and at random ones. Dual derivatives are checked against
// central differences. RELIEF_LONG_TESTS=1 runs 100x more.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include "shaders/range/range.h"
#include "shaders/range/texture_eval.h"

namespace relief::texture {
namespace {

int scale() {
  const char* e = std::getenv("RELIEF_LONG_TESTS");
  return (e && std::string(e) == "1") ? 100 : 1;
}

struct Rng {
  std::mt19937_64 g;
  explicit Rng(unsigned seed) : g(seed) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }
  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(g); }
};

std::shared_ptr<const TextureMap> random_map(Rng& r) {
  Image img;
  img.width = 1 + r.pick(r.pick(4) == 0 ? 3 : 40);
  img.height = 1 + r.pick(r.pick(4) == 0 ? 3 : 40);
  img.channels = 1 + r.pick(4);
  double mag = std::pow(10.0, r.uniform(-3.0, 6.0));
  double off = r.pick(3) == 0 ? r.uniform(-mag, mag) * 10.0 : 0.0;
  img.texels.resize(std::size_t(img.width) * img.height * img.channels);
  for (float& v : img.texels) {
    // Some images are smooth ramps (small differences), some noise.
    v = static_cast<float>(off + (r.pick(2) ? r.uniform(-mag, mag) : mag * r.uniform(0.0, 1.0)));
  }
  return TextureMap::build(std::move(img), "random");
}

LookupOptions random_options(Rng& r) {
  LookupOptions o;
  const Wrap kWraps[] = {Wrap::kPeriodic, Wrap::kBlack, Wrap::kClamp};
  o.swrap = kWraps[r.pick(3)];
  o.twrap = r.pick(2) ? o.swrap : kWraps[r.pick(3)];
  if (r.pick(3) == 0) {
    o.sblur = o.tblur = std::pow(10.0, r.uniform(-3.0, 0.5));
    if (r.pick(3) == 0) o.tblur = std::pow(10.0, r.uniform(-3.0, 0.5));
  }
  o.fill = r.uniform(-2.0, 2.0);
  return o;
}

/// s = a + b u + c v over the cell [u0, u1] x [v0, v1].
struct Axis {
  double a, b, c;
  double at(double u, double v) const { return a + b * u + c * v; }
};

struct Cell {
  double u0, u1, v0, v1;
  Axis s, t;
};

Cell random_cell(Rng& r, const TextureMap& m) {
  Cell k;
  double uc = r.uniform(-1.0, 2.0), vc = r.uniform(-1.0, 2.0);
  double w = r.pick(15) == 0 ? 0.0 : std::pow(10.0, r.uniform(-6.0, 0.5));
  double h = r.pick(15) == 0 ? 0.0 : std::pow(10.0, r.uniform(-6.0, 0.5));
  k.u0 = uc - w;
  k.u1 = uc + w;
  k.v0 = vc - h;
  k.v1 = vc + h;
  auto axis = [&](int n) {
    Axis x{r.uniform(-2.0, 2.0), r.uniform(-3.0, 3.0), r.pick(2) ? 0.0 : r.uniform(-1.0, 1.0)};
    // Sometimes centre the range on a texel edge or centre, or on the seam.
    if (r.pick(3) == 0) {
      double target = (r.pick(n + 1) + (r.pick(2) ? 0.5 : 0.0)) / n;
      x.a += target - x.at(uc, vc);
    }
    if (r.pick(8) == 0) x.a += std::pow(2.0, r.pick(30));  // far from [0, 1]
    return x;
  };
  k.s = axis(m.width());
  k.t = axis(m.height());
  return k;
}

/// Points of the cell: corners, the centre, points whose s or t lands on a
/// texel centre or edge (nudged by an ulp either way), and random points.
std::vector<std::pair<double, double>> points(Rng& r, const Cell& k, const TextureMap& m) {
  std::vector<std::pair<double, double>> out;
  for (double u : {k.u0, k.u1, 0.5 * (k.u0 + k.u1)})
    for (double v : {k.v0, k.v1, 0.5 * (k.v0 + k.v1)}) out.emplace_back(u, v);
  for (int i = 0; i < 24; ++i) out.emplace_back(r.uniform(k.u0, k.u1), r.uniform(k.v0, k.v1));
  // Solve s(u, v) = target along u (b != 0) at v = a random v of the cell.
  for (int i = 0; i < 16; ++i) {
    double v = r.uniform(k.v0, k.v1);
    const Axis& ax = r.pick(2) ? k.s : k.t;
    int n = &ax == &k.s ? m.width() : m.height();
    if (ax.b == 0.0) continue;
    double s_lo = ax.at(k.u0, v), s_hi = ax.at(k.u1, v);
    if (s_lo > s_hi) std::swap(s_lo, s_hi);
    double x = std::floor(s_lo * n + r.pick(3)) + (r.pick(2) ? 0.5 : 0.0);
    double u = (x / n - ax.a - ax.c * v) / ax.b;
    for (double du : {0.0, 1.0, -1.0}) {
      double uu = du == 0.0 ? u : std::nextafter(u, du * 1e300);
      if (uu >= k.u0 && uu <= k.u1) out.emplace_back(uu, v);
    }
  }
  return out;
}

template <class T>
T make_var(double lo, double hi, int axis);
template <>
Interval make_var<Interval>(double lo, double hi, int) {
  return Interval(lo, hi);
}
template <>
ReducedAffine make_var<ReducedAffine>(double lo, double hi, int axis) {
  return ReducedAffine::variable(lo, hi, axis);
}
template <>
Affine make_var<Affine>(double lo, double hi, int axis) {
  return Affine::variable(lo, hi, axis == 0 ? kSymbolU : kSymbolV);
}

template <class T>
T affine_of(const Axis& x, const T& u, const T& v) {
  return T(x.a) + T(x.b) * u + T(x.c) * v;
}

template <class T>
void containment(unsigned seed) {
  Rng r(seed);
  const int trials = 400 * scale();
  int checked = 0;
  for (int n = 0; n < trials; ++n) {
    auto m = random_map(r);
    Slot slot;
    slot.map = m;
    slot.options = random_options(r);
    slot.channel = r.pick(m->channels() + 1);
    Cell k = random_cell(r, *m);
    if constexpr (std::is_same_v<T, Affine>) AffineSymbols::reset();
    T u = make_var<T>(k.u0, k.u1, 0), v = make_var<T>(k.v0, k.v1, 1);
    T bound = lookup<T>(slot, affine_of(k.s, u, v), affine_of(k.t, u, v));
    Interval b = range_of(bound);
    for (auto [pu, pv] : points(r, k, *m)) {
      // The point lookups see s and t as the float and double tapes compute them.
      double sd = k.s.a + k.s.b * pu + k.s.c * pv, td = k.t.a + k.t.b * pu + k.t.c * pv;
      double vd = lookup<double>(slot, sd, td);
      float vf = lookup<float>(slot, static_cast<float>(sd), static_cast<float>(td));
      ASSERT_TRUE(b.contains(vd)) << "seed " << seed << " trial " << n << " s=" << sd << " t=" << td
                                  << " value " << vd << " not in [" << b.lo << ", " << b.hi << "] "
                                  << m->width() << "x" << m->height();
      // The float lookup reads float s, t: only where the float s, t lie in
      // the bound's input range (an interval of the real s holds them when
      // rounding keeps them in, which the shader's own s, t bounds ensure).
      Interval si = range_of(affine_of(k.s, u, v)), ti = range_of(affine_of(k.t, u, v));
      if (si.contains(double(static_cast<float>(sd))) &&
          ti.contains(double(static_cast<float>(td)))) {
        ASSERT_TRUE(b.contains(double(vf)))
            << "seed " << seed << " trial " << n << " float value " << vf;
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, trials * 20);
}

TEST(TextureBounds, ContainmentInterval) { containment<Interval>(1); }
TEST(TextureBounds, ContainmentReducedAffine) { containment<ReducedAffine>(2); }
TEST(TextureBounds, ContainmentAffine) { containment<Affine>(3); }

TEST(TextureBounds, DualMatchesDifferences) {
  Rng r(4);
  const int trials = 2000 * scale();
  int checked = 0;
  for (int n = 0; n < trials; ++n) {
    auto m = random_map(r);
    Slot slot;
    slot.map = m;
    slot.options = random_options(r);
    slot.channel = r.pick(m->channels());
    Axis s{r.uniform(-1.0, 2.0), r.uniform(-2.0, 2.0), r.uniform(-2.0, 2.0)};
    Axis t{r.uniform(-1.0, 2.0), r.uniform(-2.0, 2.0), r.uniform(-2.0, 2.0)};
    double u0 = r.uniform(0.0, 1.0), v0 = r.uniform(0.0, 1.0);
    Dual du = Dual::variable(u0, 0), dv = Dual::variable(v0, 1);
    Dual val = lookup<Dual>(slot, affine_of(s, du, dv), affine_of(t, du, dv));
    // Away from cell edges (where the bilinear interpolant has a kink) the
    // differences converge to the derivative.
    const double h = 1e-7;
    auto f = [&](double uu, double vv) { return lookup<double>(slot, s.at(uu, vv), t.at(uu, vv)); };
    // Kinks: s w - 0.5 integer on the levels the lookup reads; skip any
    // point within a few h of one on level 0 and level 1 (blur reads both).
    auto near_edge = [&](const Axis& ax, int size) {
      for (int level = 0; level < 12; ++level) {
        int nl = size;
        for (int i = 0; i < level; ++i) nl = (nl + 1) / 2;
        double x = ax.at(u0, v0) * nl - 0.5;
        double d = std::fabs(x - std::round(x));
        double speed = (std::fabs(ax.b) + std::fabs(ax.c)) * nl;
        if (d < speed * h * 10.0 + 1e-9) return true;
      }
      return false;
    };
    if (near_edge(s, m->width()) || near_edge(t, m->height())) continue;
    double fu = (f(u0 + h, v0) - f(u0 - h, v0)) / (2 * h);
    double fv = (f(u0, v0 + h) - f(u0, v0 - h)) / (2 * h);
    double scale_v =
        std::max(1.0, std::fabs(val.v)) * 1e-3 + (std::fabs(val.du) + std::fabs(val.dv)) * 1e-4;
    ASSERT_EQ(val.v, f(u0, v0));
    ASSERT_NEAR(val.du, fu, scale_v) << "trial " << n;
    ASSERT_NEAR(val.dv, fv, scale_v) << "trial " << n;
    ++checked;
  }
  EXPECT_GT(checked, trials / 4);
}

TEST(TextureBounds, BilinearValuesAndWraps) {
  Image img{2, 1, 1, {0.0f, 1.0f}};
  auto m = TextureMap::build(img, "ramp");
  LookupOptions o;
  // Texel centres at s = 0.25 and 0.75.
  EXPECT_DOUBLE_EQ(m->sample(0, 0.25, 0.5, o), 0.0);
  EXPECT_DOUBLE_EQ(m->sample(0, 0.75, 0.5, o), 1.0);
  EXPECT_DOUBLE_EQ(m->sample(0, 0.5, 0.5, o), 0.5);
  // Periodic: halfway across the seam; clamp: the edge texel; black: half of it.
  EXPECT_DOUBLE_EQ(m->sample(0, 1.0, 0.5, o), 0.5);
  EXPECT_DOUBLE_EQ(m->sample(0, 3.0, 0.5, o), 0.5);
  o.swrap = Wrap::kClamp;
  EXPECT_DOUBLE_EQ(m->sample(0, 1.0, 0.5, o), 1.0);
  o.swrap = Wrap::kBlack;
  EXPECT_DOUBLE_EQ(m->sample(0, 1.0, 0.5, o), 0.5);
  EXPECT_DOUBLE_EQ(m->sample(0, 1.25, 0.5, o), 0.0);
  // A channel past the last one is the fill; a one-channel map serves all.
  Image rgb{1, 1, 3, {0.1f, 0.2f, 0.3f}};
  auto c = TextureMap::build(rgb, "rgb");
  o.fill = 7.0;
  EXPECT_DOUBLE_EQ(c->sample(3, 0.5, 0.5, o), 7.0);
  EXPECT_DOUBLE_EQ(m->sample(2, 0.75, 0.5, LookupOptions{}), 1.0);
  // The bounds of a range inside texel centres are the two texels'.
  Interval b = m->bounds(0, Interval(0.3, 0.4), Interval(0.5), LookupOptions{});
  EXPECT_LE(b.lo, 0.0);
  EXPECT_GE(b.hi, 1.0);
}

TEST(TextureBounds, BoundsShrinkWithTheRange) {
  // A 64-texel ramp: the bound of a small range holds few texels.
  Image img{64, 1, 1, {}};
  for (int i = 0; i < 64; ++i) img.texels.push_back(float(i));
  auto m = TextureMap::build(img, "ramp");
  Interval b = m->bounds(0, Interval(0.5, 0.51), Interval(0.5), LookupOptions{});
  EXPECT_GE(b.lo, 25.0);
  EXPECT_LE(b.hi, 38.0);
  Interval all = m->bounds(0, Interval(-10, 10), Interval(0.5), LookupOptions{});
  EXPECT_LE(all.lo, 0.0);
  EXPECT_GE(all.hi, 63.0);
}

TEST(TextureBounds, AffineFormsCarryTheSlope) {
  // A ramp of slope 64 per unit s: over a small cell the affine forms know
  // the lookup is 64 s + const, so lookup - 64 s is nearly a point, where
  // centre + error would leave the whole range.
  Image img{64, 4, 1, {}};
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 64; ++i) img.texels.push_back(float(i));
  Slot slot;
  slot.map = TextureMap::build(img, "ramp");
  for (int k = 0; k < 2; ++k) {
    const double s0 = 0.3, s1 = 0.34;
    double width = 0;
    if (k == 0) {
      ReducedAffine u = ReducedAffine::variable(s0, s1, 0);
      ReducedAffine v = ReducedAffine::variable(0.5, 0.5, 1);
      Interval d = range_of(lookup<ReducedAffine>(slot, u, v) - ReducedAffine(64.0) * u);
      width = d.hi - d.lo;
    } else {
      AffineSymbols::reset();
      Affine u = Affine::variable(s0, s1, kSymbolU), v = Affine::variable(0.5, 0.5, kSymbolV);
      Interval d = range_of(lookup<Affine>(slot, u, v) - Affine(64.0) * u);
      width = d.hi - d.lo;
    }
    EXPECT_LT(width, 1e-6) << (k ? "affine" : "reduced affine");
  }
  // Past the image's edge (wrap applies) the form falls back to the range.
  ReducedAffine u = ReducedAffine::variable(0.99, 1.01, 0), v(0.5);
  Interval edge = range_of(lookup<ReducedAffine>(slot, u, v));
  EXPECT_LE(edge.lo, 0.0);
  EXPECT_GE(edge.hi, 63.0);
}

TEST(TextureBounds, RefusesNonFiniteTexels) {
  Image img{2, 2, 1, {0.0f, 1.0f, std::nanf(""), 2.0f}};
  EXPECT_THROW(TextureMap::build(img, "bad"), std::invalid_argument);
  Image wrong{2, 2, 1, {0.0f}};
  EXPECT_THROW(TextureMap::build(wrong, "short"), std::invalid_argument);
}

TEST(TextureBounds, UnboundedAndNaNInputsGiveTheGlobalRange) {
  Image img{4, 4, 1, {}};
  for (int i = 0; i < 16; ++i) img.texels.push_back(float(i + 10));
  auto m = TextureMap::build(img, "g");
  Interval b = m->bounds(0, Interval::entire(), Interval(0.5), LookupOptions{});
  EXPECT_LE(b.lo, 0.0);  // a non-finite s reads 0
  EXPECT_GE(b.hi, 25.0);
  EXPECT_EQ(m->sample(0, std::nan(""), 0.5, LookupOptions{}), 0.0);
  Interval n = m->bounds(0, Interval(0.1, 0.2, kMaybeNaN), Interval(0.5), LookupOptions{});
  EXPECT_TRUE(n.maybe_nan());
  EXPECT_LE(n.lo, 0.0);
}

TEST(TextureBounds, NullSlotReadsZero) {
  Slot none;
  EXPECT_EQ(lookup<double>(none, 0.3, 0.4), 0.0);
  Interval b = lookup<Interval>(none, Interval(0, 1), Interval(0, 1));
  EXPECT_EQ(b.lo, 0.0);
  EXPECT_EQ(b.hi, 0.0);
}

}  // namespace
}  // namespace relief::texture
