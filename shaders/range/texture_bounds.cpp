// Texture lookups and their conservative bounds (see texture_bounds.h).
#include "shaders/range/texture_bounds.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "shaders/range/fp.h"

namespace relief::texture {

namespace {

/// Padding of a bound for the rounding of the bilinear and trilinear sums
/// (a handful of double operations on values in [lo, hi]: far below 1e-12).
/// The rounding of a lookup is a few ulps of its largest texel, so the pad
/// is relative to the larger end.
Interval padded(double lo, double hi, RangeFlags f) {
  double pad = std::max(std::fabs(lo), std::fabs(hi)) * 1e-12 + 1e-300;
  return Interval(lo - pad, hi + pad, f);
}

/// floor(x) for a finite x, clamped into [-2^40, 2^40] so that it converts
/// to an integer (the callers reduce it by the image size first or clamp
/// it to the image).
long long floor_ll(double x) {
  constexpr double kBig = 1099511627776.0;  // 2^40
  double f = std::floor(x);
  return static_cast<long long>(std::clamp(f, -kBig, kBig));
}

long long wrap_index(long long i, long long n) {
  long long m = i % n;
  return m < 0 ? m + n : m;
}

}  // namespace

bool parse_wrap(const std::string& name, Wrap& out) {
  if (name == "periodic") {
    out = Wrap::kPeriodic;
  } else if (name == "black") {
    out = Wrap::kBlack;
  } else if (name == "clamp") {
    out = Wrap::kClamp;
  } else {
    return false;
  }
  return true;
}

const char* wrap_name(Wrap w) {
  switch (w) {
    case Wrap::kPeriodic:
      return "periodic";
    case Wrap::kBlack:
      return "black";
    case Wrap::kClamp:
      return "clamp";
  }
  return "periodic";
}

std::shared_ptr<const TextureMap> TextureMap::build(Image image, std::string name) {
  if (image.width <= 0 || image.height <= 0 || image.channels <= 0) {
    throw std::invalid_argument("texture '" + name + "' is empty");
  }
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height * image.channels;
  if (image.texels.size() != n) {
    throw std::invalid_argument("texture '" + name + "' has " +
                                std::to_string(image.texels.size()) + " values, not " +
                                std::to_string(n));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(image.texels[i])) {
      std::size_t px = i / image.channels;
      throw std::invalid_argument(
          "texture '" + name + "' has a non-finite texel at (" + std::to_string(px % image.width) +
          ", " + std::to_string(px / image.width) + "): NaN and infinite texels cannot be bounded");
    }
  }
  auto t = std::shared_ptr<TextureMap>(new TextureMap());
  t->name_ = std::move(name);
  t->width_ = image.width;
  t->height_ = image.height;
  const int nc = t->channels_ = image.channels;
  Level base;
  base.w = image.width;
  base.h = image.height;
  base.mean = std::move(image.texels);
  base.lo = base.mean;
  base.hi = base.mean;
  t->levels_.push_back(std::move(base));
  // Level L texel (i, j) is the mean of level L-1 texels 2i, 2i+1 by 2j,
  // 2j+1, clamped to the level (an odd size repeats its last texel): it
  // covers level-0 texels [i 2^L, (i+1) 2^L) clipped to the image.
  while (t->levels_.back().w > 1 || t->levels_.back().h > 1) {
    const Level& p = t->levels_.back();
    Level l;
    l.w = (p.w + 1) / 2;
    l.h = (p.h + 1) / 2;
    const std::size_t m = static_cast<std::size_t>(l.w) * l.h * nc;
    l.mean.resize(m);
    l.lo.resize(m);
    l.hi.resize(m);
    for (int j = 0; j < l.h; ++j) {
      int j0 = 2 * j, j1 = std::min(2 * j + 1, p.h - 1);
      for (int i = 0; i < l.w; ++i) {
        int i0 = 2 * i, i1 = std::min(2 * i + 1, p.w - 1);
        std::size_t a = (static_cast<std::size_t>(j0) * p.w + i0) * nc;
        std::size_t b = (static_cast<std::size_t>(j0) * p.w + i1) * nc;
        std::size_t c = (static_cast<std::size_t>(j1) * p.w + i0) * nc;
        std::size_t d = (static_cast<std::size_t>(j1) * p.w + i1) * nc;
        std::size_t o = (static_cast<std::size_t>(j) * l.w + i) * nc;
        for (int ch = 0; ch < nc; ++ch) {
          l.mean[o + ch] = static_cast<float>(
              0.25 * (double(p.mean[a + ch]) + p.mean[b + ch] + p.mean[c + ch] + p.mean[d + ch]));
          l.lo[o + ch] =
              std::min(std::min(p.lo[a + ch], p.lo[b + ch]), std::min(p.lo[c + ch], p.lo[d + ch]));
          l.hi[o + ch] =
              std::max(std::max(p.hi[a + ch], p.hi[b + ch]), std::max(p.hi[c + ch], p.hi[d + ch]));
        }
      }
    }
    t->levels_.push_back(std::move(l));
  }
  // Each mean lies within the min and max of what it averages (the sum of
  // four floats in double and its rounding to float are monotonic, with
  // exact ends), so lo/hi bound every level's means.
  const Level& top = t->levels_.back();
  for (int ch = 0; ch < nc; ++ch) t->global_.emplace_back(top.lo[ch], top.hi[ch]);
  const Level& base0 = t->levels_.front();
  for (int ch = 0; ch < nc; ++ch) {
    t->dx_.push_back(build_diffs(base0.mean, base0.w, base0.h, nc, ch, true));
    t->dy_.push_back(build_diffs(base0.mean, base0.w, base0.h, nc, ch, false));
  }
  return t;
}

