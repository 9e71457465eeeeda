#include "proto/job.h"

#include "proto/scene_shaders.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

namespace relief::job {
namespace {

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  // 56 bytes: the padding spills into a second block.
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Checksum, DetectsOneBitFlip) {
  std::string a(4096, '\0');
  std::uint64_t c = checksum(a);
  a[1234] ^= 0x10;
  EXPECT_NE(checksum(a), c);
  EXPECT_EQ(checksum(""), 0xcbf29ce484222325ull);
}

TEST(TileGrid, CoversTheImageOnce) {
  auto tiles = tile_grid(100, 70, 32);
  ASSERT_EQ(tiles.size(), 4u * 3u);
  std::vector<int> cover(100 * 70, 0);
  for (const TileRect& t : tiles)
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x) ++cover[y * 100 + x];
  for (int c : cover) EXPECT_EQ(c, 1);
  EXPECT_EQ(tiles.back().x1, 100);
  EXPECT_EQ(tiles.back().y1, 70);
  EXPECT_TRUE(tile_grid(0, 10, 32).empty());
}

TEST(Floats, RoundTrip) {
  std::vector<float> v = {1.5f, -0.0f, 3e-38f, 7.0f};
  std::string b = encode_floats(v.data(), v.size());
  std::vector<float> w;
  ASSERT_TRUE(decode_floats(b, w));
  EXPECT_EQ(v, w);
  EXPECT_FALSE(decode_floats("abc", w));
}

TEST(InlineScene, CarriesTheHeadersBesideTheShader) {
  // A shader that includes a header of its own folder (the RSL corpus's
  // k3d_dented.sl is one): the job carries the header inline, and the
  // inlined scene still compiles with no files around.
  std::string scene = R"({
    "camera": {"width": 16, "height": 16},
    "shaders": {"d": {"path": "../tests/rsl-corpus/k3d/k3d_dturb.sl"}},
    "objects": [{"shape": {"type": "sphere"}, "displacement": {"shader": "d"}}]})";
  std::vector<scene::Error> errors;
  auto out = inline_scene(scene, RELIEF_SOURCE_DIR "/scenes", errors);
  ASSERT_TRUE(out) << (errors.empty() ? "" : errors[0].to_string());
  auto j = nlohmann::json::parse(*out);
  ASSERT_TRUE(j["shaders"]["d"].contains("includes"));
  EXPECT_TRUE(j["shaders"]["d"]["includes"].contains("k3d_filterwidth.h"));
  std::vector<scene::Error> again;
  auto s = scene::parse_scene(*out, "", again);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->shaders.at("d").includes.count("k3d_rmannotes.h"), 1u);
  EXPECT_TRUE(scene::check_shaders(*s).empty());
  // Without its headers the same source does not compile.
  j["shaders"]["d"].erase("includes");
  auto bare = scene::parse_scene(j.dump(), "", again);
  ASSERT_TRUE(bare);
  EXPECT_TRUE(bare->shaders.at("d").includes.empty());
  auto errs = scene::check_shaders(*bare);
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_NE(errs[0].message.find("cannot find include file 'k3d_rmannotes.h'"), std::string::npos)
      << errs[0].message;
  // "includes" must be an object of strings.
  j["shaders"]["d"]["includes"] = {{"a.h", 3}};
  std::vector<scene::Error> bad;
  EXPECT_FALSE(scene::parse_scene(j.dump(), "", bad));
  ASSERT_FALSE(bad.empty());
  EXPECT_EQ(bad[0].path, "shaders.d.includes.a.h");
}

TEST(InlineScene, InlinesUsedShadersAndDropsTheRest) {
  std::string scene = R"({
    "camera": {"width": 16, "height": 16},
    "shaders": {"wave": {"path": "../shaders/lib/wave.sl"},
                "unused": {"source": "surface unused() { Ci = 1; }"}},
    "objects": [{"shape": {"type": "sphere"}, "displacement": {"shader": "wave"}}]})";
  std::vector<scene::Error> errors;
  auto out = inline_scene(scene, RELIEF_SOURCE_DIR "/scenes", errors);
  ASSERT_TRUE(out) << (errors.empty() ? "" : errors[0].to_string());
  auto j = nlohmann::json::parse(*out);
  ASSERT_TRUE(j["shaders"].contains("wave"));
  EXPECT_FALSE(j["shaders"].contains("unused"));
  EXPECT_FALSE(j["shaders"]["wave"].contains("path"));
  EXPECT_NE(j["shaders"]["wave"]["source"].get<std::string>().find("displacement"),
            std::string::npos);
  // It loads as a farm job: no base folder.
  std::vector<scene::Error> again;
  EXPECT_TRUE(scene::parse_scene(*out, "", again));
}

TEST(InlineScene, ReportsMissingFiles) {
  std::string scene = R"({"camera": {"width": 16, "height": 16},
    "shaders": {"w": {"path": "nope.sl"}},
    "objects": [{"shape": {"type": "sphere"}, "displacement": {"shader": "w"}}]})";
  std::vector<scene::Error> errors;
  EXPECT_FALSE(inline_scene(scene, "/tmp", errors));
  ASSERT_FALSE(errors.empty());
  EXPECT_EQ(errors[0].path, "shaders.w.path");
}

}  // namespace
}  // namespace relief::job

#include "proto/relief.pb.h"

namespace relief::job {
namespace {
TEST(Wire, TileResultRoundTrip) {
  wire::TileResult r;
  r.set_width(2);
  r.set_height(1);
  r.set_channels(9);
  std::vector<float> px(18, 0.25f);
  r.set_pixels(encode_floats(px.data(), px.size()));
  r.set_checksum(checksum(r.pixels()));
  std::string bytes = r.SerializeAsString();
  wire::TileResult back;
  ASSERT_TRUE(back.ParseFromString(bytes));
  EXPECT_EQ(back.checksum(), checksum(back.pixels()));
  EXPECT_EQ(wire::PROTOCOL_VERSION, 2);
}
}  // namespace
}  // namespace relief::job

namespace relief::job {
namespace {
TEST(InlineScene, ABareFileNameResolvesInTheCurrentFolder) {
  std::string dir = ::testing::TempDir() + "relief_bare";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/d.sl") << "displacement d() { P += 0.1 * N; }";
  std::ofstream(dir + "/s.json") << R"({"camera": {"width": 8, "height": 8},
    "shaders": {"d": {"path": "d.sl"}},
    "objects": [{"shape": {"type": "sphere"}, "displacement": {"shader": "d"}}]})";
  auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir);
  std::vector<scene::Error> errors;
  auto out = inline_scene_file("s.json", errors);
  std::filesystem::current_path(cwd);
  ASSERT_TRUE(out) << (errors.empty() ? "" : errors[0].to_string());
  EXPECT_NE(out->find("displacement d()"), std::string::npos);
}
}  // namespace
}  // namespace relief::job
