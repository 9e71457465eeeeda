// The worker's blobs (textures now, meshes later): files named by their
// SHA-256 in a folder of their own, kept across jobs, least recently used
// first out past a byte budget (--blob-cache-bytes). A blob is fetched from
// the coordinator once (GET /v1/blobs/{sha256}) and checked against its hash
// when it arrives and each time a job uses it: a file damaged on disk is
// deleted and fetched again, never read.
#pragma once

#include <cstdint>
#include <functional>
#include <list>
#include <mutex>
#include <string>

namespace relief::worker_daemon {

class BlobCache {
 public:
  /// Fetches a blob's bytes from the coordinator; throws std::runtime_error
  /// with the reason when it cannot.
  using Fetch = std::function<std::string(const std::string& sha256)>;

  /// Creates `dir` if needed and takes in the blobs already there (oldest
  /// modification first out).
  BlobCache(std::string dir, std::uint64_t max_bytes, std::uint64_t max_blob_bytes);

  /// The path of blob `sha256`, verified, fetched when missing or damaged.
  /// Throws std::runtime_error naming the blob when it cannot be had.
  std::string path(const std::string& sha256, const Fetch& fetch);

  std::uint64_t bytes() const;
  int fetches() const;
  int damaged() const;  ///< files found not to match their hash (deleted)

 private:
  struct Entry {
    std::string sha;
    std::uint64_t bytes;
  };
  void touch(const std::string& sha, std::uint64_t bytes);
  void evict_locked(const std::string& keep);
  std::string file_of(const std::string& sha) const { return dir_ + "/" + sha; }

  std::string dir_;
  std::uint64_t max_bytes_, max_blob_bytes_;
  mutable std::mutex mu_;
  std::list<Entry> lru_;  ///< most recent first
  std::uint64_t bytes_ = 0;
  int fetches_ = 0, damaged_ = 0;
};

}  // namespace relief::worker_daemon
