// noise, snoise, pnoise and cellnoise in every domain, over the double
// precision noise core (noise_core.h, whose bounds docs/noise.md derives).
//
// Range domains bound signed noise n over the box X = prod [c_j - r_j, c_j + r_j]:
//  - small boxes: the Taylor form, affine in the inputs so correlations survive,
//      n(x) in n(c) + sum_j g_j (x_j - c_j) + [-R, R],
//      R = 1/2 H (sum_j r_j)^2 + E (1 + sum_j r_j),
//    with H >= every second partial (valid across lattice faces: the quintic
//    fade makes n C2) and E the floating-point error of n(c) and g(c);
//  - a few lattice cells: the hull of an interval per cell (cell_bound);
//  - otherwise the global range [-1, 1], which the normalization makes
//    rigorous.
// RenderMan noise is (1 + n) / 2, in [0, 1].
#pragma once

#include <cmath>

#include "shaders/range/domain.h"
#include "shaders/range/noise_core.h"

namespace relief {

namespace noise_detail {

/// c0 + sum_j g_j x_j +- err in one pass: one rounding account, one fresh
/// error term, instead of 2D+1 operations each with its own.
template <class T, int D>
T linear_combination(double c0, const double* g, const T* x, double err) {
  if constexpr (std::is_same_v<T, Interval>) {
    Interval r(c0);
    for (int j = 0; j < D; ++j) r = r + x[j] * g[j];
    return r + Interval(-err, err);
  } else if constexpr (std::is_same_v<T, ReducedAffine>) {
    ReducedAffine z(c0);
    double rnd = 0.0, e = err;
    for (int j = 0; j < D; ++j) {
      if (!x[j].bounded()) return ReducedAffine::unbounded(z.flags);
      double p0 = x[j].x0 * g[j], pu = x[j].xu * g[j], pv = x[j].xv * g[j];
      z.x0 += p0;
      z.xu += pu;
      z.xv += pv;
      rnd += std::fabs(p0) + std::fabs(pu) + std::fabs(pv) + std::fabs(z.x0) + std::fabs(z.xu) +
             std::fabs(z.xv);
      e += x[j].err * std::fabs(g[j]) * (1.0 + fp::kStep);
      z.flags |= x[j].flags;
    }
    z.err = fp::sum_up(e + rnd * fp::kStep + 4 * D * fp::kTiny);
    return z.normalize();
  } else {
    T z = T(c0);
    for (int j = 0; j < D; ++j) z = z + x[j] * g[j];
    return z + T::from_interval(Interval(-err, err));
  }
}

/// Signed noise and its gradient at a point; period == nullptr: not periodic.
template <int D>
double at(const double* p, double* g, const double* period) {
  if constexpr (D == 1) {
    return period ? perlin::psnoise1(p[0], period[0], g) : perlin::snoise1(p[0], g);
  } else if constexpr (D == 2) {
    return period ? perlin::psnoise2(p[0], p[1], period[0], period[1], g)
                  : perlin::snoise2(p[0], p[1], g);
  } else {
    return period ? perlin::psnoise3(p[0], p[1], p[2], period[0], period[1], period[2], g)
                  : perlin::snoise3(p[0], p[1], p[2], g);
  }
}

template <int D>
double cell_at(const double* p) {
  if constexpr (D == 1) {
    return perlin::cellnoise1(p[0]);
  } else if constexpr (D == 2) {
    return perlin::cellnoise2(p[0], p[1]);
  } else {
    return perlin::cellnoise3(p[0], p[1], p[2]);
  }
}

/// Upper bound of signed noise over one box, from the Taylor form's interval.
/// Returns [-1, 1] when nothing tighter is known.
template <int D>
Interval taylor_interval(const Interval* box, const double* period) {
  double c[D], r[D], g[D];
  double sr = 0.0;
  for (int j = 0; j < D; ++j) {
    if (!center_radius(box[j], c[j], r[j]) || std::fabs(box[j].lo) > perlin::kMaxExactCoord ||
        std::fabs(box[j].hi) > perlin::kMaxExactCoord) {
      return Interval(-1.0, 1.0);
    }
    sr += r[j];
  }
  sr = fp::sum_up(sr);
  double n = at<D>(c, g, period);
  double lin = 0.0;
  for (int j = 0; j < D; ++j) lin += std::fabs(g[j]) * r[j];
  double h = perlin::kHessBound[D - 1], e = perlin::kEvalError[D - 1];
  double rem = fp::sum_up(lin + 0.5 * h * sr * sr + e * (1.0 + sr));
  return Interval(std::max(-1.0, fp::add_down(n - rem)), std::min(1.0, fp::add_up(n + rem)));
}

/// The hull over the lattice cells the box meets, each cell piece bounded by
/// its own Taylor interval; used when the box meets at most kMaxCells cells.
inline constexpr int kMaxCells = 8;

template <int D>
Interval cell_hull(const Interval* box, const double* period, bool& ok) {
  ok = false;
  long lo[D], cnt[D];
  long total = 1;
  for (int j = 0; j < D; ++j) {
    if (!box[j].bounded() || std::fabs(box[j].lo) > perlin::kMaxExactCoord ||
        std::fabs(box[j].hi) > perlin::kMaxExactCoord) {
      return Interval(-1.0, 1.0);
    }
    lo[j] = static_cast<long>(std::floor(box[j].lo));
    cnt[j] = static_cast<long>(std::floor(box[j].hi)) - lo[j] + 1;
    total *= cnt[j];
    if (total > kMaxCells) return Interval(-1.0, 1.0);
  }
  // Within one cell the piece is the whole box: the Taylor form has it.
  if (total == 1) return Interval(-1.0, 1.0);
  ok = true;
  Interval acc(fp::kInf, -fp::kInf);
  for (long k = 0; k < total; ++k) {
    Interval piece[D];
    long rest = k;
    for (int j = 0; j < D; ++j) {
      long i = lo[j] + rest % cnt[j];
      rest /= cnt[j];
      piece[j] = Interval(std::max(box[j].lo, double(i)), std::min(box[j].hi, double(i + 1)));
    }
    Interval b = taylor_interval<D>(piece, period);
    acc.lo = std::min(acc.lo, b.lo);
    acc.hi = std::max(acc.hi, b.hi);
  }
  return acc;
}

template <class T, int D>
T snoise_range(const T* x, const double* period) {
  Interval box[D];
  RangeFlags f = kNoFlags;
  for (int j = 0; j < D; ++j) {
    box[j] = range_of(x[j]);
    f |= box[j].flags;
    box[j].flags = kNoFlags;
  }
  double c[D], r[D], g[D];
  bool small = true;
  double sr = 0.0;
  for (int j = 0; j < D; ++j) {
    if (!center_radius(box[j], c[j], r[j]) || std::fabs(box[j].lo) > perlin::kMaxExactCoord ||
        std::fabs(box[j].hi) > perlin::kMaxExactCoord) {
      small = false;
      break;
    }
    sr += r[j];
  }
  Interval best(-1.0, 1.0);
  bool have_taylor = false;
  T taylor{};
  if (small) {
    sr = fp::sum_up(sr);
    double n = at<D>(c, g, period);
    double h = perlin::kHessBound[D - 1], e = perlin::kEvalError[D - 1];
    double rem = fp::sum_up(0.5 * h * sr * sr + e * (1.0 + sr));
    if (rem < 1.0) {
      // (n(c) - sum g_j c_j) + sum g_j x_j +- rem, in one pass of the
      // domain's own arithmetic.
      double c0 = n;
      double c0err = 0.0;
      for (int j = 0; j < D; ++j) {
        double p = g[j] * c[j];
        double s = c0 - p;
        c0err += (std::fabs(p) + std::fabs(s)) * fp::kStep + fp::kTiny;
        c0 = s;
      }
      taylor = linear_combination<T, D>(c0, g, x, fp::sum_up(rem + c0err));
      have_taylor = true;
      Interval rt = range_of(taylor);
      if (rt.lo > best.lo || rt.hi < best.hi) {
        best = Interval(std::max(best.lo, rt.lo), std::min(best.hi, rt.hi));
      }
    }
  }
  bool cells_ok = false;
  Interval hull_iv = cell_hull<D>(box, period, cells_ok);
  if (cells_ok) best = Interval(std::max(best.lo, hull_iv.lo), std::min(best.hi, hull_iv.hi));
  if (have_taylor) {
    // Keep the correlated form unless it is much wider than the best interval.
    Interval rt = range_of(taylor);
    if (rt.width() <= 1.25 * best.width()) {
      add_flags(taylor, f);
      return taylor;
    }
  }
  T z = T::from_interval(best);
  add_flags(z, f);
  return z;
}

template <class T, int D>
T cellnoise_range(const T* x) {
  Interval box[D];
  RangeFlags f = kNoFlags;
  long lo[D], cnt[D];
  long total = 1;
  bool few = true;
  for (int j = 0; j < D; ++j) {
    box[j] = range_of(x[j]);
    f |= box[j].flags;
    if (!box[j].bounded() || std::fabs(box[j].lo) > 0x1p52 || std::fabs(box[j].hi) > 0x1p52) {
      few = false;
      continue;
    }
    lo[j] = static_cast<long>(std::floor(box[j].lo));
    cnt[j] = static_cast<long>(std::floor(box[j].hi)) - lo[j] + 1;
    if (few && total <= 64) total *= cnt[j];
  }
  if (!few || total > 64) return T::from_interval(Interval(0.0, 1.0, f | kDiscontinuous));
  double mn = fp::kInf, mx = -fp::kInf;
  for (long k = 0; k < total; ++k) {
    double p[D];
    long rest = k;
    for (int j = 0; j < D; ++j) {
      p[j] = double(lo[j] + rest % cnt[j]) + 0.5;
      rest /= cnt[j];
    }
    double v = cell_at<D>(p);
    mn = std::min(mn, v);
    mx = std::max(mx, v);
  }
  if (total > 1) f |= kDiscontinuous;
  T z = mn == mx ? T(mn) : T::from_interval(Interval(mn, mx));
  add_flags(z, f);
  return z;
}

/// Point domains: double/float directly, Dual by the chain rule.
template <class T>
struct PointNoise {
  template <int D>
  static T snoise(const T* x, const double* period) {
    double p[D];
    for (int j = 0; j < D; ++j) p[j] = static_cast<double>(x[j]);
    return static_cast<T>(at<D>(p, nullptr, period));  // no gradient needed
  }
  template <int D>
  static T cellnoise(const T* x) {
    double p[D];
    for (int j = 0; j < D; ++j) p[j] = static_cast<double>(x[j]);
    return static_cast<T>(cell_at<D>(p));
  }
};
template <class S>
struct PointNoise<DualT<S>> {
  template <int D>
  static DualT<S> snoise(const DualT<S>* x, const double* period) {
    double p[D], g[D];
    for (int j = 0; j < D; ++j) p[j] = static_cast<double>(x[j].v);
    DualT<S> r(static_cast<S>(at<D>(p, g, period)));
    for (int j = 0; j < D; ++j) {
      r.du += static_cast<S>(g[j]) * x[j].du;
      r.dv += static_cast<S>(g[j]) * x[j].dv;
    }
    return r;
  }
  template <int D>
  static DualT<S> cellnoise(const DualT<S>* x) {
    double p[D];
    for (int j = 0; j < D; ++j) p[j] = static_cast<double>(x[j].v);
    return DualT<S>(static_cast<S>(cell_at<D>(p)));
  }
};

template <class T, int D>
T snoise_any(const T* x, const double* period) {
  if constexpr (is_range_domain_v<T>) {
    return snoise_range<T, D>(x, period);
  } else {
    return PointNoise<T>::template snoise<D>(x, period);
  }
}
template <class T, int D>
T cellnoise_any(const T* x) {
  if constexpr (is_range_domain_v<T>) {
    return cellnoise_range<T, D>(x);
  } else {
    return PointNoise<T>::template cellnoise<D>(x);
  }
}

}  // namespace noise_detail

/// Signed Perlin noise in [-1, 1].
template <class T>
T snoise(const T& x) {
  const T p[1] = {x};
  return noise_detail::snoise_any<T, 1>(p, nullptr);
}
template <class T>
T snoise(const T& x, const T& y) {
  const T p[2] = {x, y};
  return noise_detail::snoise_any<T, 2>(p, nullptr);
}
template <class T>
T snoise(const T& x, const T& y, const T& z) {
  const T p[3] = {x, y, z};
  return noise_detail::snoise_any<T, 3>(p, nullptr);
}
/// Periodic signed noise; periods are rounded to integers >= 1.
template <class T>
T psnoise(const T& x, double px) {
  const T p[1] = {x};
  const double per[1] = {px};
  return noise_detail::snoise_any<T, 1>(p, per);
}
template <class T>
T psnoise(const T& x, const T& y, double px, double py) {
  const T p[2] = {x, y};
  const double per[2] = {px, py};
  return noise_detail::snoise_any<T, 2>(p, per);
}
template <class T>
T psnoise(const T& x, const T& y, const T& z, double px, double py, double pz) {
  const T p[3] = {x, y, z};
  const double per[3] = {px, py, pz};
  return noise_detail::snoise_any<T, 3>(p, per);
}
/// RenderMan noise and pnoise: (1 + snoise) / 2, in [0, 1].
template <class T>
T noise(const T& x) {
  return snoise(x) * 0.5 + 0.5;
}
template <class T>
T noise(const T& x, const T& y) {
  return snoise(x, y) * 0.5 + 0.5;
}
template <class T>
T noise(const T& x, const T& y, const T& z) {
  return snoise(x, y, z) * 0.5 + 0.5;
}
template <class T>
T pnoise(const T& x, double px) {
  return psnoise(x, px) * 0.5 + 0.5;
}
template <class T>
T pnoise(const T& x, const T& y, double px, double py) {
  return psnoise(x, y, px, py) * 0.5 + 0.5;
}
template <class T>
T pnoise(const T& x, const T& y, const T& z, double px, double py, double pz) {
  return psnoise(x, y, z, px, py, pz) * 0.5 + 0.5;
}
/// RenderMan cellnoise: constant on unit lattice cells, in [0, 1).
template <class T>
T cellnoise(const T& x) {
  const T p[1] = {x};
  return noise_detail::cellnoise_any<T, 1>(p);
}
template <class T>
T cellnoise(const T& x, const T& y) {
  const T p[2] = {x, y};
  return noise_detail::cellnoise_any<T, 2>(p);
}
template <class T>
T cellnoise(const T& x, const T& y, const T& z) {
  const T p[3] = {x, y, z};
  return noise_detail::cellnoise_any<T, 3>(p);
}

}  // namespace relief
