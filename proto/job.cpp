#include "proto/job.h"

#include <openssl/evp.h>
#include <openssl/sha.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

namespace relief::job {

using nlohmann::json;

std::optional<std::string> inline_scene(const std::string& json_text, const std::string& base_dir,
                                        std::vector<scene::Error>& errors,
                                        const scene::Limits& limits) {
  // Validate first with paths allowed: every error the user can fix is
  // reported against their own file.
  auto s = scene::parse_scene(json_text, base_dir, errors, limits);
  if (!s) return std::nullopt;
  json j = json::parse(json_text);
  std::set<std::string> used;
  for (const scene::Object& o : s->objects) {
    if (!o.displacement.shader.empty()) used.insert(o.displacement.shader);
    if (!o.surface.shader.empty()) used.insert(o.surface.shader);
  }
  json shaders = json::object();
  for (const std::string& name : used) {
    const scene::ShaderSource& src = s->shaders.at(name);
    shaders[name] = json{{"source", src.source}};
    if (!src.includes.empty()) shaders[name]["includes"] = src.includes;
  }
  if (shaders.empty()) {
    j.erase("shaders");
  } else {
    j["shaders"] = shaders;
  }
  std::string out = j.dump();
  // The shipped form must load as a farm job does (no paths).
  std::vector<scene::Error> again;
  if (!scene::parse_scene(out, "", again, limits)) {
    errors.insert(errors.end(), again.begin(), again.end());
    return std::nullopt;
  }
  return out;
}

std::optional<std::string> inline_scene_file(const std::string& path,
                                             std::vector<scene::Error>& errors,
                                             const scene::Limits& limits) {
  std::string text, dir;
  if (!scene::read_scene_file(path, text, dir, errors)) return std::nullopt;
  return inline_scene(text, dir, errors, limits);
}

std::string sha256_hex(std::string_view bytes) {
  // OpenSSL's, not a hand-written one: the content hash names every stored
  // spec, so it must be the reviewed implementation.
  unsigned char md[SHA256_DIGEST_LENGTH];
  unsigned int len = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), md, &len, EVP_sha256(), nullptr) != 1 ||
      len != SHA256_DIGEST_LENGTH)
    throw std::runtime_error("OpenSSL's SHA-256 failed");
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(2 * SHA256_DIGEST_LENGTH);
  for (unsigned char v : md) {
    out.push_back(hex[v >> 4]);
    out.push_back(hex[v & 15]);
  }
  return out;
}

std::uint64_t checksum(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::vector<TileRect> tile_grid(int width, int height, int tile) {
  std::vector<TileRect> out;
  if (width <= 0 || height <= 0 || tile <= 0) return out;
  int index = 0;
  for (int y = 0; y < height; y += tile)
    for (int x = 0; x < width; x += tile)
      out.push_back({index++, x, y, std::min(x + tile, width), std::min(y + tile, height)});
  return out;
}

static_assert(std::endian::native == std::endian::little,
              "the tile encoding copies floats as they lie in memory");

std::string encode_floats(const float* data, std::size_t count) {
  return std::string(reinterpret_cast<const char*>(data), count * sizeof(float));
}

bool decode_floats(std::string_view bytes, std::vector<float>& out) {
  if (bytes.size() % sizeof(float) != 0) return false;
  out.resize(bytes.size() / sizeof(float));
  if (!bytes.empty()) std::memcpy(out.data(), bytes.data(), bytes.size());
  return true;
}

}  // namespace relief::job
