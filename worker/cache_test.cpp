// The bounding-box cache: node layout and outward rounding, ray orders, the
// pool's eviction, and the contract that matters: an image does not depend
// on the cache's size or policy or the ray order, and the cache stays within
// its budget. CacheConcurrency.* is what the ThreadSanitizer build runs.
#include "worker/cache.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <thread>

#include "shaders/lang/stock_library.h"
#include "worker/intersect.h"
#include "worker/render.h"

namespace relief::render {
namespace {

TEST(Cache, NodeIsTwentyEightBytesAndRoundsOutward) {
  EXPECT_EQ(sizeof(CacheNode), 28u);
  EXPECT_EQ(BoxCache::kBlockBytes, 56u);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(-10, 10);
  for (int i = 0; i < 10000; ++i) {
    Vec3<double> lo, hi;
    for (int k = 0; k < 3; ++k) {
      lo[k] = uni(rng);
      hi[k] = lo[k] + std::fabs(uni(rng)) * 1e-6;
    }
    CacheNode n = cache_node(lo, hi, i & 1, i & 2, i & 4);
    for (int k = 0; k < 3; ++k) {
      ASSERT_LE(static_cast<double>(n.lo[k]), lo[k]);
      ASSERT_GE(static_cast<double>(n.hi[k]), hi[k]);
      // Outward by at most one float ulp.
      ASSERT_GT(static_cast<double>(std::nextafter(n.lo[k], 1e30f)), lo[k]);
      ASSERT_LT(static_cast<double>(std::nextafter(n.hi[k], -1e30f)), hi[k]);
    }
    EXPECT_EQ(n.discontinuous(), bool(i & 1));
    EXPECT_EQ(n.split_u(), bool(i & 2));
    EXPECT_EQ(n.maybe_nan(), bool(i & 4));
    EXPECT_EQ(n.word & CacheNode::kChildMask, 0u);
  }
  Vec3<double> lo{std::nan(""), 1e300, -1e300}, hi{std::nan(""), 1e300, -1e300};
  CacheNode n = cache_node(lo, hi, false, false);
  EXPECT_TRUE(std::isinf(n.lo[0]) && n.lo[0] < 0);
  EXPECT_TRUE(std::isinf(n.hi[0]) && n.hi[0] > 0);
  EXPECT_EQ(n.lo[1], std::numeric_limits<float>::max());
  EXPECT_TRUE(std::isinf(n.hi[1]));
  EXPECT_TRUE(std::isinf(n.lo[2]));
  EXPECT_EQ(n.hi[2], -std::numeric_limits<float>::max());
}

TEST(Cache, TileOrdersVisitEveryPixelOnce) {
  for (RayOrder o : {RayOrder::kScanline, RayOrder::kMorton, RayOrder::kHilbert})
    for (auto [w, h] : {std::pair{32, 32}, {7, 5}, {1, 1}, {16, 3}, {33, 17}}) {
      std::vector<std::pair<int, int>> order;
      tile_order(o, w, h, order);
      std::set<std::pair<int, int>> seen(order.begin(), order.end());
      EXPECT_EQ(order.size(), static_cast<std::size_t>(w * h));
      EXPECT_EQ(seen.size(), order.size());
      for (auto [x, y] : order) EXPECT_TRUE(x >= 0 && x < w && y >= 0 && y < h);
    }
  // The Hilbert curve moves to a neighbour at every step (a full square).
  std::vector<std::pair<int, int>> order;
  tile_order(RayOrder::kHilbert, 16, 16, order);
  for (std::size_t i = 1; i < order.size(); ++i)
    EXPECT_EQ(std::abs(order[i].first - order[i - 1].first) +
                  std::abs(order[i].second - order[i - 1].second),
              1);
  tile_order(RayOrder::kMorton, 4, 4, order);
  EXPECT_EQ(order[1], (std::pair{1, 0}));
  EXPECT_EQ(order[2], (std::pair{0, 1}));
}

CacheNode leaf(float z) {
  Vec3<double> lo{0, 0, z}, hi{1, 1, z};
  return cache_node(lo, hi, false, true);
}

/// A chain root -> a -> b -> ... of `depth` blocks under one root.
std::vector<std::uint32_t> chain(BoxCache& c, std::uint32_t root, int depth) {
  std::vector<std::uint32_t> hs{root};
  for (int i = 0; i < depth; ++i) {
    c.make_room();
    std::uint32_t f = c.attach(hs.back(), leaf(float(i)), leaf(float(-i)));
    if (f == BoxCache::kNone) break;
    hs.push_back(f);
  }
  return hs;
}

TEST(Cache, PoolStaysWithinBudgetAndEvicts) {
  for (CachePolicy p : {CachePolicy::kPaper, CachePolicy::kClock}) {
    BoxCache c(10 * BoxCache::kBlockBytes + 30, p);  // 10 blocks
    ASSERT_TRUE(c.enabled());
    std::uint32_t root = c.make_root(leaf(0));
    ASSERT_NE(root, BoxCache::kNone);
    for (int ray = 0; ray < 50; ++ray) {
      c.begin_ray();
      // Each ray walks down 6 blocks of its own: 7 with the root is more
      // than half the pool, so rays keep evicting each other.
      std::uint32_t h = root;
      for (int i = 0; i < 6; ++i) {
        std::uint32_t f = c.children(h);
        if (f == BoxCache::kNone) {
          c.make_room();
          ASSERT_TRUE(c.live(h));  // the current ray's path is never evicted
          f = c.attach(h, leaf(float(ray)), leaf(float(i)));
        }
        if (f == BoxCache::kNone) {
          // Both policies keep the previous ray's blocks too: when the two
          // rays do not fit together, this one goes on uncached.
          break;
        }
        h = f + ((ray >> (i % 3)) & 1);  // 8 different paths, in turn
      }
      EXPECT_LE(c.bytes(), 10 * BoxCache::kBlockBytes);
    }
    EXPECT_LE(c.peak_bytes(), 10 * BoxCache::kBlockBytes);
    EXPECT_EQ(c.peak_bytes(), 10 * BoxCache::kBlockBytes);
    EXPECT_GT(c.stats().evictions, 0u);
    EXPECT_GT(c.stats().sweeps, 0u);
  }
}

TEST(Cache, PaperPolicyKeepsThePreviousRayAndDropsTheRest) {
  BoxCache c(8 * BoxCache::kBlockBytes, CachePolicy::kPaper);
  std::uint32_t root = c.make_root(leaf(0));
  c.begin_ray();
  auto first = chain(c, root, 3);  // ray 1: root + 3 blocks
  ASSERT_EQ(first.size(), 4u);
  c.begin_ray();  // ray 2 touches nothing below the root
  c.begin_ray();
  // Ray 3 goes through ray 1's first block and grows a chain of its own from
  // there until the pool overflows: the previous ray (2) touched nothing, so
  // all of ray 1's blocks but the one ray 3 stands on go; ray 3's stay.
  std::uint32_t h = first[1] + 1;  // a node in ray 1's first block
  ASSERT_NE(c.children(first[0]), BoxCache::kNone);
  std::vector<std::uint32_t> mine;
  for (int i = 0; i < 6; ++i) {
    bool evicted = c.make_room();
    if (evicted) {
      EXPECT_TRUE(c.live(h));  // on this ray's path: kept
      EXPECT_FALSE(c.live(first[3]));
    }
    std::uint32_t f = c.attach(h, leaf(1), leaf(2));
    ASSERT_NE(f, BoxCache::kNone);
    mine.push_back(f);
    h = f;
  }
  EXPECT_GT(c.stats().evictions, 0u);
  for (std::uint32_t m : mine) EXPECT_TRUE(c.live(m));
}

TEST(Cache, ZeroBudgetIsNoCache) {
  BoxCache c(0, CachePolicy::kClock);
  EXPECT_FALSE(c.enabled());
  EXPECT_EQ(c.make_root(leaf(0)), BoxCache::kNone);
  BoxCache u(-1, CachePolicy::kClock);
  EXPECT_TRUE(u.enabled());
}

shading::CompiledShader compile(const char* src) {
  lang::Diagnostics d;
  auto s = shading::compile_shader("t.sl", src, lang::stock_library(), d);
  EXPECT_TRUE(s) << d.to_string();
  return s ? *s : shading::CompiledShader{};
}

TEST(Cache, IntersectorHitsAreIdenticalWithAnyCache) {
  // A wave with a discontinuous step (walls), rays in rows: every hit (t, u,
  // v, flags) equals the uncached intersector's, bit for bit.
  auto sh = compile(
      "displacement w() { P += (0.05 * sin(20 * u) * cos(17 * v) + 0.03 * step(0.5, u)) * N; }");
  DisplacedSurface s;
  s.shader = &sh;
  Intersector plain(s);
  std::vector<Ray> rays;
  for (int j = 0; j < 24; ++j)
    for (int i = 0; i < 24; ++i) {
      Ray r;
      r.o = {-0.2 + 1.4 * i / 23.0, -0.2 + 1.4 * j / 23.0, 3};
      r.d = {0.1, 0.05, -1};
      r.footprint1 = 2e-3;
      rays.push_back(r);
    }
  std::vector<std::optional<Hit>> want;
  IntersectStats base;
  for (const Ray& r : rays) want.push_back(plain.closest(r, base));
  int hits = 0;
  for (const auto& w : want) hits += w.has_value();
  ASSERT_GT(hits, 200);
  for (CachePolicy p : {CachePolicy::kPaper, CachePolicy::kClock})
    for (long long limit : {56ll, 2000ll, 20000ll, 200000ll, -1ll}) {
      BoxCache cache(limit, p);
      Intersector it(s);
      it.set_cache(&cache);
      IntersectStats st;
      for (int pass = 0; pass < 2; ++pass)
        for (std::size_t i = 0; i < rays.size(); ++i) {
          auto h = it.closest(rays[i], st);
          ASSERT_EQ(h.has_value(), want[i].has_value()) << i;
          if (!h) continue;
          EXPECT_EQ(std::memcmp(&h->t, &want[i]->t, sizeof(double)), 0) << limit << " " << i;
          EXPECT_EQ(h->u, want[i]->u);
          EXPECT_EQ(h->v, want[i]->v);
          EXPECT_EQ(h->wall, want[i]->wall);
          EXPECT_EQ(h->refined, want[i]->refined);
        }
      // Same cells visited; the cache only changes how many were evaluated.
      EXPECT_EQ(st.cache_hits + st.cache_misses, 2 * (base.cache_hits + base.cache_misses));
      // Plus the cells the flat-cell rule evaluated again for their model.
      EXPECT_EQ(st.range_evals, st.cache_misses + st.flat_evals);
      if (limit >= 0) {
        EXPECT_LE(cache.peak_bytes(), static_cast<std::uint64_t>(limit));
      }
      if (limit == 2000) {
        EXPECT_GT(cache.stats().evictions, 0u) << "the budget did not bind";
      }
      if (limit < 0) {
        EXPECT_EQ(cache.stats().evictions, 0u);
        // Two passes cost less than one without the cache.
        EXPECT_LT(st.range_evals, base.range_evals);
      }
    }
}

scene::Scene wave_scene(int w, int h) {
  std::vector<scene::Error> errs;
  auto s = scene::parse_scene(R"({
    "camera": {"eye": [0.5, -1.1, 1.3], "look_at": [0.5, 0.5, 0.0], "up": [0, 0, 1],
               "fov_deg": 40, "width": 64, "height": 48},
    "render": {"tile": 16},
    "shaders": {"d": {"source": "displacement d() { P += (0.05 * sin(30 * u) * cos(27 * v) + 0.02 * step(0.6, v)) * N; }"}},
    "lights": [{"type": "distant", "from": [1, -1, 2], "to": [0, 0, 0]}, {"type": "ambient", "intensity": 0.1}],
    "objects": [{"shape": {"type": "patch", "P": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]},
                 "displacement": {"shader": "d"}},
                {"shape": {"type": "sphere", "radius": 0.15}, "transform": {"translate": [0.5, 0.5, 0.3]},
                 "displacement": {"shader": "d"}}]})",
                              "", errs);
  EXPECT_TRUE(s) << (errs.empty() ? "" : errs[0].to_string());
  s->camera.width = w;
  s->camera.height = h;
  return *s;
}

