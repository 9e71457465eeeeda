#include "proto/job.h"

#include <array>
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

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

namespace {

constexpr std::array<std::uint32_t, 64> kK = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

void sha256_block(std::array<std::uint32_t, 8>& h, const unsigned char* p) {
  std::uint32_t w[64];
  for (int i = 0; i < 16; ++i) {
    w[i] = (std::uint32_t(p[4 * i]) << 24) | (std::uint32_t(p[4 * i + 1]) << 16) |
           (std::uint32_t(p[4 * i + 2]) << 8) | std::uint32_t(p[4 * i + 3]);
  }
  for (int i = 16; i < 64; ++i) {
    std::uint32_t s0 = std::rotr(w[i - 15], 7) ^ std::rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    std::uint32_t s1 = std::rotr(w[i - 2], 17) ^ std::rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], k = h[7];
  for (int i = 0; i < 64; ++i) {
    std::uint32_t s1 = std::rotr(e, 6) ^ std::rotr(e, 11) ^ std::rotr(e, 25);
    std::uint32_t ch = (e & f) ^ (~e & g);
    std::uint32_t t1 = k + s1 + ch + kK[i] + w[i];
    std::uint32_t s0 = std::rotr(a, 2) ^ std::rotr(a, 13) ^ std::rotr(a, 22);
    std::uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
    std::uint32_t t2 = s0 + maj;
    k = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  h[0] += a;
  h[1] += b;
  h[2] += c;
  h[3] += d;
  h[4] += e;
  h[5] += f;
  h[6] += g;
  h[7] += k;
}

}  // namespace

std::string sha256_hex(std::string_view bytes) {
  std::array<std::uint32_t, 8> h = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                    0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  std::size_t n = bytes.size(), full = n / 64;
  for (std::size_t i = 0; i < full; ++i) sha256_block(h, p + 64 * i);
  unsigned char tail[128] = {};
  std::size_t rest = n - 64 * full;
  std::memcpy(tail, p + 64 * full, rest);
  tail[rest] = 0x80;
  std::size_t tail_len = rest + 1 + 8 <= 64 ? 64 : 128;
  std::uint64_t bits = static_cast<std::uint64_t>(n) * 8;
  for (int i = 0; i < 8; ++i) tail[tail_len - 1 - i] = static_cast<unsigned char>(bits >> (8 * i));
  sha256_block(h, tail);
  if (tail_len == 128) sha256_block(h, tail + 64);
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(64);
  for (std::uint32_t v : h) {
    for (int s = 28; s >= 0; s -= 4) out.push_back(hex[(v >> s) & 15]);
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
