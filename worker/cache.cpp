// The box cache (cache.h): ray orders, the node encoding, and the pool's
// allocation and eviction.
#include "worker/cache.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "shaders/range/fp.h"

namespace relief::render {

bool parse_cache_policy(const std::string& s, CachePolicy& p) {
  if (s == "paper") {
    p = CachePolicy::kPaper;
  } else if (s == "clock") {
    p = CachePolicy::kClock;
  } else {
    return false;
  }
  return true;
}

bool parse_ray_order(const std::string& s, RayOrder& o) {
  if (s == "scanline") {
    o = RayOrder::kScanline;
  } else if (s == "morton") {
    o = RayOrder::kMorton;
  } else if (s == "hilbert") {
    o = RayOrder::kHilbert;
  } else {
    return false;
  }
  return true;
}

void tile_order(RayOrder order, int w, int h, std::vector<std::pair<int, int>>& out) {
  out.clear();
  out.reserve(static_cast<std::size_t>(w) * h);
  if (order == RayOrder::kScanline) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) out.push_back({x, y});
    return;
  }
  int n = 1;
  while (n < w || n < h) n *= 2;
  std::uint64_t cells = static_cast<std::uint64_t>(n) * n;
  for (std::uint64_t i = 0; i < cells; ++i) {
    int x = 0, y = 0;
    if (order == RayOrder::kMorton) {
      for (int b = 0; (1 << b) < n; ++b) {
        x |= static_cast<int>((i >> (2 * b)) & 1) << b;
        y |= static_cast<int>((i >> (2 * b + 1)) & 1) << b;
      }
    } else {
      // Hilbert: index to (x, y), the classic rotate-and-flip walk.
      std::uint64_t t = i;
      for (int s = 1; s < n; s *= 2) {
        int rx = static_cast<int>((t / 2) & 1);
        int ry = static_cast<int>((t ^ static_cast<std::uint64_t>(rx)) & 1);
        if (ry == 0) {
          if (rx == 1) {
            x = s - 1 - x;
            y = s - 1 - y;
          }
          std::swap(x, y);
        }
        x += s * rx;
        y += s * ry;
        t /= 4;
      }
    }
    if (x < w && y < h) out.push_back({x, y});
  }
}

CacheNode cache_node(const Vec3<double>& lo, const Vec3<double>& hi, bool discontinuous,
                     bool split_u, bool maybe_nan) {
  CacheNode n;
  for (int k = 0; k < 3; ++k) {
    n.lo[k] = fp::to_float_down(lo[k]);
    n.hi[k] = fp::to_float_up(hi[k]);
  }
  n.word = (discontinuous ? CacheNode::kDiscontinuous : 0u) | (split_u ? CacheNode::kSplitU : 0u) |
           (maybe_nan ? CacheNode::kMaybeNaN : 0u);
  return n;
}

BoxCache::BoxCache(long long limit_bytes, CachePolicy policy)
    : limit_(limit_bytes), policy_(policy) {
  if (limit_bytes < 0) {
    capacity_ = CacheNode::kChildMask - 1;
  } else {
    capacity_ = static_cast<std::uint32_t>(std::min<long long>(
        limit_bytes / static_cast<long long>(kBlockBytes), CacheNode::kChildMask - 1));
    if (policy == CachePolicy::kClock) admit_leaves_ = 2.0;
  }
}

void BoxCache::begin_ray() {
  prev_.swap(cur_);
  cur_.clear();
}

std::uint32_t BoxCache::alloc() {
  std::uint32_t b;
  if (free_head_ != kNone) {
    b = free_head_;
    free_head_ = blocks_[b].n[0].word;
  } else if (blocks_.size() < capacity_) {
    // A finite pool is reserved once, at its budget: growth never overshoots it.
    if (limit_ >= 0 && blocks_.capacity() < capacity_) blocks_.reserve(capacity_);
    b = static_cast<std::uint32_t>(blocks_.size());
    blocks_.emplace_back();
  } else {
    return kNone;
  }
  peak_ = std::max(peak_, ++used_);
  return b;
}

std::uint32_t BoxCache::make_root(const CacheNode& n) {
  if (!enabled()) return kNone;
  make_room();
  std::uint32_t b = alloc();
  if (b == kNone) return kNone;
  blocks_[b].n[0] = n;
  blocks_[b].n[0].word &= ~(CacheNode::kChildMask | CacheNode::kReferenced);
  blocks_[b].n[1] = CacheNode{{0, 0, 0}, {0, 0, 0}, 0};
  roots_.push_back(b);
  return 2 * b;
}

std::uint32_t BoxCache::children(std::uint32_t h) {
  std::uint32_t c = node(h).word & CacheNode::kChildMask;
  if (c == 0) return kNone;
  --c;
  blocks_[c].n[0].word |= CacheNode::kReferenced;
  cur_.push_back(c);
  return 2 * c;
}

bool BoxCache::make_room() {
  if (!enabled() || free_head_ != kNone || blocks_.size() < capacity_) return false;
  evict();
  return true;
}

