// Affine: x0 + sum_i x_i*e_i (Stolfi & de Figueiredo), stored sparse as
// (symbol id, coefficient) pairs sorted by id, with a fixed capacity K. Every
// operation that is not exact (any rounding, any non-affine built-in) puts its
// whole error into one fresh symbol, so correlations survive: x - x is exactly
// 0 however x was computed. Past K terms the smallest are condensed into one
// fresh symbol. Fixed size, no allocation.
//
// Symbols: ids below kFirstFreshSymbol name inputs (0 = e_u, 1 = e_v); fresh
// ids come from a per-thread counter. An evaluation starts it again so that
// results do not depend on what the thread did before: at kFirstFreshSymbol,
// or, when its inputs made fresh symbols of their own (a sphere's cell
// surface), just past those (AffineSymbols::Evaluation), which must never be
// named again by the tape's roundings.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "shaders/range/interval.h"
#include "shaders/range/linear_approx.h"

namespace relief {

inline constexpr std::uint32_t kSymbolU = 0;
inline constexpr std::uint32_t kSymbolV = 1;
inline constexpr std::uint32_t kFirstFreshSymbol = 16;

struct AffineSymbols {
  static std::uint32_t& next() {
    thread_local std::uint32_t n = kFirstFreshSymbol;
    return n;
  }
  /// Where a tape's run starts the counter (restart): past its inputs'.
  static std::uint32_t& first() {
    thread_local std::uint32_t n = kFirstFreshSymbol;
    return n;
  }
  static std::uint32_t fresh() { return next()++; }
  /// A new evaluation, whose inputs make no fresh symbols.
  static void reset() { next() = first() = kFirstFreshSymbol; }
  /// A tape's run starts here (tape::Evaluator): past the inputs' symbols.
  static void restart() { next() = first(); }
  /// One evaluation whose inputs are built with fresh symbols: the scope
  /// starts the counter, inputs_ready() keeps what the inputs took, and the
  /// run's own symbols come after; the end of the scope resets.
  struct Evaluation {
    Evaluation() { reset(); }
    ~Evaluation() { reset(); }
    Evaluation(const Evaluation&) = delete;
    Evaluation& operator=(const Evaluation&) = delete;
    void inputs_ready() const { first() = next(); }
  };
};

template <int K>
class AffineK {
  static_assert(K >= 2 && K <= 64, "capacity out of range");

 public:
  static constexpr int kCapacity = K;

  double x0 = 0.0;
  int n = 0;  ///< number of terms in use
  RangeFlags flags = kNoFlags;
  std::uint32_t unbounded_ = 0;
  std::uint32_t id[K];
  double c[K];

  AffineK() = default;
  explicit AffineK(double v) : x0(v) {
    if (v != v) *this = unbounded(kMaybeNaN);
  }
  static AffineK unbounded(RangeFlags f = kNoFlags) {
    AffineK a;
    a.unbounded_ = 1;
    a.flags = f;
    return a;
  }
  /// An input: [lo, hi] as centre + radius * e_sym.
  static AffineK variable(double lo, double hi, std::uint32_t sym) {
    AffineK a(0.5 * lo + 0.5 * hi);
    double r = std::max(fp::add_up(hi - a.x0), fp::add_up(a.x0 - lo));
    if (r != 0.0) {
      a.id[0] = sym;
      a.c[0] = r;
      a.n = 1;
    }
    return a;
  }
  /// An interval as centre + radius * (a fresh symbol).
  static AffineK from_interval(const Interval& x) {
    double ctr, r;
    if (!center_radius(x, ctr, r)) return unbounded(x.flags);
    AffineK a(ctr);
    a.flags = x.flags;
    if (r != 0.0) {
      a.id[0] = AffineSymbols::fresh();
      a.c[0] = r;
      a.n = 1;
    }
    return a;
  }

