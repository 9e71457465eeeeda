// Texture files and their cache (see texture.h).
#include "worker/texture.h"

#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace relief::render {

std::shared_ptr<const texture::TextureMap> load_texture_file(const std::string& path,
                                                             const std::string& name,
                                                             const TextureLimits& limits) {
  std::error_code ec;
  auto size = std::filesystem::file_size(path, ec);
  if (ec) throw std::runtime_error("cannot read texture '" + name + "' (" + path + ")");
  if (size > limits.max_file_bytes) {
    throw std::runtime_error("texture '" + name + "' is over the limit of " +
                             std::to_string(limits.max_file_bytes) + " bytes");
  }
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    throw std::runtime_error("cannot read texture '" + name + "': " + OIIO::geterror());
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.depth != 1) {
    throw std::runtime_error("texture '" + name + "' is not a 2D image");
  }
  if (spec.width > limits.max_side || spec.height > limits.max_side ||
      std::uint64_t(spec.width) * spec.height * spec.nchannels > limits.max_values) {
    throw std::runtime_error("texture '" + name + "' (" + std::to_string(spec.width) + " x " +
                             std::to_string(spec.height) + " x " + std::to_string(spec.nchannels) +
                             ") is over the size limit");
  }
  texture::Image img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels;
  img.texels.resize(std::size_t(img.width) * img.height * img.channels);
  // Integer formats come normalized to [0, 1] (8-bit: /255, 16-bit:
  // /65535); half and float as they are.
  if (!in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::FLOAT, img.texels.data())) {
    throw std::runtime_error("cannot read texture '" + name + "': " + in->geterror());
  }
  in->close();
  try {
    return texture::TextureMap::build(std::move(img), name);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
}

std::shared_ptr<const texture::TextureMap> TextureCache::get(const std::string& path,
                                                             const std::string& name) {
  std::error_code ec;
  auto size = std::filesystem::file_size(path, ec);
  auto mtime = std::filesystem::last_write_time(path, ec);
  if (ec) throw std::runtime_error("cannot read texture '" + name + "' (" + path + ")");
  std::string key =
      path + "|" + std::to_string(size) + "|" + std::to_string(mtime.time_since_epoch().count());
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = by_key_.find(key);
    if (it != by_key_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second);
      return it->second->map;
    }
  }
  // Built outside the lock: two threads may both build a new file once.
  auto map = load_texture_file(path, name);
  std::lock_guard<std::mutex> lock(mu_);
  ++loads_;
  auto it = by_key_.find(key);
  if (it != by_key_.end()) return it->second->map;
  lru_.push_front(Entry{key, map});
  by_key_[key] = lru_.begin();
  bytes_ += map->bytes();
  while (bytes_ > budget_ && lru_.size() > 1) {
    bytes_ -= lru_.back().map->bytes();
    by_key_.erase(lru_.back().key);
    lru_.pop_back();
  }
  return map;
}

std::uint64_t TextureCache::loads() const {
  std::lock_guard<std::mutex> lock(mu_);
  return loads_;
}

TextureCache& TextureCache::process() {
  static TextureCache cache;
  return cache;
}

namespace {

using TextureRefs = std::map<std::string, scene::TextureRef>;

void apply_defaults(const TextureRefs& refs, const std::string& name, texture::Slot& slot) {
  auto it = refs.find(name);
  if (it == refs.end() || it->second.wrap.empty()) return;
  texture::Wrap w;
  if (texture::parse_wrap(it->second.wrap, w)) slot.options.swrap = slot.options.twrap = w;
}

}  // namespace

scene::TextureResolver file_texture_resolver(const scene::Scene& s, TextureCache& cache) {
  std::string base = s.base_dir.empty() ? "." : s.base_dir;
  // The scene's entries by value: the resolver travels with copies of the
  // scene.
  return [base, refs = s.textures, &cache](const std::string& name, texture::Slot& slot,
                                           std::string& error) {
    std::filesystem::path p(name);
    if (p.is_relative()) p = std::filesystem::path(base) / p;
    try {
      slot.map = cache.get(p.string(), name);
    } catch (const std::exception& e) {
      error = e.what();
      return false;
    }
    apply_defaults(refs, name, slot);
    return true;
  };
}

scene::TextureResolver blob_texture_resolver(
    const scene::Scene& s, std::function<std::string(const std::string& sha256)> blob_path,
    TextureCache& cache) {
  return [refs = s.textures, blob_path, &cache](const std::string& name, texture::Slot& slot,
                                                std::string& error) {
    auto it = refs.find(name);
    if (it == refs.end() || it->second.blob.empty()) {
      error = "not shipped with the job (relief submit uploads every texture a shader names)";
      return false;
    }
    try {
      slot.map = cache.get(blob_path(it->second.blob), name);
    } catch (const std::exception& e) {
      error = e.what();
      return false;
    }
    apply_defaults(refs, name, slot);
    return true;
  };
}

}  // namespace relief::render
