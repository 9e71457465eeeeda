// The worker's blob cache: fetched once, verified on every use (a file
// damaged on disk is fetched again), a wrong fetch refused, and the least
// recently used blob evicted past the budget.
#include "worker/daemon/blob_cache.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "proto/job.h"

namespace relief::worker_daemon {
namespace {

namespace fs = std::filesystem;

struct Fake {
  std::map<std::string, std::string> blobs;
  int calls = 0;
  std::string add(const std::string& bytes) {
    std::string sha = job::sha256_hex(bytes);
    blobs[sha] = bytes;
    return sha;
  }
  BlobCache::Fetch fetch() {
    return [this](const std::string& sha) {
      ++calls;
      auto it = blobs.find(sha);
      if (it == blobs.end()) throw std::runtime_error("404");
      return it->second;
    };
  }
};

std::string temp_dir(const char* tag) {
  auto d = fs::temp_directory_path() /
           ("relief-blob-cache-" + std::string(tag) + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d.string();
}

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(BlobCache, FetchesOnceAndRefetchesADamagedFile) {
  std::string dir = temp_dir("damage");
  Fake f;
  std::string sha = f.add("height map bytes");
  BlobCache c(dir, 1 << 20, 1 << 20);
  std::string p = c.path(sha, f.fetch());
  EXPECT_EQ(read(p), "height map bytes");
  c.path(sha, f.fetch());
  EXPECT_EQ(f.calls, 1);
  std::ofstream(p, std::ios::binary | std::ios::trunc) << "height map bytez";
  EXPECT_EQ(read(c.path(sha, f.fetch())), "height map bytes");
  EXPECT_EQ(f.calls, 2);
  EXPECT_EQ(c.damaged(), 1);
  // A new cache over the same folder takes the blob in without a fetch.
  BlobCache again(dir, 1 << 20, 1 << 20);
  again.path(sha, f.fetch());
  EXPECT_EQ(f.calls, 2);
  fs::remove_all(dir);
}

TEST(BlobCache, RefusesWhatDoesNotMatchOrIsTooLarge) {
  std::string dir = temp_dir("refuse");
  Fake f;
  std::string sha = f.add("good");
  f.blobs[sha] = "evil";  // the coordinator answers other bytes
  BlobCache c(dir, 1 << 20, 1 << 20);
  EXPECT_THROW(c.path(sha, f.fetch()), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir + "/" + sha));
  Fake g;
  std::string big = g.add(std::string(100, 'x'));
  BlobCache small(dir, 1 << 20, 10);
  EXPECT_THROW(small.path(big, g.fetch()), std::runtime_error);
  EXPECT_THROW(c.path("not-a-hash", f.fetch()), std::runtime_error);
  fs::remove_all(dir);
}

TEST(BlobCache, EvictsTheLeastRecentlyUsed) {
  std::string dir = temp_dir("lru");
  Fake f;
  std::string a = f.add(std::string(40, 'a')), b = f.add(std::string(40, 'b')),
              c = f.add(std::string(40, 'c'));
  BlobCache cache(dir, 100, 1000);
  cache.path(a, f.fetch());
  cache.path(b, f.fetch());
  cache.path(a, f.fetch());  // a is now the most recent
  cache.path(c, f.fetch());  // 120 bytes: b goes
  EXPECT_TRUE(fs::exists(dir + "/" + a));
  EXPECT_FALSE(fs::exists(dir + "/" + b));
  EXPECT_TRUE(fs::exists(dir + "/" + c));
  EXPECT_LE(cache.bytes(), 100u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace relief::worker_daemon