void expect_same(const Image& a, const Image& b, const std::string& what) {
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)), 0)
      << what;
}

TEST(Cache, NanHoleIsTheSameForEveryCacheSize) {
  // The may-be-NaN flag travels in the node word: a node attached, read back
  // or kept through evictions must keep it, or the NaN half of the surface
  // (a hole) would come back flat with the cache on.
  std::vector<scene::Error> errs;
  auto s = scene::load_scene(std::string(RELIEF_SOURCE_DIR) + "/scenes/stress/nan.json", errs);
  ASSERT_TRUE(s);
  s->render.shadows = false;
  s->render.cache_bytes = 0;
  s->camera.spp = 16;  // a pixel's samples share leaves: read back from the cache
  RenderOptions o;
  o.threads = 2;
  RenderStats st0;
  Image ref = render(*s, o, st0);
  int hits = 0, w = ref.width, h = ref.height;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) hits += ref.at(x, y)[3] > 0;
  ASSERT_GT(hits, 500);
  ASSERT_LT(hits, w * h / 4);  // the hole: without it the patch covers about a third
  for (const char* policy : {"paper", "clock"})
    for (long long limit : {512ll, 4096ll, 204800ll, -1ll}) {
      s->render.cache_bytes = limit;
      s->render.cache_policy = policy;
      RenderStats st;
      Image img = render(*s, o, st);
      EXPECT_GT(st.cache_hits, 0u);
      expect_same(ref, img, std::string(policy) + " " + std::to_string(limit));
    }
}