TextureMap::Diffs TextureMap::build_diffs(const std::vector<float>& texels, int w, int h,
                                          int channels, int c, bool along_x) {
  Diffs d;
  Diffs::L base;
  base.w = along_x ? w - 1 : w;
  base.h = along_x ? h : h - 1;
  if (base.w <= 0 || base.h <= 0) return d;  // one texel wide: no differences
  const std::size_t n = static_cast<std::size_t>(base.w) * base.h;
  base.lo.resize(n);
  for (int j = 0; j < base.h; ++j) {
    for (int i = 0; i < base.w; ++i) {
      std::size_t a = (static_cast<std::size_t>(j) * w + i) * channels + c;
      std::size_t b = along_x ? a + channels : a + static_cast<std::size_t>(w) * channels;
      // In double, then rounded outward to float so the pyramid holds it.
      double diff = double(texels[b]) - double(texels[a]);
      float f = static_cast<float>(diff);
      base.lo[static_cast<std::size_t>(j) * base.w + i] = f;
    }
  }
  base.hi = base.lo;
  for (std::size_t k = 0; k < n; ++k) {
    std::size_t j = k / base.w, i = k % base.w;
    std::size_t a = (j * w + i) * channels + c;
    std::size_t b = along_x ? a + channels : a + static_cast<std::size_t>(w) * channels;
    double diff = double(texels[b]) - double(texels[a]);
    if (double(base.lo[k]) > diff) base.lo[k] = std::nextafter(base.lo[k], -INFINITY);
    if (double(base.hi[k]) < diff) base.hi[k] = std::nextafter(base.hi[k], INFINITY);
  }
  d.levels.push_back(std::move(base));
  while (d.levels.back().w > 1 || d.levels.back().h > 1) {
    const Diffs::L& p = d.levels.back();
    Diffs::L l;
    l.w = (p.w + 1) / 2;
    l.h = (p.h + 1) / 2;
    l.lo.resize(static_cast<std::size_t>(l.w) * l.h);
    l.hi.resize(l.lo.size());
    for (int j = 0; j < l.h; ++j) {
      int j0 = 2 * j, j1 = std::min(2 * j + 1, p.h - 1);
      for (int i = 0; i < l.w; ++i) {
        int i0 = 2 * i, i1 = std::min(2 * i + 1, p.w - 1);
        auto at = [&](int ii, int jj) { return static_cast<std::size_t>(jj) * p.w + ii; };
        std::size_t o = static_cast<std::size_t>(j) * l.w + i;
        l.lo[o] = std::min(std::min(p.lo[at(i0, j0)], p.lo[at(i1, j0)]),
                           std::min(p.lo[at(i0, j1)], p.lo[at(i1, j1)]));
        l.hi[o] = std::max(std::max(p.hi[at(i0, j0)], p.hi[at(i1, j0)]),
                           std::max(p.hi[at(i0, j1)], p.hi[at(i1, j1)]));
      }
    }
    d.levels.push_back(std::move(l));
  }
  return d;
}

