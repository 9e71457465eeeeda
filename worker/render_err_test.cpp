// The certified error per pixel (the `err` channel and its stats,
// docs/render.md): present only when the scene's outputs ask for it, the
// other channels unchanged by it, bit-identical across threads and crops, a
// bound on the distance from the reported hit to the true surface (checked
// against an analytic height field under a scaled transform), NaN on a
// tessellated mesh's hits, and written to the EXR as a tenth channel.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>

#include "proto/scene.h"
#include "proto/test_scenes.h"
#include "worker/render.h"

namespace relief::render {
namespace {

using scene::test_scenes::small_scene;

constexpr const char* kNoise = "displacement d() { P += 0.1 * snoise(P * 4) * normalize(N); }";

scene::Scene with_err(scene::Scene s) {
  s.outputs.push_back("err");
  return s;
}

/// Whether pixel i's first camera ray hit (its depth was written).
bool hit_at(const Image& img, std::size_t i) {
  float z = img.pixels[i * Image::kChannels + Image::kDepth];
  return std::isfinite(z) && z != 0.0f;
}

TEST(RenderErr, ChannelOnlyWhenAskedAndTheOtherChannelsUnchanged) {
  RenderStats plain_stats, err_stats;
  RenderOptions o;
  o.threads = 2;
  Image plain = render(small_scene(kNoise), o, plain_stats);
  Image img = render(with_err(small_scene(kNoise)), o, err_stats);
  EXPECT_FALSE(plain.has_err());
  ASSERT_TRUE(img.has_err());
  ASSERT_EQ(img.err.size(), static_cast<std::size_t>(img.width) * img.height);
  ASSERT_EQ(plain.pixels.size(), img.pixels.size());
  EXPECT_EQ(std::memcmp(plain.pixels.data(), img.pixels.data(), img.pixels.size() * sizeof(float)),
            0);
  // The stats are reported either way, and agree with the channel.
  EXPECT_EQ(plain_stats.err_max_px, err_stats.err_max_px);
  EXPECT_EQ(plain_stats.err_mean_px, err_stats.err_mean_px);
  double max = 0, sum = 0;
  std::uint64_t hits = 0;
  for (std::size_t i = 0; i < img.err.size(); ++i) {
    if (!hit_at(img, i)) {
      EXPECT_EQ(img.err[i], 0.0f) << i;
      continue;
    }
    ASSERT_TRUE(std::isfinite(img.err[i])) << i;
    EXPECT_GE(img.err[i], 0.0f) << i;
    max = std::max(max, double(img.err[i]));
    sum += img.err[i];
    ++hits;
  }
  EXPECT_GT(hits, 300u);
  EXPECT_EQ(err_stats.err_pixels, hits);
  EXPECT_EQ(err_stats.err_max_px, max);
  EXPECT_DOUBLE_EQ(err_stats.err_mean_px, sum / hits);
  // A bound in footprints: no hit is further from the surface than the
  // leaf's box diagonal at tolerance 0.5 px (with the transform's scale 1).
  EXPECT_LE(max, std::sqrt(3.0) * 0.5 * 1.01);
}

TEST(RenderErr, BitIdenticalForAnyThreadCountAndCrop) {
  scene::Scene s = with_err(small_scene(kNoise));
  RenderStats st;
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  Image a = render(s, one, st), b = render(s, two, st);
  ASSERT_EQ(a.err.size(), b.err.size());
  EXPECT_EQ(std::memcmp(a.err.data(), b.err.data(), a.err.size() * sizeof(float)), 0);
  Image l = render(s, two, st, Region{0, 0, 20, 40}), r = render(s, two, st, Region{20, 0, 48, 40});
  ASSERT_TRUE(l.has_err() && r.has_err());
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x) {
      float want = a.err[static_cast<std::size_t>(y) * 48 + x];
      float got = x < 20 ? l.err[static_cast<std::size_t>(y) * 20 + x]
                         : r.err[static_cast<std::size_t>(y) * 28 + (x - 20)];
      EXPECT_EQ(std::memcmp(&want, &got, sizeof(float)), 0) << x << "," << y;
    }
}

/// The height field of the scene below, in object space, written again
/// here: the check must not share code with the renderer.
double field(double x, double y) { return 0.12 * std::sin(9 * x) * std::cos(7 * y) + 0.04; }

TEST(RenderErr, BoundsTheDistanceToTheTrueSurfaceUnderAScaledTransform) {
  // The patch is scaled by 2 to world: err must carry the scale (Hit::error
  // is in object space) and the footprint at the hit.
  std::vector<scene::Error> errs;
  auto s = scene::parse_scene(R"({
    "camera": {"eye": [1.0, -1.8, 2.2], "look_at": [1.0, 1.0, 0], "up": [0, 0, 1], "fov_deg": 45,
               "width": 40, "height": 40},
    "render": {"tile": 8, "shadows": false, "tolerance_px": 2},
    "shaders": {"hf": {"source": "displacement hf() { P += (0.12 * sin(9 * u) * cos(7 * v) + 0.04) * N; }"}},
    "objects": [{"shape": {"type": "patch", "P": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]},
                 "transform": {"scale": [2, 2, 2]}, "displacement": {"shader": "hf"}}],
    "outputs": ["rgba", "z", "n", "cost", "err"]})",
                              "", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  RenderStats st;
  Image img = render(*s, RenderOptions{}, st);
  ASSERT_TRUE(img.has_err());
  // The camera's frame, as worker/camera.cpp builds it.
  const double o[3] = {1.0, -1.8, 2.2};
  double f[3] = {0, 2.8, -2.2};
  double fl = std::sqrt(f[1] * f[1] + f[2] * f[2]);
  for (double& x : f) x /= fl;
  double right[3] = {f[1], -f[0], 0};  // f x (0, 0, 1), normalized
  double rl = std::sqrt(right[0] * right[0] + right[1] * right[1]);
  for (double& x : right) x /= rl;
  double up[3] = {right[1] * f[2] - right[2] * f[1], right[2] * f[0] - right[0] * f[2],
                  right[0] * f[1] - right[1] * f[0]};
  const double px = 2 * std::tan(45 * M_PI / 360) / 40;
  int checked = 0, wide = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * 40 + x;
      if (!hit_at(img, i)) continue;
      double nx = (x + 0.5 - 20) * px, ny = -(y + 0.5 - 20) * px;
      double d[3];
      for (int k = 0; k < 3; ++k) d[k] = f[k] + right[k] * nx + up[k] * ny;
      double dl = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      // Z = t (d . f = 1), stored as float: the hit point to within that
      // rounding along the ray.
      float z = img.pixels[i * Image::kChannels + Image::kDepth];
      double t = z;
      double p[3] = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
      double ox = p[0] / 2, oy = p[1] / 2;                             // object space
      if (ox < 0.02 || ox > 0.98 || oy < 0.02 || oy > 0.98) continue;  // the outline
      // The world surface is z = 2 field(x / 2, y / 2); its slope is the
      // object field's gradient. The distance to it, to first order, is the
      // vertical gap over sqrt(1 + |gradient|^2); the second-order term is
      // below gap^2 times the curvature (at most about 8 here).
      double gx = 0.12 * 9 * std::cos(9 * ox) * std::cos(7 * oy);
      double gy = -0.12 * 7 * std::sin(9 * ox) * std::sin(7 * oy);
      double gap = std::fabs(p[2] - 2 * field(ox, oy));
      double distance = gap / std::sqrt(1 + gx * gx + gy * gy);
      double footprint = px * t * dl;
      double rounding = 0.5 * (double(std::nextafter(z, INFINITY)) - double(z)) * dl;
      double bound = double(img.err[i]) * footprint + rounding + 8 * gap * gap;
      EXPECT_LE(distance, bound) << x << "," << y << " err " << img.err[i] << " px";
      ++checked;
      wide += img.err[i] > 4.0f;
    }
  EXPECT_GT(checked, 300);
  // The bound covers where the ray first meets the surface, so a Newton
  // root counts the stretch of its cell in front of it: a few leaf sizes
  // at most, along the ray, and mostly far less.
  EXPECT_LT(wide, checked / 20);
  EXPECT_LT(st.err_mean_px, 2.0);
}