TEST(Cache, RenderIsBitIdenticalForEverySizePolicyAndOrder) {
  scene::Scene s = wave_scene(64, 48);
  s.render.cache_bytes = 0;
  RenderOptions o;
  o.threads = 2;
  RenderStats st0;
  Image ref = render(s, o, st0);
  int covered = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) covered += ref.at(x, y)[3] > 0;
  ASSERT_GT(covered, 600);
  EXPECT_EQ(st0.cache_hits, 0u);
  EXPECT_EQ(st0.cache_peak_bytes, 0u);
  for (const char* policy : {"paper", "clock"})
    for (const char* order : {"scanline", "morton", "hilbert"})
      for (long long limit : {512ll, 4096ll, 20480ll, 204800ll, 2097152ll, -1ll}) {
        s.render.cache_bytes = limit;
        s.render.cache_policy = policy;
        s.render.ray_order = order;
        RenderStats st;
        Image img = render(s, o, st);
        std::string what = std::string(policy) + " " + order + " " + std::to_string(limit);
        expect_same(ref, img, what);
        EXPECT_EQ(st.cache_limit_bytes, limit);
        if (limit >= 0) {
          EXPECT_LE(st.cache_peak_bytes, static_cast<std::uint64_t>(limit)) << what;
        }
        EXPECT_GT(st.cache_hits, 0u) << what;
        EXPECT_EQ(st.cache_evals_saved, st.cache_hits);
        EXPECT_EQ(st.cache_hits + st.cache_misses, st0.cache_misses) << what;
        if (limit == 4096) {
          EXPECT_GT(st.cache_evictions, 0u) << what;
        }
        if (limit < 0) {
          EXPECT_EQ(st.cache_evictions, 0u) << what;
        }
      }
}