bool BoxCache::live(std::uint32_t h) const {
  return h != kNone && !std::isnan(blocks_[h >> 1].n[1].lo[0]);
}

std::uint32_t BoxCache::attach(std::uint32_t h, const CacheNode& a, const CacheNode& b) {
  std::uint32_t blk = alloc();
  if (blk == kNone) return kNone;
  Block& k = blocks_[blk];
  k.n[0] = a;
  k.n[1] = b;
  k.n[0].word = (a.word & ~CacheNode::kChildMask) | CacheNode::kReferenced;
  k.n[1].word = b.word & ~(CacheNode::kChildMask | CacheNode::kReferenced);
  CacheNode& p = blocks_[h >> 1].n[h & 1];
  p.word = (p.word & ~CacheNode::kChildMask) | (blk + 1);
  cur_.push_back(blk);
  return 2 * blk;
}

void BoxCache::release_subtree(std::uint32_t block) {
  std::size_t base = walk_.size();
  walk_.push_back({block, 0});
  while (walk_.size() > base) {
    std::uint32_t b = walk_.back().first;
    walk_.pop_back();
    for (int s = 0; s < 2; ++s) {
      std::uint32_t c = blocks_[b].n[s].word & CacheNode::kChildMask;
      if (c) walk_.push_back({c - 1, 0});
    }
    blocks_[b].n[0].word = free_head_;
    blocks_[b].n[1].lo[0] = std::numeric_limits<float>::quiet_NaN();  // dead: see live()
    free_head_ = b;
    --used_;
    stats_.evictions += 2;
  }
}

bool BoxCache::is_protected(std::uint32_t block) const {
  return std::binary_search(keep_.begin(), keep_.end(), block);
}

void BoxCache::evict() {
  ++stats_.sweeps;
  protect_recent_blocks();
  drop_blocks(policy_ == CachePolicy::kClock ? clock_cut() : 0);
}

void BoxCache::protect_recent_blocks() {
  // The current ray's blocks are kept (its traversal stands on them), and
  // the previous ray's (the paper's policy; the next ray mostly retraces
  // it). Both sets are closed under ancestors: a ray reaches a block only
  // through its parent.
  keep_.assign(cur_.begin(), cur_.end());
  keep_.insert(keep_.end(), prev_.begin(), prev_.end());
  std::sort(keep_.begin(), keep_.end());
  keep_.erase(std::unique(keep_.begin(), keep_.end()), keep_.end());
}

long long BoxCache::clock_cut() {
  // Blocks not referenced since the last sweep go, then the deepest
  // referenced ones, until half the pool is free (so that sweeps, each
  // O(pool), are amortized over many allocations). Unreferenced, deeper
  // than D and unprotected are each inherited by a block's descendants, so
  // dropping a block with its subtree drops only blocks that qualify.
  std::uint32_t deepest = 0;
  std::uint64_t unreferenced = 0;
  depth_count_.clear();
  walk_.clear();
  for (std::uint32_t r : roots_) walk_.push_back({r, 0});
  while (!walk_.empty()) {
    auto [b, d] = walk_.back();
    walk_.pop_back();
    for (int s = 0; s < 2; ++s) {
      std::uint32_t c = blocks_[b].n[s].word & CacheNode::kChildMask;
      if (!c) continue;
      --c;
      if (!is_protected(c)) {
        if (!(blocks_[c].n[0].word & CacheNode::kReferenced)) {
          ++unreferenced;
          continue;  // its subtree is unreferenced too
        }
        if (depth_count_.size() <= d + 1) depth_count_.resize(d + 2, 0);
        ++depth_count_[d + 1];
        deepest = std::max(deepest, d + 1);
      }
      walk_.push_back({c, d + 1});
    }
  }
  std::uint64_t target = used_ > capacity_ / 2 ? used_ - capacity_ / 2 : 1;
  long long cut = deepest;  // referenced blocks deeper than this go
  std::uint64_t freed = unreferenced;
  while (freed < target && cut > 0) {
    freed += depth_count_[cut];
    --cut;
  }
  return cut;
}

void BoxCache::drop_blocks(long long cut) {
  walk_.clear();
  for (std::uint32_t r : roots_) walk_.push_back({r, 0});
  while (!walk_.empty()) {
    auto [b, d] = walk_.back();
    walk_.pop_back();
    for (int s = 0; s < 2; ++s) {
      CacheNode& n = blocks_[b].n[s];
      std::uint32_t c = n.word & CacheNode::kChildMask;
      if (!c) continue;
      --c;
      bool drop = !is_protected(c);
      if (drop && policy_ == CachePolicy::kClock) {
        bool referenced = blocks_[c].n[0].word & CacheNode::kReferenced;
        drop = !referenced || static_cast<long long>(d + 1) > cut;
      }
      if (drop) {
        n.word &= ~CacheNode::kChildMask;
        std::size_t top = walk_.size();
        release_subtree(c);
        walk_.resize(top);
      } else {
        blocks_[c].n[0].word &= ~CacheNode::kReferenced;
        walk_.push_back({c, d + 1});
      }
    }
  }
}

}  // namespace relief::render
