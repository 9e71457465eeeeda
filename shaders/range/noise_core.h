// The double-precision Perlin noise kernel under every value domain's noise built-in, and the
// rigorous constants that bound it. The range-domain noise (noise.h) encloses these functions
// with kGradBound, kHessBound and kEvalError; docs/noise.md derives them.
//
// Special inputs (never UB, never a trap):
//   - snoise*/psnoise*: any NaN or infinite coordinate gives 0 and a zero gradient.
//   - Finite coordinates of any size are fine: beyond 2^52 every double is an integer, so the
//     fractional part is 0 and the lattice index is reduced modulo 256 (or the period) exactly.
//     The value bound |value| <= 1 holds for every input; kEvalError is stated for
//     |coordinates| <= kMaxExactCoord (it in fact holds for every finite input).
//   - cellnoise*: a NaN or infinite coordinate is treated as 0 on that axis.
#pragma once

namespace relief::perlin {

/// Signed improved-Perlin gradient noise, normalized so that |value| <= 1 rigorously.
/// If grad != nullptr, writes the exact analytic gradient of the returned function.
double snoise1(double x, double* grad);                      // grad[0]
double snoise2(double x, double y, double* grad);            // grad[0..1]
double snoise3(double x, double y, double z, double* grad);  // grad[0..2]

/// Periodic versions (RenderMan pnoise): period per axis, rounded to an integer >= 1
/// (non-finite or < 1 periods -> 1; periods above 2^60 act as 2^60, which changes nothing for
/// representable lattice indices). Same normalization and the same bounds as above.
/// A period that is a multiple of 256 gives exactly the non-periodic noise.
double psnoise1(double x, double px, double* grad);
double psnoise2(double x, double y, double px, double py, double* grad);
double psnoise3(double x, double y, double z, double px, double py, double pz, double* grad);

/// RenderMan cellnoise: a value in [0,1), constant on each unit lattice cell
/// [i,i+1)x[j,j+1)..., from a 64-bit hash of floor(x) (not periodic).
double cellnoise1(double x);
double cellnoise2(double x, double y);
double cellnoise3(double x, double y, double z);

/// Rigorous constants for the normalized signed noise of dimension d = 1,2,3 (index d-1),
/// valid for every position and for every assignment of lattice gradients (so they also
/// hold for the periodic variants). The noise is C2 everywhere (quintic fade), so kHessBound
/// bounds the second derivative along any segment, also one that crosses lattice faces.
extern const double kGradBound[3];  ///< >= sup |d n / d x_j| over all j
extern const double kHessBound[3];  ///< >= sup |d^2 n / d x_j d x_k| over all j,k
extern const double kEvalError[3];  ///< >= |computed - exact| for value AND each gradient
                                    ///<    component, for |coordinates| <= kMaxExactCoord
inline constexpr double kMaxExactCoord = 0x1p40;

/// The normalization: snoise_d = raw_d * kNoiseScale[d-1], where raw_d is the unnormalized
/// sum over cell corners and kRawBound[d-1] >= sup |raw_d| (with margin); kNoiseScale is
/// 1/kRawBound rounded to nearest. Exposed for the bound re-derivation test and docs.
extern const double kRawBound[3];
extern const double kNoiseScale[3];

namespace detail {
// Gradient sets (docs/noise.md, "Gradient sets"). Each set is closed under negation of any
// axis and under permutation of the axes; the bound derivation relies on that.
inline constexpr int kGrad1[8] = {1, 2, 3, 4, -1, -2, -3, -4};
inline constexpr int kGrad2[8][2] = {{1, 2},  {2, 1},  {-1, 2},  {-2, 1},
                                     {1, -2}, {2, -1}, {-1, -2}, {-2, -1}};
// Perlin 2002: the 12 cube-edge directions, then 4 of them again to fill 16 slots.
inline constexpr int kGrad3[16][3] = {
    {1, 1, 0}, {-1, 1, 0}, {1, -1, 0}, {-1, -1, 0}, {1, 0, 1}, {-1, 0, 1}, {1, 0, -1}, {-1, 0, -1},
    {0, 1, 1}, {0, -1, 1}, {0, 1, -1}, {0, -1, -1}, {1, 1, 0}, {-1, 1, 0}, {0, -1, 1}, {0, -1, -1}};

/// Index into kGradN of the gradient at a wrapped lattice point (each index in [0,256)).
/// Exposed so that tests can rebuild the noise independently in higher precision.
int grad_index1(int ix);
int grad_index2(int ix, int iy);
int grad_index3(int ix, int iy, int iz);
}  // namespace detail

}  // namespace relief::perlin
