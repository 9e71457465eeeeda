// Texture files through OpenImageIO: every format and pixel type the scene
// format promises (TIFF 8/16-bit and float, tiled TIFF, OpenEXR half and
// float, PNG 8/16-bit) reads back as the texels written, normalized; bad
// files are refused with their name; the cache builds a file once and again
// after it changes; the resolvers bind names as documented.
#include "worker/texture.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include <unistd.h>

namespace relief::render {
namespace {

namespace fs = std::filesystem;

std::string temp_dir() {
  fs::path d = fs::temp_directory_path() / ("relief-texture-test-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d.string();
}

/// A w x h x c image of values in [0, 1] written as `type` (tiled when
/// tile > 0); returns the floats written (as the file will hold them).
std::vector<float> write_image(const std::string& path, int w, int h, int c, OIIO::TypeDesc type,
                               int tile = 0) {
  std::vector<float> v(std::size_t(w) * h * c);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = float((i * 37 % 101) / 100.0);
  auto out = OIIO::ImageOutput::create(path);
  EXPECT_TRUE(out) << path;
  OIIO::ImageSpec spec(w, h, c, type);
  if (tile) {
    spec.tile_width = tile;
    spec.tile_height = tile;
  }
  EXPECT_TRUE(out->open(path, spec)) << out->geterror();
  EXPECT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, v.data())) << out->geterror();
  out->close();
  return v;
}

struct Format {
  const char* ext;
  OIIO::TypeDesc type;
  int tile;
  double tolerance;  ///< quantization of the type
};

TEST(TextureFile, EveryFormatReadsBack) {
  const std::string dir = temp_dir();
  const Format formats[] = {{"tif", OIIO::TypeDesc::UINT8, 0, 0.5 / 255},
                            {"tif", OIIO::TypeDesc::UINT16, 0, 0.5 / 65535},
                            {"tif", OIIO::TypeDesc::FLOAT, 0, 0},
                            {"tif", OIIO::TypeDesc::UINT16, 16, 0.5 / 65535},
                            {"exr", OIIO::TypeDesc::HALF, 0, 1e-3},
                            {"exr", OIIO::TypeDesc::FLOAT, 16, 0},
                            {"png", OIIO::TypeDesc::UINT8, 0, 0.5 / 255},
                            {"png", OIIO::TypeDesc::UINT16, 0, 0.5 / 65535}};
  int n = 0;
  for (const Format& f : formats) {
    std::string path = dir + "/img" + std::to_string(n++) + "." + f.ext;
    const int w = 37, h = 21, c = 3;
    auto v = write_image(path, w, h, c, f.type, f.tile);
    auto map = load_texture_file(path, path);
    ASSERT_EQ(map->width(), w);
    ASSERT_EQ(map->height(), h);
    ASSERT_EQ(map->channels(), c);
    texture::LookupOptions o;
    for (int j = 0; j < h; j += 5)
      for (int i = 0; i < w; i += 3)
        for (int ch = 0; ch < c; ++ch) {
          // The texel centre reads the texel itself.
          double got = map->sample(ch, (i + 0.5) / w, (j + 0.5) / h, o);
          EXPECT_NEAR(got, v[(std::size_t(j) * w + i) * c + ch], f.tolerance + 1e-7)
              << path << " " << i << "," << j << "," << ch;
        }
  }
  fs::remove_all(dir);
}

TEST(TextureFile, BadFilesAreRefusedWithTheirName) {
  const std::string dir = temp_dir();
  EXPECT_THROW(
      {
        try {
          load_texture_file(dir + "/none.tif", "textures/none.tif");
        } catch (const std::runtime_error& e) {
          EXPECT_NE(std::string(e.what()).find("textures/none.tif"), std::string::npos);
          throw;
        }
      },
      std::runtime_error);
  std::ofstream(dir + "/junk.tif") << "not an image";
  EXPECT_THROW(load_texture_file(dir + "/junk.tif", "junk"), std::runtime_error);
  // A NaN texel cannot be bounded.
  {
    std::vector<float> v = {0.0f, std::nanf(""), 1.0f, 2.0f};
    auto out = OIIO::ImageOutput::create(dir + "/nan.exr");
    OIIO::ImageSpec spec(2, 2, 1, OIIO::TypeDesc::FLOAT);
    ASSERT_TRUE(out->open(dir + "/nan.exr", spec));
    out->write_image(OIIO::TypeDesc::FLOAT, v.data());
    out->close();
  }
  EXPECT_THROW(load_texture_file(dir + "/nan.exr", "nan"), std::runtime_error);
  TextureLimits small;
  small.max_side = 10;
  write_image(dir + "/big.png", 11, 2, 1, OIIO::TypeDesc::UINT8);
  EXPECT_THROW(load_texture_file(dir + "/big.png", "big", small), std::runtime_error);
  fs::remove_all(dir);
}

TEST(TextureFile, CacheBuildsOnceAndAgainAfterAChange) {
  const std::string dir = temp_dir();
  TextureCache cache;
  write_image(dir + "/a.png", 8, 8, 1, OIIO::TypeDesc::UINT8);
  auto a = cache.get(dir + "/a.png", "a");
  auto b = cache.get(dir + "/a.png", "a");
  EXPECT_EQ(a.get(), b.get());
  EXPECT_EQ(cache.loads(), 1u);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  write_image(dir + "/a.png", 9, 8, 1, OIIO::TypeDesc::UINT8);
  auto c = cache.get(dir + "/a.png", "a");
  EXPECT_EQ(c->width(), 9);
  EXPECT_EQ(cache.loads(), 2u);
  fs::remove_all(dir);
}

TEST(TextureFile, ResolversBindNamesAndOptions) {
  const std::string dir = temp_dir();
  write_image(dir + "/t.png", 4, 4, 1, OIIO::TypeDesc::UINT8);
  scene::Scene s;
  s.base_dir = dir;
  s.textures["t.png"].wrap = "clamp";
  TextureCache cache;
  auto files = file_texture_resolver(s, cache);
  texture::Slot slot;
  std::string err;
  ASSERT_TRUE(files("t.png", slot, err)) << err;
  EXPECT_TRUE(slot.map);
  EXPECT_EQ(slot.options.swrap, texture::Wrap::kClamp);
  EXPECT_FALSE(files("missing.png", slot, err));
  EXPECT_NE(err.find("missing.png"), std::string::npos);
  // A farm job: only names listed with a blob, read from the blob's file.
  s.textures["t.png"].blob = std::string(64, 'a');
  auto blobs = blob_texture_resolver(
      s, [&](const std::string& sha) { return sha == std::string(64, 'a') ? dir + "/t.png" : ""; },
      cache);
  texture::Slot b;
  ASSERT_TRUE(blobs("t.png", b, err)) << err;
  EXPECT_TRUE(b.map);
  EXPECT_FALSE(blobs("other.png", b, err));
  EXPECT_NE(err.find("not shipped with the job"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace relief::render
