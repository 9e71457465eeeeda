// The bounding-box cache (docs/cache.md): a tree of cell
// boxes per displaced object, per render thread, in a pool of compact nodes
// with a byte budget and an eviction policy.
//
// A node is 28 bytes: the cell's box as 6 floats rounded outward from the
// double range bound, and one 32-bit word that holds the index of its block
// of children and four flags (discontinuous, split in u, referenced, may be
// NaN). Our traversal splits one parameter per level
// (the one whose affine coefficients widen the box most, docs/render.md),
// so a block holds the 2 children of a split, not the paper's 4; two levels
// of this tree are one level of the paper's quadtree. Blocks are 56 bytes and
// are the unit of allocation and eviction.
//
// The traversal always uses the float box and the node's flags, also on a
// miss and with no cache at all (cache_node() below), so a render is
// bit-identical for any cache size and policy.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "shaders/range/vec3.h"

namespace relief::render {

enum class CachePolicy {
  kPaper,  ///< on overflow, drop everything but the previous and current ray's blocks
  /// Keeps the previous and current ray's blocks too; reference bits swept
  /// over the tree, unreferenced then the deepest blocks go, until half the
  /// pool is free; near-leaf cells are not admitted (admit_leaves()).
  kClock,
};
enum class RayOrder { kScanline, kMorton, kHilbert };

bool parse_cache_policy(const std::string& s, CachePolicy& p);
bool parse_ray_order(const std::string& s, RayOrder& o);

/// The pixels of a w x h tile in the order its rays are traced: rows, or a
/// Morton (Z) or Hilbert curve over the enclosing power-of-two square, the
/// points outside the tile skipped. Each pixel exactly once.
void tile_order(RayOrder order, int w, int h, std::vector<std::pair<int, int>>& out);

/// One cached cell: 28 bytes.
struct CacheNode {
  float lo[3], hi[3];
  /// bit 31: the box's discontinuity flag; bit 30: the cell splits in u;
  /// bit 29: referenced since the last sweep (meaningful in a block's first
  /// node: the block's bit); bit 28: the shader may be NaN in the cell;
  /// bits 0..27: child block index + 1 (0: none).
  std::uint32_t word;

  static constexpr std::uint32_t kDiscontinuous = 1u << 31;
  static constexpr std::uint32_t kSplitU = 1u << 30;
  static constexpr std::uint32_t kReferenced = 1u << 29;
  static constexpr std::uint32_t kMaybeNaN = 1u << 28;
  static constexpr std::uint32_t kChildMask = (1u << 28) - 1;
  bool discontinuous() const { return word & kDiscontinuous; }
  bool split_u() const { return word & kSplitU; }
  bool maybe_nan() const { return word & kMaybeNaN; }
};
static_assert(sizeof(CacheNode) == 28, "a cache node is 28 bytes");

/// A cell's node from its double bound: each end rounded outward to float
/// (NaN widens to the whole line), with the flags; no children.
CacheNode cache_node(const Vec3<double>& lo, const Vec3<double>& hi, bool discontinuous,
                     bool split_u, bool maybe_nan = false);

struct CacheStats {
  std::uint64_t hits = 0;       ///< cell boxes read from the cache
  std::uint64_t misses = 0;     ///< cell boxes evaluated by the traversal
  std::uint64_t evictions = 0;  ///< nodes dropped
  std::uint64_t sweeps = 0;     ///< eviction passes
};

/// One render thread's pool: the trees of all its objects. Not thread-safe:
/// each thread owns its own.
class BoxCache {
 public:
  static constexpr std::uint32_t kNone = 0xffffffffu;
  static constexpr std::size_t kBlockBytes = 2 * sizeof(CacheNode);

  /// limit_bytes < 0: unlimited; 0: no cache (every call below is a no-op).
  BoxCache(long long limit_bytes, CachePolicy policy);

  bool enabled() const { return capacity_ > 0; }
  long long limit_bytes() const { return limit_; }
  std::uint64_t bytes() const { return static_cast<std::uint64_t>(used_) * kBlockBytes; }
  std::uint64_t peak_bytes() const { return static_cast<std::uint64_t>(peak_) * kBlockBytes; }
  CacheStats& stats() { return stats_; }

  /// Starts a ray: the blocks the last ray touched become "the previous ray".
  void begin_ray();
  /// A root for a new object tree (a block of its own, never evicted); kNone
  /// when the pool has no room.
  std::uint32_t make_root(const CacheNode& n);
  const CacheNode& node(std::uint32_t h) const { return blocks_[h >> 1].n[h & 1]; }
  /// The handle of the first of h's two children (the second is +1), marking
  /// their block used by this ray; kNone if they are not cached.
  std::uint32_t children(std::uint32_t h);
  /// Makes room for one block, evicting if the pool is full. Returns true if
  /// it evicted: handles the caller holds may be dead then (see live()).
  bool make_room();
  /// False once the block holding h was evicted (valid until the next
  /// allocation after make_room()).
  bool live(std::uint32_t h) const;
  /// Admission: the children of a cell whose box is within this many leaf
  /// sizes (tolerance_px footprints) are not stored. 2 for a bounded kClock
  /// pool, 0 (store everything) for kPaper and an unlimited pool. Caching
  /// decisions never change an image: they only decide what is evaluated.
  double admit_leaves() const { return admit_leaves_; }
  /// Stores h's two children in a free block (call make_room() first); kNone
  /// if the pool is still full.
  std::uint32_t attach(std::uint32_t h, const CacheNode& a, const CacheNode& b);

 private:
  struct Block {
    CacheNode n[2];
  };
  std::uint32_t alloc();
  void release_subtree(std::uint32_t block);
  /// One eviction pass: protect the recent rays' blocks, then drop.
  void evict();
  /// keep_ := the blocks the current and the previous ray touched, sorted.
  void protect_recent_blocks();
  /// kClock: the depth past which referenced blocks go, so that with the
  /// unreferenced ones about half the pool is freed.
  long long clock_cut();
  /// Drops every unprotected block (kClock: unreferenced, or referenced and
  /// deeper than `cut`) with its subtree, and clears the reference bits of
  /// the blocks that stay.
  void drop_blocks(long long cut);
  bool is_protected(std::uint32_t block) const;

  long long limit_;
  CachePolicy policy_;
  std::uint32_t capacity_ = 0;  ///< blocks
  std::uint32_t used_ = 0, peak_ = 0;
  double admit_leaves_ = 0.0;
  std::vector<Block> blocks_;
  std::uint32_t free_head_ = kNone;  ///< free list through the blocks' first words
  std::vector<std::uint32_t> roots_;
  std::vector<std::uint32_t> cur_, prev_;  ///< blocks touched by this ray and the last
  std::vector<std::uint32_t> keep_;        ///< scratch: sorted protected blocks
  std::vector<std::pair<std::uint32_t, std::uint32_t>> walk_;  ///< scratch: (block, depth)
  std::vector<std::uint64_t> depth_count_;                     ///< scratch: the sweep's histogram
  CacheStats stats_;
};

}  // namespace relief::render
