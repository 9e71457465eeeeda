// terrain_gen: writes the terrain scene's textures, deterministically (the
// same bytes on every machine): a 16-bit height map (fBm of value noise on an
// integer hash, TIFF) and an 8-bit colour map banded by height (PNG).
//   terrain_gen OUTDIR [--size N] [--color-size M]
// writes OUTDIR/terrain_height.tif (N x N, default 2048) and
// OUTDIR/terrain_color.png (M x M, default 512).
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace {

std::uint32_t hash2(std::int64_t x, std::int64_t y, std::uint32_t seed) {
  std::uint64_t h =
      static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
      (static_cast<std::uint64_t>(y) + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full ^ seed;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return static_cast<std::uint32_t>(h >> 32);
}

/// Periodic value noise on a lattice of `period` cells, smooth (quintic).
double value_noise(double x, double y, int period, std::uint32_t seed) {
  double fx = std::floor(x), fy = std::floor(y);
  auto at = [&](double i, double j) {
    auto m = [&](double k) {
      return static_cast<std::int64_t>(std::fmod(std::fmod(k, period) + period, period));
    };
    return hash2(m(i), m(j), seed) / 4294967296.0;
  };
  double tx = x - fx, ty = y - fy;
  auto q = [](double t) { return t * t * t * (t * (t * 6 - 15) + 10); };
  double a = at(fx, fy), b = at(fx + 1, fy), c = at(fx, fy + 1), d = at(fx + 1, fy + 1);
  double sx = q(tx), sy = q(ty);
  return (a + (b - a) * sx) * (1 - sy) + (c + (d - c) * sx) * sy;
}

double height(double s, double t) {
  double h = 0, amp = 0.5, norm = 0;
  int period = 4;
  for (int o = 0; o < 9; ++o) {
    h += amp * value_noise(s * period, t * period, period, 17u + o);
    norm += amp;
    amp *= 0.5;
    period *= 2;
  }
  h /= norm;
  // Ridges and a valley floor: more relief than plain fBm.
  double r = 1.0 - std::fabs(2.0 * h - 1.0);
  return std::clamp(0.65 * h + 0.45 * r * r - 0.1, 0.0, 1.0);
}

bool write(const std::string& path, int w, int h, int ch, OIIO::TypeDesc type, const void* data) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) return false;
  OIIO::ImageSpec spec(w, h, ch, type);
  // A fixed time stamp: the TIFF writer stamps the current time otherwise,
  // and the bytes (the blob's hash) must not depend on when they were made.
  spec.attribute("DateTime", "2026:01:01 00:00:00");
  if (!out->open(path, spec) || !out->write_image(type, data)) {
    std::fprintf(stderr, "terrain_gen: %s: %s\n", path.c_str(), out->geterror().c_str());
    return false;
  }
  return out->close();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: terrain_gen OUTDIR [--size N] [--color-size M]\n");
    return 2;
  }
  std::string dir = argv[1];
  int n = 2048, m = 512;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--size") n = std::atoi(argv[i + 1]);
    if (a == "--color-size") m = std::atoi(argv[i + 1]);
  }
  if (n < 2 || n > 16384 || m < 2 || m > 16384) {
    std::fprintf(stderr, "terrain_gen: sizes must be in [2, 16384]\n");
    return 2;
  }
  std::filesystem::create_directories(dir);
  std::vector<std::uint16_t> hp(static_cast<std::size_t>(n) * n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      hp[static_cast<std::size_t>(j) * n + i] =
          static_cast<std::uint16_t>(std::lround(height((i + 0.5) / n, (j + 0.5) / n) * 65535.0));
  std::vector<std::uint8_t> cp(static_cast<std::size_t>(m) * m * 3);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      double h = height((i + 0.5) / m, (j + 0.5) / m);
      // grass, rock, snow by height, with a little noise in the bands
      double jitter = 0.05 * (value_noise(i * 0.25, j * 0.25, m, 99u) - 0.5);
      double x = h + jitter;
      double r, g, b;
      if (x < 0.35) {
        r = 0.22, g = 0.45, b = 0.18;
      } else if (x < 0.62) {
        r = 0.45, g = 0.40, b = 0.33;
      } else {
        r = 0.92, g = 0.93, b = 0.95;
      }
      std::size_t o = (static_cast<std::size_t>(j) * m + i) * 3;
      cp[o] = static_cast<std::uint8_t>(std::lround(r * 255));
      cp[o + 1] = static_cast<std::uint8_t>(std::lround(g * 255));
      cp[o + 2] = static_cast<std::uint8_t>(std::lround(b * 255));
    }
  if (!write(dir + "/terrain_height.tif", n, n, 1, OIIO::TypeDesc::UINT16, hp.data())) return 1;
  if (!write(dir + "/terrain_color.png", m, m, 3, OIIO::TypeDesc::UINT8, cp.data())) return 1;
  std::printf("wrote %s/terrain_height.tif (%d x %d, 16-bit) and %s/terrain_color.png (%d x %d)\n",
              dir.c_str(), n, n, dir.c_str(), m, m);
  return 0;
}