Interval TextureMap::Diffs::query(int x0, int x1, int y0, int y1) const {
  int span = std::max(x1 - x0, y1 - y0) + 1;
  int k = 0;
  while (k + 1 < static_cast<int>(levels.size()) && (span >> (k + 1)) >= 2) ++k;
  const L& l = levels[k];
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (int j = y0 >> k; j <= (y1 >> k); ++j) {
    for (int i = x0 >> k; i <= (x1 >> k); ++i) {
      std::size_t q = static_cast<std::size_t>(j) * l.w + i;
      lo = std::min(lo, l.lo[q]);
      hi = std::max(hi, l.hi[q]);
    }
  }
  return Interval(lo, hi);
}

bool TextureMap::linear(int channel, const Interval& s, const Interval& t, const LookupOptions& o,
                        Linear& out) const {
  int c = map_channel(channel);
  if (c < 0 || o.sblur > 0.0 || o.tblur > 0.0) return false;
  if ((s.flags | t.flags) & kMaybeNaN) return false;
  if (!std::isfinite(s.lo) || !std::isfinite(s.hi) || !std::isfinite(t.lo) || !std::isfinite(t.hi))
    return false;
  if (dx_[c].levels.empty() || dy_[c].levels.empty()) return false;
  // The texel cells the box reaches, with the margin bounds() uses: every
  // bilinear lookup in it reads texels i0 .. i1 + 1 by j0 .. j1 + 1, all
  // inside the image, so no wrap mode applies.
  const double x0 = s.lo * width_ - 0.5, x1 = s.hi * width_ - 0.5;
  const double y0 = t.lo * height_ - 0.5, y1 = t.hi * height_ - 0.5;
  if (!(x0 >= 1.0 && y0 >= 1.0 && x1 < width_ - 2.0 && y1 < height_ - 2.0)) return false;
  const int i0 = static_cast<int>(std::floor(x0)) - 1, i1 = static_cast<int>(std::floor(x1)) + 1;
  const int j0 = static_cast<int>(std::floor(y0)) - 1, j1 = static_cast<int>(std::floor(y1)) + 1;
  // d/ds = w ((1 - fy) dx(i, j) + fy dx(i, j + 1)): dx over i in [i0, i1],
  // rows [j0, j1 + 1]; d/dt likewise with dy.
  Interval gx = dx_[c].query(i0, std::min(i1, width_ - 2), j0, std::min(j1 + 1, height_ - 1));
  Interval gy = dy_[c].query(i0, std::min(i1 + 1, width_ - 1), j0, std::min(j1, height_ - 2));
  out.gs = Interval(fp::down(gx.lo * width_), fp::up(gx.hi * width_));
  out.gt = Interval(fp::down(gy.lo * height_), fp::up(gy.hi * height_));
  out.sc = 0.5 * (s.lo + s.hi);
  out.tc = 0.5 * (t.lo + t.hi);
  out.centre = sample(channel, out.sc, out.tc, o);
  // The centre's own rounding, and the lookups' (what the tape's point
  // evaluations return), each a few ulps of the largest texel read.
  Interval box = rect_bounds(c, std::max(i0, 0), std::min(i1 + 1, width_ - 1), std::max(j0, 0),
                             std::min(j1 + 1, height_ - 1));
  out.pad = 2e-12 * std::max(std::fabs(box.lo), std::fabs(box.hi)) + 1e-300;
  return true;
}

std::size_t TextureMap::bytes() const {
  std::size_t b = 0;
  for (const Level& l : levels_) b += (l.mean.size() + l.lo.size() + l.hi.size()) * sizeof(float);
  for (const auto* diffs : {&dx_, &dy_})
    for (const Diffs& d : *diffs)
      for (const Diffs::L& l : d.levels) b += (l.lo.size() + l.hi.size()) * sizeof(float);
  return b;
}

int TextureMap::map_channel(int channel) const {
  if (channels_ == 1 && channel >= 0) return 0;
  return channel >= 0 && channel < channels_ ? channel : -1;
}

