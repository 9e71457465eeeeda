// Stiff and extreme cases (scenes/stress/, docs/render.md "Stress cases"):
// every scene renders with the direct method and with tessellation, without
// an exception, and with no NaN or Inf in R G B A. Spikes 1e-4 wide are all
// hit by the direct method. The full study (time, error against a reference,
// missed features) is bench/report.sh; this is the fast subset that runs in
// deploy/test.sh.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "proto/scene.h"
#include "worker/render.h"

namespace relief::render {
namespace {

const std::string kDir = std::string(RELIEF_SOURCE_DIR) + "/scenes/stress";

scene::Scene load(const std::string& name) {
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(kDir + "/" + name + ".json", errs);
  EXPECT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  return s ? *s : scene::Scene{};
}

struct Census {
  int hits = 0, nonfinite = 0;
};

Census census(const Image& img) {
  Census c;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const float* p = img.at(x, y);
      for (int k = 0; k < 4; ++k) c.nonfinite += !std::isfinite(p[k]);
      c.hits += p[3] > 0;
    }
  return c;
}

class Stress : public ::testing::TestWithParam<std::string> {};

TEST_P(Stress, RendersFiniteDirectAndTessellated) {
  scene::Scene s = load(GetParam());
  ASSERT_FALSE(s.objects.empty());
  for (const char* geometry : {"direct", "tessellate"}) {
    scene::Scene t = s;
    t.render.geometry = geometry;
    t.render.tessellation = 64;
    RenderStats st;
    RenderOptions o;
    o.threads = 2;
    Image img;
    ASSERT_NO_THROW(img = render(t, o, st)) << geometry;
    Census c = census(img);
    EXPECT_EQ(c.nonfinite, 0) << geometry;
    // Every case is framed so that the surface is in view.
    EXPECT_GT(c.hits, 0) << geometry;
    std::printf("[stress] %-22s %-10s hits %5d  evals %10llu  %.2f s\n", GetParam().c_str(),
                geometry, c.hits, static_cast<unsigned long long>(st.range_evals), st.time_s);
  }
}

std::vector<std::string> all_cases() {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(kDir))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

INSTANTIATE_TEST_SUITE_P(Scenes, Stress, ::testing::ValuesIn(all_cases()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string n = p.param;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

TEST(StressCases, CoverTheListedCases) {
  // The list; a case dropped from scenes/stress/ must fail here.
  for (const char* n : {"amplitude-1e3", "amplitude-1e-7", "frequency-1e3", "grazing", "offset-1e6",
                        "scale-1e-5", "step", "if-else", "cellnoise", "sawtooth", "normalize-zero",
                        "divide-near-zero", "sqrt-log-near-zero", "pow-fractional", "exp-overflow",
                        "exp-overflow-raw", "nan", "fractal-12", "spikes-1e-4"}) {
    EXPECT_TRUE(std::filesystem::exists(kDir + "/" + n + ".json")) << n;
  }
}

TEST(StressCases, UndefinedValuesAreReportedNotHidden) {
  // NaN in the displacement: a warning, finite pixels (checked above), and a
  // hole where it is NaN (s < 0.5), with either geometry: the direct method
  // once showed that half flat, where tessellation drops its triangles.
  {
    RenderStats st;
    scene::Scene s = load("nan");
    s.render.shadows = false;
    Image direct = render(s, RenderOptions{}, st);
    ASSERT_EQ(st.warnings.size(), 1u);
    EXPECT_NE(st.warnings[0].find("NaN"), std::string::npos);
    EXPECT_EQ(st.unresolved_cells, 0u);
    s.render.geometry = "tessellate";
    Image tess = render(s, RenderOptions{}, st);
    int hits = 0, differ = 0;
    for (int y = 0; y < direct.height; ++y)
      for (int x = 0; x < direct.width; ++x) {
        bool a = direct.at(x, y)[3] > 0, b = tess.at(x, y)[3] > 0;
        hits += a;
        differ += a != b;
      }
    EXPECT_GT(hits, 500);  // the defined half is there
    EXPECT_LT(differ, direct.width * direct.height / 100) << "coverage differs";
  }
  // An overflow to +inf: cells that stay unbounded are counted, never hits.
  {
    RenderStats st;
    render(load("exp-overflow-raw"), RenderOptions{}, st);
    EXPECT_GT(st.unresolved_cells, 0u);
  }
  // A well-defined shader says nothing.
  {
    RenderStats st;
    render(load("step"), RenderOptions{}, st);
    EXPECT_TRUE(st.warnings.empty());
    EXPECT_EQ(st.unresolved_cells, 0u);
  }
}

TEST(StressCases, EverySpikeOneTenThousandthWideIsHit) {
  // Seen from far above (nearly parallel rays) at 210 x 210, pixel
  // (21 i + 10, 21 (9 - j) + 10)'s ray passes within 2.5e-5 of spike (i, j)'s
  // axis, inside its cone (1e-4 at the base) for most of its height: the
  // direct method must find every one of those hits. Tessellation, whose
  // 256 x 256 grid cannot hold a cone that narrow, misses most.
  scene::Scene s = load("spikes-1e-4");
  s.camera.eye = {0.5, 0.5, 1e4};
  s.camera.look_at = {0.5, 0.5, 0};
  s.camera.up = {0, 1, 0};
  s.camera.fov_deg = 2 * std::atan(0.5 / 1e4) * 180 / M_PI;  // the patch fills the image
  s.camera.width = s.camera.height = 210;
  s.render.shadows = false;
  auto seen = [&](const char* geometry) {
    scene::Scene t = s;
    t.render.geometry = geometry;
    t.render.tessellation = 256;
    Renderer r(t, RenderOptions{});
    int n = 0;
    for (int j = 0; j < 10; ++j)
      for (int i = 0; i < 10; ++i) {
        int x = 21 * i + 10, y = 21 * (9 - j) + 10;
        RenderStats st;
        Image img = r.render(std::array<int, 4>{x, y, x + 1, y + 1}, st);
        // The ground is at depth 1e4; the spike's tip at 1e4 - 0.5.
        n += img.at(0, 0)[3] > 0 && img.at(0, 0)[4] < 1e4f - 0.1f;
      }
    return n;
  };
  EXPECT_EQ(seen("direct"), 100);
  // And nothing is invented: half-way between spikes every ray meets the
  // ground (a spurious wall once stood there, over the lattice lines).
  Renderer r(s, RenderOptions{});
  RenderStats st;
  Image img = r.render(std::array<int, 4>{0, 0, 210, 210}, st);
  int ground = 0, total = 0;
  for (int k = 0; k < 10; ++k)
    for (int m = 0; m < 10; ++m) {
      const float* p = img.at(21 * k, 21 * m);  // on the lattice lines
      ground += p[3] > 0 && std::fabs(p[4] - 1e4f) < 0.01f;
      ++total;
    }
  EXPECT_EQ(ground, total);
  EXPECT_LT(seen("tessellate"), 50);
}

}  // namespace
}  // namespace relief::render
