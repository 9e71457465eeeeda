// Texture files for texture(): reading them with OpenImageIO (TIFF, EXR,
// PNG and whatever else it reads; 8/16-bit, half, float; tiled or not) into
// a texture::TextureMap, a process-wide cache so that each file's pyramids
// are built once per worker, and the resolvers a scene's compilation binds
// texture() names with: local files against the scene's folder, or a farm
// job's blobs by hash.
#pragma once

#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "proto/scene.h"
#include "shaders/range/texture_bounds.h"

namespace relief::render {

/// Past these a texture file is refused, not read.
struct TextureLimits {
  int max_side = 32768;
  std::uint64_t max_values = 1ull << 28;  ///< width * height * channels (1 GiB of floats)
  std::uint64_t max_file_bytes = 1ull << 30;
};

/// Reads `path` (named `name` in messages) as float texels: every channel,
/// the first subimage, mip level 0. Throws std::runtime_error naming the
/// file: unreadable, over a limit, or holding a NaN or infinite texel.
std::shared_ptr<const texture::TextureMap> load_texture_file(const std::string& path,
                                                             const std::string& name,
                                                             const TextureLimits& limits = {});

/// Built maps by file (path, size and modification time, so an edited file
/// is read again), least recently used first out past a byte budget. Thread
/// safe; a map stays alive while a tape holds it.
class TextureCache {
 public:
  explicit TextureCache(std::uint64_t budget_bytes = 4ull << 30) : budget_(budget_bytes) {}
  std::shared_ptr<const texture::TextureMap> get(const std::string& path, const std::string& name);
  /// The worker's and the CLI's cache.
  static TextureCache& process();
  std::uint64_t loads() const;

 private:
  struct Entry {
    std::string key;
    std::shared_ptr<const texture::TextureMap> map;
  };
  mutable std::mutex mu_;
  std::list<Entry> lru_;  ///< most recent first
  std::unordered_map<std::string, std::list<Entry>::iterator> by_key_;
  std::uint64_t budget_, bytes_ = 0, loads_ = 0;
};

/// Names resolve against scene.base_dir (an absolute name as it is); the
/// scene's "textures" entry supplies the default wrap mode.
scene::TextureResolver file_texture_resolver(const scene::Scene& s,
                                             TextureCache& cache = TextureCache::process());
/// A farm job: a name must be listed in scene.textures with a blob, and
/// `blob_path` gives the file that holds the blob (it throws when the blob
/// cannot be had).
scene::TextureResolver blob_texture_resolver(
    const scene::Scene& s, std::function<std::string(const std::string& sha256)> blob_path,
    TextureCache& cache = TextureCache::process());

}  // namespace relief::render