double TextureMap::texel(const Level& l, int c, long long i, long long j,
                         const LookupOptions& o) const {
  auto fix = [](long long k, long long n, Wrap w, bool& black) {
    if (k >= 0 && k < n) return k;
    switch (w) {
      case Wrap::kPeriodic:
        return wrap_index(k, n);
      case Wrap::kClamp:
        return std::clamp<long long>(k, 0, n - 1);
      case Wrap::kBlack:
        break;
    }
    black = true;
    return 0LL;
  };
  bool black = false;
  long long x = fix(i, l.w, o.swrap, black);
  long long y = fix(j, l.h, o.twrap, black);
  if (black) return 0.0;
  return l.mean[(static_cast<std::size_t>(y) * l.w + static_cast<std::size_t>(x)) * channels_ + c];
}

double TextureMap::bilinear(int level, int c, double s, double t, const LookupOptions& o,
                            double* dsv, double* dtv) const {
  const Level& l = levels_[level];
  double x = s * l.w - 0.5, y = t * l.h - 0.5;
  // Periodic coordinates reduce exactly (fmod is exact) so that a huge s
  // keeps its fraction.
  if (o.swrap == Wrap::kPeriodic) x = std::fmod(x, double(l.w));
  if (o.twrap == Wrap::kPeriodic) y = std::fmod(y, double(l.h));
  double fx0 = std::floor(x), fy0 = std::floor(y);
  double fx = x - fx0, fy = y - fy0;
  long long i = floor_ll(x), j = floor_ll(y);
  double a = texel(l, c, i, j, o), b = texel(l, c, i + 1, j, o);
  double cc = texel(l, c, i, j + 1, o), d = texel(l, c, i + 1, j + 1, o);
  double top = a + fx * (b - a), bottom = cc + fx * (d - cc);
  if (dsv) *dsv = ((1.0 - fy) * (b - a) + fy * (d - cc)) * l.w;
  if (dtv) *dtv = (bottom - top) * l.h;
  return top + fy * (bottom - top);
}

double TextureMap::sample_grad(int channel, double s, double t, const LookupOptions& o, double& dsv,
                               double& dtv) const {
  dsv = dtv = 0.0;
  int c = map_channel(channel);
  if (c < 0) return o.fill;
  if (!std::isfinite(s) || !std::isfinite(t)) return 0.0;
  double blur = std::max(o.sblur, o.tblur);
  double lev = blur > 0.0 ? std::log2(blur * std::max(width_, height_)) : 0.0;
  if (!(lev > 0.0)) return bilinear(0, c, s, t, o, &dsv, &dtv);
  const int top = levels() - 1;
  if (lev >= top) return bilinear(top, c, s, t, o, &dsv, &dtv);
  int l0 = static_cast<int>(std::floor(lev));
  double f = lev - l0;
  double ds0, dt0, ds1, dt1;
  double v0 = bilinear(l0, c, s, t, o, &ds0, &dt0);
  double v1 = bilinear(l0 + 1, c, s, t, o, &ds1, &dt1);
  dsv = ds0 + f * (ds1 - ds0);
  dtv = dt0 + f * (dt1 - dt0);
  return v0 + f * (v1 - v0);
}

double TextureMap::sample(int channel, double s, double t, const LookupOptions& o) const {
  double ds, dt;
  return sample_grad(channel, s, t, o, ds, dt);
}

void TextureMap::axis_ranges(int level, long long i0, long long i1, bool horizontal, Wrap wrap,
                             Ranges& out, bool& outside) const {
  const long long n = horizontal ? levels_[level].w : levels_[level].h;
  const long long n0 = horizontal ? width_ : height_;
  auto to_base = [&](long long a, long long b) {
    long long x0 = a << level;
    long long x1 = std::min(((b + 1) << level) - 1, n0 - 1);
    out.add(static_cast<int>(x0), static_cast<int>(x1));
  };
  if (i1 - i0 + 1 >= n && wrap == Wrap::kPeriodic) {
    to_base(0, n - 1);
    return;
  }
  switch (wrap) {
    case Wrap::kPeriodic: {
      long long a = wrap_index(i0, n), b = a + (i1 - i0);
      if (b < n) {
        to_base(a, b);
      } else {
        to_base(a, n - 1);
        to_base(0, b - n);
      }
      return;
    }
    case Wrap::kClamp:
      to_base(std::clamp<long long>(i0, 0, n - 1), std::clamp<long long>(i1, 0, n - 1));
      return;
    case Wrap::kBlack:
      if (i0 < 0 || i1 >= n) outside = true;
      if (i1 >= 0 && i0 < n) to_base(std::max<long long>(i0, 0), std::min(i1, n - 1));
      return;
  }
}