  bool bounded() const { return !unbounded_; }
  double radius() const {
    if (unbounded_) return fp::kInf;
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += std::fabs(c[i]);
    return fp::sum_up(s);
  }
  Interval range() const {
    double r = radius();
    if (!(r <= fp::kMaxFinite) || !std::isfinite(x0)) return Interval::entire(flags);
    return Interval(fp::add_down(x0 - r), fp::add_up(x0 + r), flags);
  }
  /// The coefficient of one symbol (0 when absent).
  double coef(std::uint32_t sym) const {
    for (int i = 0; i < n; ++i)
      if (id[i] == sym) return c[i];
    return 0.0;
  }
  bool discontinuous() const { return flags & kDiscontinuous; }
  bool maybe_nan() const { return flags & kMaybeNaN; }
};

namespace affine_detail {

using fp::two_sum;

/// Scratch for one operation's terms before condensation: two full operands
/// merged.
template <int K>
struct Terms {
  std::uint32_t id[2 * K];
  double c[2 * K];
  int n = 0;
  /// Appends a term; a zero coefficient is written and then dropped.
  void push(std::uint32_t i, double v) {
    id[n] = i;
    c[n] = v;
    n += (v != 0.0);
  }
};

/// Builds the result from its centre, its terms (sorted by id) and an error
/// bound err >= 0 that goes into one fresh symbol, condensing past K. Every
/// operation adds the magnitude of each coefficient it computed into err, so
/// a coefficient that overflowed shows up here as an infinite err.
template <int K>
AffineK<K> finish(double x0, Terms<K>& t, double err, RangeFlags f) {
  AffineK<K> z;
  z.flags = f;
  z.x0 = x0;
  if (!std::isfinite(x0) || !(err <= fp::kMaxFinite)) return AffineK<K>::unbounded(f);
  int room = err > 0.0 ? K - 1 : K;
  if (t.n > room) {
    // Keep the K-1 largest terms (inputs first), merge the rest with err.
    constexpr int keep = K - 1;
    int order[2 * K];
    double key[2 * K];
    for (int i = 0; i < t.n; ++i) {
      order[i] = i;
      key[i] = t.id[i] < kFirstFreshSymbol ? fp::kInf : std::fabs(t.c[i]);
    }
    std::nth_element(order, order + keep, order + t.n,
                     [&](int a, int b) { return key[a] > key[b] || (key[a] == key[b] && a < b); });
    double merged = 0.0;
    for (int i = keep; i < t.n; ++i) merged += std::fabs(t.c[order[i]]);
    std::sort(order, order + keep);
    for (int i = 0; i < keep; ++i) {
      z.id[i] = t.id[order[i]];
      z.c[i] = t.c[order[i]];
    }
    z.n = keep;
    err = fp::sum_up(merged + err);
  } else {
    std::copy(t.id, t.id + t.n, z.id);
    std::copy(t.c, t.c + t.n, z.c);
    z.n = t.n;
  }
  if (err > 0.0) {
    z.id[z.n] = AffineSymbols::fresh();
    z.c[z.n] = err;
    ++z.n;
  }
  return z;
}

/// a + s*b term by term (s = +1 or -1): exact but for one rounding each.
template <int K>
AffineK<K> add(const AffineK<K>& a, const AffineK<K>& b, double s) {
  RangeFlags f = a.flags | b.flags;
  if (!a.bounded() || !b.bounded()) return AffineK<K>::unbounded(f);
  Terms<K> t;
  // Rounding errors taken exactly (TwoSum): an exact sum adds no symbol.
  double x0, rnd;
  two_sum(a.x0, s * b.x0, x0, rnd);
  rnd = std::fabs(rnd);
  int i = 0, j = 0;
  const int na = a.n, nb = b.n;
  while (i < na && j < nb) {
    std::uint32_t ia = a.id[i], ib = b.id[j];
    if (ia == ib) {
      double v, e;
      two_sum(a.c[i++], s * b.c[j++], v, e);
      rnd += std::fabs(e);
      if (!std::isfinite(v)) rnd = fp::kInf;
      t.push(ia, v);
    } else if (ia < ib) {
      t.id[t.n] = ia;
      t.c[t.n++] = a.c[i++];
    } else {
      t.id[t.n] = ib;
      t.c[t.n++] = s * b.c[j++];
    }
  }
  for (; i < na; ++i, ++t.n) {
    t.id[t.n] = a.id[i];
    t.c[t.n] = a.c[i];
  }
  for (; j < nb; ++j, ++t.n) {
    t.id[t.n] = b.id[j];
    t.c[t.n] = s * b.c[j];
  }
  return finish(x0, t, rnd == 0.0 ? 0.0 : fp::sum_up(rnd), f);
}

}  // namespace affine_detail

template <int K>
inline Interval range(const AffineK<K>& x) {
  return x.range();
}
template <int K>
inline RangeFlags flags_of(const AffineK<K>& x) {
  return x.flags;
}

template <int K>
AffineK<K> operator-(const AffineK<K>& a) {
  AffineK<K> z = a;
  z.x0 = -a.x0;
  for (int i = 0; i < a.n; ++i) z.c[i] = -a.c[i];
  return z;
}
template <int K>
AffineK<K> operator+(const AffineK<K>& a, const AffineK<K>& b) {
  return affine_detail::add(a, b, 1.0);
}
template <int K>
AffineK<K> operator-(const AffineK<K>& a, const AffineK<K>& b) {
  return affine_detail::add(a, b, -1.0);
}
template <int K>
AffineK<K> operator+(const AffineK<K>& a, double s) {
  if (!a.bounded()) return a;
  affine_detail::Terms<K> t;
  for (int i = 0; i < a.n; ++i) t.push(a.id[i], a.c[i]);
  double x0, err;
  fp::two_sum(a.x0, s, x0, err);
  return affine_detail::finish(x0, t, std::fabs(err), a.flags);
}
template <int K>
AffineK<K> operator+(double s, const AffineK<K>& a) {
  return a + s;
}
template <int K>
AffineK<K> operator-(const AffineK<K>& a, double s) {
  return a + (-s);
}
template <int K>
AffineK<K> operator-(double s, const AffineK<K>& a) {
  return (-a) + s;
}
template <int K>
AffineK<K> operator*(const AffineK<K>& a, double s) {
  if (!a.bounded()) return a;
  if (s == 0.0) {
    AffineK<K> z(0.0);
    z.flags = a.flags;
    return z;
  }
  if (a.n == 0) {  // a constant: the exact rounding error of the product
    double p, e;
    fp::two_prod(a.x0, s, p, e);
    if (fp::two_prod_ok(a.x0, s, p)) {
      affine_detail::Terms<K> t0;
      return affine_detail::finish(p, t0, std::fabs(e), a.flags);
    }
  }
  affine_detail::Terms<K> t;
  double x0 = a.x0 * s;
  double rnd = std::fabs(x0);
  for (int i = 0; i < a.n; ++i) {
    double v = a.c[i] * s;
    rnd += std::fabs(v);
    t.push(a.id[i], v);
  }
  return affine_detail::finish(x0, t, fp::sum_up(rnd * fp::kStep + (a.n + 1) * fp::kTiny), a.flags);
}
template <int K>
AffineK<K> operator*(double s, const AffineK<K>& a) {
  return a * s;
}

/// The product: linear part x0*b + b0*a, and the quadratic part bounded with
/// the squares of shared symbols apart (e^2 in [0,1]: a centre shift and half
/// the width), so x*x of an input is exact.
template <int K>
AffineK<K> operator*(const AffineK<K>& a, const AffineK<K>& b) {
  RangeFlags f = a.flags | b.flags;
  if (!a.bounded() || !b.bounded()) return AffineK<K>::unbounded(f);
  if (b.n == 0 || a.n == 0) {
    AffineK<K> z = b.n == 0 ? a * b.x0 : b * a.x0;
    z.flags |= f;
    return z;
  }
  affine_detail::Terms<K> t;
  double p0 = a.x0 * b.x0;
  double rnd = std::fabs(p0);
  double ra = 0.0, rb = 0.0, dpos = 0.0, dneg = 0.0;
  int i = 0, j = 0, shared = 0;
  const int na = a.n, nb = b.n;
  while (i < na && j < nb) {
    std::uint32_t ia = a.id[i], ib = b.id[j];
    if (ia == ib) {
      double v1 = b.x0 * a.c[i], v2 = a.x0 * b.c[j];
      double v = v1 + v2;
      rnd += std::fabs(v1) + std::fabs(v2) + std::fabs(v);
      double d = a.c[i] * b.c[j];
      dpos += d > 0.0 ? d : 0.0;
      dneg += d < 0.0 ? d : 0.0;
      ra += std::fabs(a.c[i]);
      rb += std::fabs(b.c[j]);
      t.push(ia, v);
      ++shared;
      ++i;
      ++j;
    } else if (ia < ib) {
      double v = b.x0 * a.c[i];
      rnd += std::fabs(v);
      ra += std::fabs(a.c[i++]);
      t.push(ia, v);
    } else {
      double v = a.x0 * b.c[j];
      rnd += std::fabs(v);
      rb += std::fabs(b.c[j++]);
      t.push(ib, v);
    }
  }
  for (; i < na; ++i) {
    double v = b.x0 * a.c[i];
    rnd += std::fabs(v);
    ra += std::fabs(a.c[i]);
    t.push(a.id[i], v);
  }
  for (; j < nb; ++j) {
    double v = a.x0 * b.c[j];
    rnd += std::fabs(v);
    rb += std::fabs(b.c[j]);
    t.push(b.id[j], v);
  }
  // Squares: sum d_k e_k^2 in [dneg, dpos]; the rest: |sum_{k!=l} a_k b_l e_k e_l|
  // <= ra*rb - sum |d_k|.
  double shift = 0.5 * (dpos + dneg);
  double x0 = p0 + shift;
  double sd = dpos - dneg;  // sum |d_k|, both sums of like-signed terms
  double sd_up = fp::sum_up(sd), sd_lo = sd * (1.0 - 0x1p-45);
  double off = std::max(0.0, fp::add_up(fp::sum_up(fp::sum_up(ra) * fp::sum_up(rb)) - sd_lo));
  // The shift's own error: each of the `shared` rounded products and sums
  // errs by at most 2^-53 of sd.
  rnd += std::fabs(shift) + std::fabs(x0) + sd_up * (shared + 1);
  double err = fp::sum_up(0.5 * sd_up + off + rnd * fp::kStep + (2 * (a.n + b.n) + 2) * fp::kTiny);
  return affine_detail::finish(x0, t, err, f);
}

template <int K>
AffineK<K> sqr(const AffineK<K>& a) {
  return a * a;
}

/// alpha*x + zeta +- delta, or the interval when the line is not worth it.
template <int K>
AffineK<K> apply(const AffineK<K>& x, const LinearApprox& la) {
  RangeFlags f = x.flags | la.range.flags;
  if (!la.use_line || !x.bounded()) {
    AffineK<K> r = AffineK<K>::from_interval(la.range);
    r.flags |= f;
    return r;
  }
  affine_detail::Terms<K> t;
  double x0 = x.x0 * la.alpha;
  double rnd = std::fabs(x0);
  for (int i = 0; i < x.n; ++i) {
    double v = x.c[i] * la.alpha;
    rnd += std::fabs(v);
    t.push(x.id[i], v);
  }
  double x1 = x0 + la.zeta;
  rnd += std::fabs(x1);
  double err = fp::sum_up(la.delta + rnd * fp::kStep + (x.n + 1) * fp::kTiny);
  return affine_detail::finish(x1, t, err, f);
}

template <int K>
AffineK<K> operator/(const AffineK<K>& a, const AffineK<K>& b) {
  Interval rb = b.range();
  if (rb.contains(0.0)) {  // unbounded; the interval quotient knows whether 0/0 can occur
    AffineK<K> z = AffineK<K>::from_interval(a.range() / rb);
    z.flags |= a.flags | b.flags;
    return z;
  }
  return a * apply(b, approximate(UnaryFn::kRecip, rb));
}
template <int K>
AffineK<K> operator/(const AffineK<K>& a, double s) {
  if (s == 0.0) return AffineK<K>::unbounded(a.flags | kMaybeNaN);
  Interval r = Interval(1.0) / Interval(s);
  if (r.is_point()) return a * r.lo;
  return a * AffineK<K>::from_interval(r);
}
template <int K>
AffineK<K> operator/(double s, const AffineK<K>& a) {
  return apply(a, approximate(UnaryFn::kRecip, a.range())) * s;
}
template <int K>
AffineK<K>& operator+=(AffineK<K>& a, const AffineK<K>& b) {
  return a = a + b;
}
template <int K>
AffineK<K>& operator-=(AffineK<K>& a, const AffineK<K>& b) {
  return a = a - b;
}
template <int K>
AffineK<K>& operator*=(AffineK<K>& a, const AffineK<K>& b) {
  return a = a * b;
}
template <int K>
AffineK<K>& operator/=(AffineK<K>& a, const AffineK<K>& b) {
  return a = a / b;
}

/// The hull of two forms, keeping what they share: (a+b)/2 +- |a-b|/2.
template <int K>
AffineK<K> hull(const AffineK<K>& a, const AffineK<K>& b) {
  RangeFlags f = a.flags | b.flags;
  if (!a.bounded() || !b.bounded()) return AffineK<K>::unbounded(f);
  AffineK<K> m = (a + b) * 0.5;
  Interval d = ((a - b) * 0.5).range();
  double w = std::max(std::fabs(d.lo), std::fabs(d.hi));
  if (w == 0.0) {
    m.flags |= f;
    return m;
  }
  affine_detail::Terms<K> t;
  for (int i = 0; i < m.n; ++i) t.push(m.id[i], m.c[i]);
  return affine_detail::finish(m.x0, t, w, f | m.flags);
}

using Affine = AffineK<16>;

}  // namespace relief