TEST(CacheConcurrency, TwoThreadsPrivateCachesOneSurface) {
  // Two std::threads share one compiled shader and surface (read only), each
  // with its own intersector and a small private pool that evicts all the
  // time: each gets exactly the uncached hits. No TBB here, so that
  // ThreadSanitizer sees every synchronization (see docs/cache.md).
  auto sh = compile("displacement w() { P += (0.05 * sin(20 * u) * cos(17 * v)) * N; }");
  DisplacedSurface s;
  s.shader = &sh;
  std::vector<Ray> rays;
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 20; ++i) {
      Ray r;
      r.o = {-0.1 + 1.2 * i / 19.0, -0.1 + 1.2 * j / 19.0, 3};
      r.d = {0.1, 0.05, -1};
      r.footprint1 = 2e-3;
      rays.push_back(r);
    }
  std::vector<std::optional<Hit>> want;
  {
    Intersector plain(s);
    IntersectStats st;
    for (const Ray& r : rays) want.push_back(plain.closest(r, st));
  }
  std::vector<std::optional<Hit>> got[2];
  std::uint64_t evictions[2] = {0, 0}, peak[2] = {0, 0};
  auto work = [&](int k) {
    BoxCache cache(2048, k == 0 ? CachePolicy::kClock : CachePolicy::kPaper);
    Intersector it(s);
    it.set_cache(&cache);
    IntersectStats st;
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i = 0; i < rays.size(); ++i) {
        // The two threads walk the rays in opposite directions.
        std::size_t q = k == 0 ? i : rays.size() - 1 - i;
        auto h = it.closest(rays[q], st);
        if (pass == 1) got[k].push_back(h);
      }
    evictions[k] = cache.stats().evictions;
    peak[k] = cache.peak_bytes();
  };
  std::thread a(work, 0), b(work, 1);
  a.join();
  b.join();
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(got[k].size(), rays.size());
    EXPECT_GT(evictions[k], 0u);
    EXPECT_LE(peak[k], 2048u);
    for (std::size_t i = 0; i < rays.size(); ++i) {
      std::size_t q = k == 0 ? i : rays.size() - 1 - i;
      ASSERT_EQ(got[k][i].has_value(), want[q].has_value()) << k << " " << q;
      if (want[q]) {
        EXPECT_EQ(got[k][i]->t, want[q]->t);
        EXPECT_EQ(got[k][i]->u, want[q]->u);
        EXPECT_EQ(got[k][i]->v, want[q]->v);
      }
    }
  }
}

TEST(CacheConcurrency, TwoThreadsWithPrivateCachesUnderEviction) {
  // Two render threads, each with its private pool, evicting all the time
  // (4 KB split in two) and a roomy cache, over several render() calls of one
  // Renderer (the farm worker's use): identical to the uncached image. The
  // ThreadSanitizer build (RELIEF_SANITIZE=thread) runs this test.
  scene::Scene s = wave_scene(48, 40);
  s.render.cache_bytes = 0;
  RenderOptions o;
  o.threads = 2;
  RenderStats st0;
  Image ref = render(s, o, st0);
  for (long long limit : {4096ll, -1ll}) {
    s.render.cache_bytes = limit;
    Renderer r(s, o);
    for (int call = 0; call < 3; ++call) {
      RenderStats st;
      Image img = r.render(std::nullopt, st);
      expect_same(ref, img, "call " + std::to_string(call));
      if (limit > 0) {
        EXPECT_LE(st.cache_peak_bytes, static_cast<std::uint64_t>(limit));
        EXPECT_GT(st.cache_evictions, 0u);
      }
      EXPECT_GT(st.cache_hits, 0u);
    }
  }
}

}  // namespace
}  // namespace relief::render
