// The blob store: hashes checked on upload and on read, limits as clear
// errors, references per job and the purge that keeps what a job names.
#include "coordinator/blob_store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "coordinator/coordinator.h"
#include "proto/job.h"

namespace relief::coordinator {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  std::string path;
  TempDir() {
    path = (fs::temp_directory_path() / ("relief-blob-test-" + std::to_string(::getpid()) + "-" +
                                         std::to_string(reinterpret_cast<std::uintptr_t>(this))))
               .string();
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

std::string code_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ApiError& e) {
    return e.code;
  }
  return "";
}

TEST(BlobStore, PutGetAndTheHashChecks) {
  TempDir d;
  BlobStore b(d.path, BlobLimits{});
  const std::string data = "texels";
  const std::string sha = job::sha256_hex(data);
  EXPECT_TRUE(b.put(sha, data));
  EXPECT_FALSE(b.put(sha, data));  // again: a no-op
  EXPECT_EQ(b.get(sha), data);
  ASSERT_TRUE(b.info(sha));
  EXPECT_EQ(b.info(sha)->bytes, data.size());
  EXPECT_EQ(code_of([&] { b.put(job::sha256_hex("other"), data); }), "hash_mismatch");
  EXPECT_EQ(code_of([&] { b.put("ABC", data); }), "bad_hash");
  EXPECT_EQ(code_of([&] { b.get(job::sha256_hex("never")); }), "blob_not_found");
  EXPECT_EQ(b.count(), 1u);
}

TEST(BlobStore, LimitsAreErrors) {
  TempDir d;
  BlobLimits lim;
  lim.max_blob_bytes = 10;
  lim.max_total_bytes = 15;
  BlobStore b(d.path, lim);
  EXPECT_EQ(code_of([&] { b.put(job::sha256_hex("0123456789a"), "0123456789a"); }), "too_large");
  EXPECT_TRUE(b.put(job::sha256_hex("0123456789"), "0123456789"));
  EXPECT_EQ(code_of([&] { b.put(job::sha256_hex("abcdef"), "abcdef"); }), "store_full");
}

TEST(BlobStore, ADamagedFileIsNeverServed) {
  TempDir d;
  BlobStore b(d.path, BlobLimits{});
  const std::string data = "a texture's bytes";
  const std::string sha = job::sha256_hex(data);
  b.put(sha, data);
  std::string file = d.path + "/blobs/" + sha.substr(0, 2) + "/" + sha;
  ASSERT_TRUE(fs::exists(file));
  std::ofstream(file, std::ios::binary | std::ios::trunc) << "a texture's bytez";
  EXPECT_EQ(code_of([&] { b.get(sha); }), "blob_not_found");
  EXPECT_FALSE(b.info(sha));
  EXPECT_TRUE(b.put(sha, data));  // uploaded again, served again
  EXPECT_EQ(b.get(sha), data);
}

TEST(BlobStore, PurgeKeepsWhatALiveJobNames) {
  TempDir d;
  std::int64_t now = 1000000;
  BlobStore b(d.path, BlobLimits{}, [&] { return now; });
  const std::string a = job::sha256_hex("a"), c = job::sha256_hex("c"), n = job::sha256_hex("n");
  b.put(a, "a");
  b.put(c, "c");
  b.add_refs("j1", {a});
  b.add_refs("j2", {c});
  now += 10;
  b.put(n, "n");  // newer than the cut-off, named by no job yet
  // j1 is gone: its blob goes; j2's stays; the new one is too young.
  EXPECT_EQ(b.purge({"j2"}, now - 5), 1);
  EXPECT_FALSE(b.info(a));
  EXPECT_TRUE(b.info(c));
  EXPECT_TRUE(b.info(n));
  EXPECT_EQ(b.purge({}, now + 1), 2);
  EXPECT_EQ(b.count(), 0u);
}

TEST(BlobStore, SurvivesARestart) {
  TempDir d;
  const std::string sha = job::sha256_hex("kept");
  {
    BlobStore b(d.path, BlobLimits{});
    b.put(sha, "kept");
  }
  BlobStore again(d.path, BlobLimits{});
  EXPECT_EQ(again.get(sha), "kept");
}

}  // namespace
}  // namespace relief::coordinator
