// Double-precision improved Perlin noise (Perlin 2002) with analytic gradients, its periodic
// variant and cellnoise. Everything here is a pure function over constant tables: no heap,
// no mutable state, safe from any thread. The constants at the top come from the branch-and-
// bound in noise_core_test.cpp (test NoiseBounds.*); docs/noise.md derives them.
#include "shaders/range/noise_core.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>

namespace relief::perlin {

namespace {

// --- Constants (literal; re-derived and checked by noise_core_test.cpp) ----------------------
// Rigorous upper bounds of sup |raw_d| over positions and all gradient assignments, with a
// 0.05% margin over the B&B bound, rounded up to 6 digits (docs/noise.md, "Constants").
constexpr double kRaw[3] = {2.00101, 1.51193, 1.03688};
constexpr double kScale[3] = {1.0 / kRaw[0], 1.0 / kRaw[1], 1.0 / kRaw[2]};

}  // namespace

const double kRawBound[3] = {kRaw[0], kRaw[1], kRaw[2]};
const double kNoiseScale[3] = {kScale[0], kScale[1], kScale[2]};
const double kGradBound[3] = {2.69429, 3.06054, 3.61843};
const double kHessBound[3] = {15.0, 11.641, 11.6132};
const double kEvalError[3] = {2e-13, 1e-12, 1.5e-12};

namespace {

// --- Permutation ------------------------------------------------------------------------------
// A Fisher-Yates shuffle of 0..255 driven by splitmix64 from a fixed seed, built at compile
// time. Any permutation works for the bounds (they hold for every gradient assignment).
constexpr std::uint64_t splitmix64_next(std::uint64_t& state) {
  state += 0x9E3779B97F4A7C15ull;
  std::uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

constexpr std::array<std::uint8_t, 256> make_permutation() {
  std::array<std::uint8_t, 256> p{};
  for (int i = 0; i < 256; ++i) p[i] = static_cast<std::uint8_t>(i);
  std::uint64_t state = 0x72656C6965662D6Eull;  // "relief-n"
  for (int i = 255; i > 0; --i) {
    const int j = static_cast<int>(splitmix64_next(state) % static_cast<std::uint64_t>(i + 1));
    const std::uint8_t t = p[i];
    p[i] = p[j];
    p[j] = t;
  }
  return p;
}

constexpr std::array<std::uint8_t, 256> kPerm = make_permutation();

constexpr int hash1(int ix) { return kPerm[ix]; }
constexpr int hash2(int ix, int iy) { return kPerm[(kPerm[ix] + iy) & 255]; }
constexpr int hash3(int ix, int iy, int iz) {
  return kPerm[(kPerm[(kPerm[ix] + iy) & 255] + iz) & 255];
}

// --- Lattice coordinates ----------------------------------------------------------------------
// One axis of a lookup: the fractional position and the wrapped lattice indices of the cell's
// two corners, each in [0,256).
struct Axis {
  double f;
  int i0, i1;
};

constexpr std::int64_t kMaxPeriod = std::int64_t{1} << 60;

// Rounds a requested period to the integer the lookup uses. Periods at or above 2^60 are
// multiples of 256 (their ulp is >= 256), as is 2^60, and a period that is a multiple of 256
// gives the same wrapped indices as no period at all, so clamping them changes nothing.
std::int64_t effective_period(double p) {
  if (!std::isfinite(p)) return 1;
  const double r = std::round(p);
  if (!(r >= 1.0)) return 1;
  if (r >= static_cast<double>(kMaxPeriod)) return kMaxPeriod;
  return static_cast<std::int64_t>(r);
}

// x must be finite. floor(x) is converted to int64 only below 2^60 in magnitude; beyond, fmod
// reduces it exactly (IEEE fmod is exact), so every finite x has a defined, exact cell index.
// The fraction x - floor(x) is exact (Sterbenz) except for -1 < x < 0, where 1 + x is rounded
// once (error <= 2^-54) and may round up to 1.0; the noise is continuous there, so f = 1 in
// cell -1 is the same point as f = 0 in cell 0.
Axis make_axis(double x, std::int64_t period) {
  const double fl = std::floor(x);
  std::int64_t r;
  if (std::fabs(fl) < 0x1p60) {
    r = static_cast<std::int64_t>(fl) % period;
  } else {
    r = static_cast<std::int64_t>(std::fmod(fl, static_cast<double>(period)));
  }
  if (r < 0) r += period;
  const std::int64_t r1 = (r + 1 == period) ? 0 : r + 1;
  return Axis{x - fl, static_cast<int>(r & 255), static_cast<int>(r1 & 255)};
}

// Quintic fade 6t^5 - 15t^4 + 10t^3 and its derivative 30 t^2 (1-t)^2.
inline double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
inline double dfade(double t) { return 30.0 * t * t * (t * (t - 2.0) + 1.0); }

// A value and its gradient, carried through the lerps of the corner contributions.
template <int D>
struct VG {
  double v;
  double g[D];
};

// Linear interpolation along axis k with weight t = fade(f_k) and dt = fade'(f_k):
//   r = a + t (b - a),   dr/dx_k += dt (b - a).
// The value never reads the gradient, so value-only evaluation is bit-identical.
template <int D, bool kGrad>
inline VG<D> lerp(int k, double t, double dt, const VG<D>& a, const VG<D>& b) {
  VG<D> r{};
  const double dv = b.v - a.v;
  r.v = a.v + t * dv;
  if constexpr (kGrad) {
    for (int j = 0; j < D; ++j) r.g[j] = a.g[j] + t * (b.g[j] - a.g[j]);
    r.g[k] = r.g[k] + dt * dv;
  }
  return r;
}

template <bool kGrad>
double eval1(const Axis& a, double* grad) {
  const double f0 = a.f, f1 = a.f - 1.0;
  const double g0 = detail::kGrad1[hash1(a.i0) & 7];
  const double g1 = detail::kGrad1[hash1(a.i1) & 7];
  const VG<1> c0{g0 * f0, {g0}};
  const VG<1> c1{g1 * f1, {g1}};
  const VG<1> r = lerp<1, kGrad>(0, fade(a.f), kGrad ? dfade(a.f) : 0.0, c0, c1);
  if constexpr (kGrad) grad[0] = r.g[0] * kScale[0];
  return r.v * kScale[0];
}

template <bool kGrad>
double eval2(const Axis& ax, const Axis& ay, double* grad) {
  const double fx[2] = {ax.f, ax.f - 1.0};
  const double fy[2] = {ay.f, ay.f - 1.0};
  const int ix[2] = {ax.i0, ax.i1};
  const int iy[2] = {ay.i0, ay.i1};
  VG<2> c[2][2];  // [y][x]
  for (int b = 0; b < 2; ++b) {
    for (int a = 0; a < 2; ++a) {
      const int* g = detail::kGrad2[hash2(ix[a], iy[b]) & 7];
      const double gx = g[0], gy = g[1];
      c[b][a] = VG<2>{gx * fx[a] + gy * fy[b], {gx, gy}};
    }
  }
  const double tx = fade(ax.f), dtx = kGrad ? dfade(ax.f) : 0.0;
  const double ty = fade(ay.f), dty = kGrad ? dfade(ay.f) : 0.0;
  const VG<2> y0 = lerp<2, kGrad>(0, tx, dtx, c[0][0], c[0][1]);
  const VG<2> y1 = lerp<2, kGrad>(0, tx, dtx, c[1][0], c[1][1]);
  const VG<2> r = lerp<2, kGrad>(1, ty, dty, y0, y1);
  if constexpr (kGrad) {
    grad[0] = r.g[0] * kScale[1];
    grad[1] = r.g[1] * kScale[1];
  }
  return r.v * kScale[1];
}

template <bool kGrad>
double eval3(const Axis& ax, const Axis& ay, const Axis& az, double* grad) {
  const double fx[2] = {ax.f, ax.f - 1.0};
  const double fy[2] = {ay.f, ay.f - 1.0};
  const double fz[2] = {az.f, az.f - 1.0};
  const int ix[2] = {ax.i0, ax.i1};
  const int iy[2] = {ay.i0, ay.i1};
  const int iz[2] = {az.i0, az.i1};
  VG<3> c[2][2][2];  // [z][y][x]
  for (int cz = 0; cz < 2; ++cz) {
    for (int b = 0; b < 2; ++b) {
      for (int a = 0; a < 2; ++a) {
        const int* g = detail::kGrad3[hash3(ix[a], iy[b], iz[cz]) & 15];
        const double gx = g[0], gy = g[1], gz = g[2];
        c[cz][b][a] = VG<3>{gx * fx[a] + gy * fy[b] + gz * fz[cz], {gx, gy, gz}};
      }
    }
  }
  const double tx = fade(ax.f), dtx = kGrad ? dfade(ax.f) : 0.0;
  const double ty = fade(ay.f), dty = kGrad ? dfade(ay.f) : 0.0;
  const double tz = fade(az.f), dtz = kGrad ? dfade(az.f) : 0.0;
  VG<3> zs[2];
  for (int cz = 0; cz < 2; ++cz) {
    const VG<3> y0 = lerp<3, kGrad>(0, tx, dtx, c[cz][0][0], c[cz][0][1]);
    const VG<3> y1 = lerp<3, kGrad>(0, tx, dtx, c[cz][1][0], c[cz][1][1]);
    zs[cz] = lerp<3, kGrad>(1, ty, dty, y0, y1);
  }
  const VG<3> r = lerp<3, kGrad>(2, tz, dtz, zs[0], zs[1]);
  if constexpr (kGrad) {
    for (int j = 0; j < 3; ++j) grad[j] = r.g[j] * kScale[2];
  }
  return r.v * kScale[2];
}

// Non-finite coordinates give 0 and a zero gradient.
inline double undefined_result(int d, double* grad) {
  if (grad != nullptr) {
    for (int j = 0; j < d; ++j) grad[j] = 0.0;
  }
  return 0.0;
}

double noise1(double x, std::int64_t px, double* grad) {
  if (!std::isfinite(x)) return undefined_result(1, grad);
  const Axis a = make_axis(x, px);
  return grad != nullptr ? eval1<true>(a, grad) : eval1<false>(a, nullptr);
}

double noise2(double x, double y, std::int64_t px, std::int64_t py, double* grad) {
  if (!std::isfinite(x) || !std::isfinite(y)) return undefined_result(2, grad);
  const Axis ax = make_axis(x, px), ay = make_axis(y, py);
  return grad != nullptr ? eval2<true>(ax, ay, grad) : eval2<false>(ax, ay, nullptr);
}

double noise3(double x, double y, double z, std::int64_t px, std::int64_t py, std::int64_t pz,
              double* grad) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
    return undefined_result(3, grad);
  }
  const Axis ax = make_axis(x, px), ay = make_axis(y, py), az = make_axis(z, pz);
  return grad != nullptr ? eval3<true>(ax, ay, az, grad) : eval3<false>(ax, ay, az, nullptr);
}

// The non-periodic noise is the periodic one with period 256: the lattice wraps at 256 anyway.
constexpr std::int64_t kNoPeriod = 256;

// --- cellnoise --------------------------------------------------------------------------------
// The full floor(x) (not wrapped), as a 64-bit key. Non-finite coordinates act as 0; beyond
// 2^62 the bit pattern of the (integral) double stands in for the integer.
std::uint64_t cell_key(double x) {
  if (!std::isfinite(x)) return 0;
  const double fl = std::floor(x);
  if (std::fabs(fl) < 0x1p62) return static_cast<std::uint64_t>(static_cast<std::int64_t>(fl));
  return std::bit_cast<std::uint64_t>(fl);
}

// splitmix64's finalizer: a bijective 64-bit mixer.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The top 53 bits as a double in [0,1).
constexpr double unit_interval(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1p-53; }

}  // namespace

