// Job codecs shared by the CLI, the coordinator and the worker: the job's
// scene with every shader inline, content hashes, the tile grid, and the
// tile pixel encoding with its checksum.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "proto/scene.h"

namespace relief::job {

/// Reads a scene file and returns its JSON text with every shader the objects
/// use inlined as "source" (paths resolved against the scene file's folder)
/// and every unused shader dropped: what a farm job ships. The result is
/// validated as a farm job would be (no paths). Errors name JSON paths.
std::optional<std::string> inline_scene_file(const std::string& path,
                                             std::vector<scene::Error>& errors,
                                             const scene::Limits& limits = {});
/// The same for scene text already in memory, with `base_dir` for paths.
std::optional<std::string> inline_scene(const std::string& json_text, const std::string& base_dir,
                                        std::vector<scene::Error>& errors,
                                        const scene::Limits& limits = {});

/// SHA-256 of bytes, lower-case hex (64 characters).
std::string sha256_hex(std::string_view bytes);

/// FNV-1a 64 over bytes: the tile checksum (detects corruption in transit,
/// not tampering; the worker token covers that).
std::uint64_t checksum(std::string_view bytes);

struct TileRect {
  int index = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  ///< x1, y1 exclusive
};
/// Tiles of `tile` x `tile` pixels over a width x height image, row-major
/// from the top left; edge tiles are clipped.
std::vector<TileRect> tile_grid(int width, int height, int tile);

/// Float pixels as little-endian bytes, and back (false when the size is
/// not a whole number of floats).
std::string encode_floats(const float* data, std::size_t count);
bool decode_floats(std::string_view bytes, std::vector<float>& out);

}  // namespace relief::job