TEST(RenderErr, ANearMissIsNoHitAndTheBoundHoldsToTheFirstTrueHit) {
  // scenes/multi.json, two pixels whose rays pass within a leaf's size of
  // the dented sphere where Newton finds no root, and meet a surface a
  // little further on: at 128 x 128, pixel (32, 68), over a bump (its box
  // hit lay 0.59 footprints in front of the reference's, with a bound of
  // 0.08); at 512 x 512, pixel (480, 399), beside a silhouette, in a flagged
  // box (0.11 units in front). Their bounds held to the surface the rays
  // passed, not to their first true hits. The leaf's crossing test finds no
  // crossing (a near miss), and each ray goes on to where it meets a surface.
  struct Case {
    int size, x, y;
  };
  for (Case c : {Case{128, 32, 68}, Case{512, 480, 399}}) {
    std::vector<scene::Error> errs;
    auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/multi.json", errs);
    ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
    s->camera.width = s->camera.height = c.size;
    s->outputs = {"rgba", "z", "n", "cost", "err"};
    scene::Scene ref = *s;
    ref.render.bounds = "affine";
    ref.render.tolerance_px = 0.02;
    const Region pixel{c.x, c.y, c.x + 1, c.y + 1};
    RenderStats st, rst;
    Image a = render(*s, RenderOptions{}, st, pixel), b = render(ref, RenderOptions{}, rst, pixel);
    ASSERT_GT(a.at(0, 0)[3], 0.0f);
    ASSERT_GT(b.at(0, 0)[3], 0.0f);
    const double z = a.at(0, 0)[Image::kDepth], zr = b.at(0, 0)[Image::kDepth];
    const double footprint = 2 * std::tan(s->camera.fov_deg * M_PI / 360) / c.size * zr;
    // Along the ray, not only along the normal: the two hits are one point.
    EXPECT_LE(std::fabs(z - zr), (double(a.err[0]) + double(b.err[0])) * footprint + 1e-6 * zr)
        << c.size << ": test Z " << z << " err " << a.err[0] << ", reference Z " << zr << " err "
        << b.err[0];
  }
}