double snoise1(double x, double* grad) { return noise1(x, kNoPeriod, grad); }
double snoise2(double x, double y, double* grad) {
  return noise2(x, y, kNoPeriod, kNoPeriod, grad);
}
double snoise3(double x, double y, double z, double* grad) {
  return noise3(x, y, z, kNoPeriod, kNoPeriod, kNoPeriod, grad);
}

double psnoise1(double x, double px, double* grad) { return noise1(x, effective_period(px), grad); }
double psnoise2(double x, double y, double px, double py, double* grad) {
  return noise2(x, y, effective_period(px), effective_period(py), grad);
}
double psnoise3(double x, double y, double z, double px, double py, double pz, double* grad) {
  return noise3(x, y, z, effective_period(px), effective_period(py), effective_period(pz), grad);
}

double cellnoise1(double x) {
  return unit_interval(mix64(0xC3A5C85C97CB3127ull ^ mix64(cell_key(x))));
}
double cellnoise2(double x, double y) {
  std::uint64_t h = mix64(0xB492B66FBE98F273ull ^ cell_key(x));
  h = mix64(h ^ cell_key(y));
  return unit_interval(mix64(h));
}
double cellnoise3(double x, double y, double z) {
  std::uint64_t h = mix64(0x9AE16A3B2F90404Full ^ cell_key(x));
  h = mix64(h ^ cell_key(y));
  h = mix64(h ^ cell_key(z));
  return unit_interval(mix64(h));
}

namespace detail {
int grad_index1(int ix) { return hash1(ix & 255) & 7; }
int grad_index2(int ix, int iy) { return hash2(ix & 255, iy & 255) & 7; }
int grad_index3(int ix, int iy, int iz) { return hash3(ix & 255, iy & 255, iz & 255) & 15; }
}  // namespace detail

}  // namespace relief::perlin