Interval TextureMap::rect_bounds(int c, int x0, int x1, int y0, int y1) const {
  // The coarsest level whose nodes split the rectangle into at most 4 a side:
  // a superset of the rectangle (sound), at most 25 nodes read.
  int span = std::max(x1 - x0, y1 - y0) + 1;
  int k = 0;
  while (k + 1 < levels() && (span >> (k + 1)) >= 2) ++k;
  const Level& l = levels_[k];
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (int j = y0 >> k; j <= (y1 >> k); ++j) {
    for (int i = x0 >> k; i <= (x1 >> k); ++i) {
      std::size_t q = (static_cast<std::size_t>(j) * l.w + i) * channels_ + c;
      lo = std::min(lo, l.lo[q]);
      hi = std::max(hi, l.hi[q]);
    }
  }
  return Interval(lo, hi);
}

Interval TextureMap::bounds(int channel, const Interval& s, const Interval& t,
                            const LookupOptions& o) const {
  const RangeFlags flags = s.flags | t.flags;
  int c = map_channel(channel);
  if (c < 0) {
    // The float lookup returns the fill rounded to float.
    double f = static_cast<float>(o.fill);
    return padded(std::min(o.fill, f), std::max(o.fill, f), flags);
  }
  bool finite = std::isfinite(s.lo) && std::isfinite(s.hi) && std::isfinite(t.lo) &&
                std::isfinite(t.hi) && !(flags & kMaybeNaN);
  auto global = [&]() {
    Interval g = global_[c];
    // 0: non-finite coordinates and black wrap.
    return padded(std::min(g.lo, 0.0), std::max(g.hi, 0.0), flags);
  };
  if (!finite) return global();
  // The levels a lookup reads: level 0, or the two of a trilinear blur (or
  // the top one). Their texel sets are unioned: an odd level size gives a
  // level a period of its own, so one level's set need not hold the other's.
  double blur = std::max(o.sblur, o.tblur);
  double lev = blur > 0.0 ? std::log2(blur * std::max(width_, height_)) : 0.0;
  int first = 0, last = 0;
  if (lev > 0.0) {
    if (lev >= levels() - 1) {
      first = last = levels() - 1;
    } else {
      first = static_cast<int>(std::floor(lev));
      last = first + 1;
    }
  }
  // Texel indices the bilinear reads: floor(x) and floor(x) + 1 for x in
  // [s.lo w - 0.5, s.hi w - 0.5] (rounding is monotonic, so the computed x
  // of any s in the range lies between the computed ends), with one texel
  // more each side to spare.
  auto index_range = [](double lo, double hi, int n, long long& i0, long long& i1) {
    constexpr double kBig = 1099511627776.0;  // 2^40: floor_ll's range
    double x0 = lo * n - 0.5, x1 = hi * n - 0.5;
    if (!(x1 - x0 < 4.0 * n) || !(std::fabs(x0) < kBig) || !(std::fabs(x1) < kBig)) return false;
    i0 = floor_ll(x0) - 1;
    i1 = floor_ll(x1) + 2;
    return true;
  };
  Ranges xs, ys;
  bool outside = false;
  for (int level = first; level <= last; ++level) {
    const Level& l = levels_[level];
    long long i0 = 0, i1 = 0, j0 = 0, j1 = 0;
    if (index_range(s.lo, s.hi, l.w, i0, i1)) {
      axis_ranges(level, i0, i1, true, o.swrap, xs, outside);
    } else {
      xs.add(0, width_ - 1);
      if (o.swrap == Wrap::kBlack) outside = true;
    }
    if (index_range(t.lo, t.hi, l.h, j0, j1)) {
      axis_ranges(level, j0, j1, false, o.twrap, ys, outside);
    } else {
      ys.add(0, height_ - 1);
      if (o.twrap == Wrap::kBlack) outside = true;
    }
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int a = 0; a < xs.n; ++a) {
    for (int b = 0; b < ys.n; ++b) {
      Interval r = rect_bounds(c, xs.r[a].first, xs.r[a].second, ys.r[b].first, ys.r[b].second);
      lo = std::min(lo, r.lo);
      hi = std::max(hi, r.hi);
    }
  }
  if (outside || xs.n == 0 || ys.n == 0) {
    lo = std::min(lo, 0.0);
    hi = std::max(hi, 0.0);
  }
  return padded(lo, hi, flags);
}

}  // namespace relief::texture