TEST(RenderErr, AJumpsCellsEndBeforeTheDepthLimitAndTheBoundHolds) {
  // scenes/ufo.json at 256 x 256, the 4 x 4 pixels from (96, 76): rays that
  // pass near the dome's edge (v = 0.82), where the surface jumps by about
  // the tolerance. The cells straddling the jump kept boxes as tall as the
  // jump however thin they became, so every u split doubled the cells along
  // the ray, and these 16 rays ended 1,537 cells at the depth limit. A
  // flagged cell whose box stopped shrinking but for a true jump is now
  // decided by sampling the ray across it.
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/ufo.json", errs);
  ASSERT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  s->camera.width = s->camera.height = 256;
  s->outputs = {"rgba", "z", "n", "cost", "err"};
  scene::Scene ref = *s;
  ref.render.bounds = "affine";
  ref.render.tolerance_px = 0.05;
  const Region crop{96, 76, 100, 80};
  RenderStats st, rst;
  Image a = render(*s, RenderOptions{}, st, crop), b = render(ref, RenderOptions{}, rst, crop);
  EXPECT_EQ(st.max_depth_leaves, 0u);
  EXPECT_GT(st.sampled_flagged, 0u);
  int both = 0;
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) {
      const bool ha = a.at(x, y)[3] > 0.0f, hb = b.at(x, y)[3] > 0.0f;
      EXPECT_EQ(ha, hb) << x << "," << y;
      if (!ha || !hb) continue;
      ++both;
      const std::size_t i = std::size_t(y) * 4 + std::size_t(x);
      const double z = a.at(x, y)[Image::kDepth], zr = b.at(x, y)[Image::kDepth];
      const double footprint = 2 * std::tan(s->camera.fov_deg * M_PI / 360) / 256 * zr;
      EXPECT_LE(std::fabs(z - zr), (double(a.err[i]) + double(b.err[i])) * footprint + 1e-6 * zr)
          << x << "," << y << ": Z " << z << " err " << a.err[i] << ", reference Z " << zr
          << " err " << b.err[i];
    }
  }
  EXPECT_GT(both, 8);
}

TEST(RenderErr, TessellatedHitsHaveNoCertifiedBound) {
  scene::Scene s = with_err(small_scene(kNoise));
  s.render.geometry = "tessellate";
  s.render.tessellation = 32;
  RenderStats st;
  Image img = render(s, RenderOptions{}, st);
  ASSERT_TRUE(img.has_err());
  int hits = 0;
  for (std::size_t i = 0; i < img.err.size(); ++i) {
    if (hit_at(img, i)) {
      EXPECT_TRUE(std::isnan(img.err[i])) << i;
      ++hits;
    } else {
      EXPECT_EQ(img.err[i], 0.0f) << i;
    }
  }
  EXPECT_GT(hits, 300);
  EXPECT_TRUE(std::isnan(st.err_max_px));
  EXPECT_TRUE(std::isnan(st.err_mean_px));
}

TEST(RenderErr, UndisplacedObjectsHaveAClosedFormsBound) {
  scene::Scene s = with_err(small_scene("displacement d() { }"));
  s.objects[0].displacement.shader.clear();  // analytic
  RenderStats st;
  Image img = render(s, RenderOptions{}, st);
  EXPECT_GT(st.err_pixels, 300u);
  EXPECT_TRUE(std::isfinite(st.err_max_px));
  EXPECT_LT(st.err_max_px, 1e-6);
}

TEST(RenderErr, ExrHasErrAsATenthChannel) {
  RenderStats st;
  Image img = render(with_err(small_scene(kNoise)), RenderOptions{}, st);
  std::string path = ::testing::TempDir() + "/relief_render_err_test.exr";
  image::write_exr(img, path);
  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in);
  const OIIO::ImageSpec& spec = in->spec();
  ASSERT_EQ(spec.nchannels, Image::kChannels + 1);
  const int e = spec.channelindex("err"), z = spec.channelindex("Z");
  ASSERT_GE(e, 0);
  std::vector<float> px(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
  ASSERT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data()));
  for (std::size_t i = 0; i < img.err.size(); ++i) {
    EXPECT_EQ(px[i * spec.nchannels + e], img.err[i]) << i;
    EXPECT_EQ(px[i * spec.nchannels + z], img.pixels[i * Image::kChannels + Image::kDepth]) << i;
  }
  // Without the output, the nine contract channels alone.
  Image plain = render(small_scene(kNoise), RenderOptions{}, st);
  image::write_exr(plain, path);
  auto again = OIIO::ImageInput::open(path);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->spec().nchannels, Image::kChannels);
  EXPECT_LT(again->spec().channelindex("err"), 0);
}

}  // namespace
}  // namespace relief::render
