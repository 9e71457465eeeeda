// Texture maps for the shading language's texture(): an image held as float
// texels per channel, an average (mip) pyramid for "blur", and a min-max
// pyramid that bounds every lookup a range of (s, t) can make. Built once per
// texture (and per worker, by the texture cache); lookups are read-only and
// thread-safe. No file I/O here: worker/texture.cpp reads images with
// OpenImageIO and hands the texels over.
//
// The lookup (docs/shading-language.md, "texture()"):
//   x = s * width - 0.5, y = t * height - 0.5 on mip level L, bilinear between
//   the four texels around (x, y), with texel indices outside the image
//   mapped by the wrap mode (periodic, black: 0, clamp). blur b > 0 picks the
//   continuous level l = log2(b * max(width, height)) and mixes the bilinear
//   lookups of levels floor(l) and floor(l) + 1 (trilinear).
// Every lookup is a convex combination of base texels: a level-L texel is the
// mean of the level-0 texels it covers. So the min and max of the level-0
// texels every reachable texel covers bound the lookup: that is bounds().
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "shaders/range/interval.h"

namespace relief::texture {

enum class Wrap : std::uint8_t { kPeriodic, kBlack, kClamp };

/// "periodic", "black", "clamp" (and RSL's "mirror"-less set); false when the
/// name is not one of them.
bool parse_wrap(const std::string& name, Wrap& out);
const char* wrap_name(Wrap w);

/// Per-call options (texture()'s optional "name", value pairs).
struct LookupOptions {
  Wrap swrap = Wrap::kPeriodic;
  Wrap twrap = Wrap::kPeriodic;
  double sblur = 0.0;  ///< filter width in s units (0: bilinear on level 0)
  double tblur = 0.0;
  double fill = 0.0;  ///< value of a channel the image does not have
};

/// Texels as read: row-major, `channels` interleaved floats per texel, row 0
/// at t = 0 (the image's top row).
struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<float> texels;
};

/// A lookup over an (s, t) box as a linear function: for every (s, t) in
/// the box, value = centre + gs (s - sc) + gt (t - tc) + e with gs in
/// [gs.lo, gs.hi], gt likewise, |e| <= pad (the rounding of `centre`).
struct Linear {
  double sc = 0, tc = 0, centre = 0, pad = 0;
  Interval gs, gt;
};

class TextureMap {
 public:
  /// Builds the pyramids. Throws std::invalid_argument when the image is
  /// empty, its size does not match its texels, or a texel is NaN or
  /// infinite (a bound could not contain it).
  static std::shared_ptr<const TextureMap> build(Image image, std::string name);

  const std::string& name() const { return name_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  int levels() const { return static_cast<int>(levels_.size()); }
  /// Bytes held by the texels and the pyramids.
  std::size_t bytes() const;

  /// The lookup at (s, t) of `channel` (past the last channel: fill; a
  /// one-channel image serves every channel). Non-finite s or t give 0.
  double sample(int channel, double s, double t, const LookupOptions& o) const;
  /// The same with its partial derivatives by s and t (the bilinear
  /// interpolant's, exact inside a texel cell; one-sided on a cell edge).
  double sample_grad(int channel, double s, double t, const LookupOptions& o, double& dsv,
                     double& dtv) const;
  /// Encloses sample(channel, s', t', o) for every s' in s and t' in t,
  /// rounding included; flags are the inputs'. NaN-flagged or unbounded
  /// inputs widen it to the texture's global range and 0.
  Interval bounds(int channel, const Interval& s, const Interval& t, const LookupOptions& o) const;
  /// The lookup over the box as a Linear form, from min-max pyramids of the
  /// texel differences (the bilinear interpolant's partial derivatives are
  /// convex combinations of them). False where it does not apply: a blur,
  /// a box whose texels reach past the image (wrap, clamp or black would
  /// change the differences), unbounded or NaN-flagged inputs.
  bool linear(int channel, const Interval& s, const Interval& t, const LookupOptions& o,
              Linear& out) const;

 private:
  struct Level {
    int w = 0, h = 0;
    std::vector<float> mean;    ///< channels interleaved (the mip)
    std::vector<float> lo, hi;  ///< min and max of the level-0 texels covered
  };
  /// Level-0 texel ranges of one axis: at most two levels read, each at
  /// most two ranges (a periodic range across the seam). Fixed-size: a
  /// bound allocates nothing.
  struct Ranges {
    std::pair<int, int> r[4];
    int n = 0;
    void add(int a, int b) { r[n++] = {a, b}; }
  };
  int map_channel(int channel) const;
  double texel(const Level& l, int c, long long i, long long j, const LookupOptions& o) const;
  double bilinear(int level, int c, double s, double t, const LookupOptions& o, double* dsv,
                  double* dtv) const;
  /// Level-0 texel range [x0, x1] a level-L index range [i0, i1] covers
  /// (wrapped or clipped); `outside` is set when black wrap reaches past the
  /// image.
  void axis_ranges(int level, long long i0, long long i1, bool horizontal, Wrap wrap, Ranges& out,
                   bool& outside) const;
  Interval rect_bounds(int c, int x0, int x1, int y0, int y1) const;
  /// Min-max pyramid of one channel's level-0 texel differences along x
  /// (T[i+1][j] - T[i][j]) or y, queried like rect_bounds.
  struct Diffs {
    struct L {
      int w = 0, h = 0;
      std::vector<float> lo, hi;
    };
    std::vector<L> levels;
    Interval query(int x0, int x1, int y0, int y1) const;
  };
  static Diffs build_diffs(const std::vector<float>& texels, int w, int h, int channels, int c,
                           bool along_x);

  std::string name_;
  int width_ = 0, height_ = 0, channels_ = 0;
  std::vector<Level> levels_;
  std::vector<Interval> global_;  ///< per channel
  std::vector<Diffs> dx_, dy_;    ///< per channel
};

/// One texture() lookup of a tape: the map (nullptr: a lookup compiled
/// without textures, as the coordinator's check does: it reads 0), the
/// channel and the call's options.
struct Slot {
  std::string name;
  std::shared_ptr<const TextureMap> map;
  int channel = 0;
  LookupOptions options;
};

}  // namespace relief::texture
