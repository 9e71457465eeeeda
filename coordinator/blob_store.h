// The coordinator's blob store: content-addressed files (textures now,
// displaced meshes later) that clients upload once by SHA-256 and workers
// fetch by it (PUT and GET /v1/blobs/{sha256}, docs/http-api.md). Each blob
// is a file under DATA/blobs/ (two hex digits a folder), checked against its
// hash on upload and again whenever it is served; its size, upload time and
// the jobs that name it are rows of DATA/blobs.db (SQLite, WAL). A blob no
// job refers to is deleted once it is older than --retain-days, with the
// finished jobs' other data (Coordinator::purge_finished_jobs).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "coordinator/db.h"

namespace relief::coordinator {

/// The store's limits; each has a relief-coordinator flag.
struct BlobLimits {
  std::uint64_t max_blob_bytes = std::uint64_t{256} << 20;  ///< one blob; larger: 413
  std::uint64_t max_total_bytes = std::uint64_t{8} << 30;   ///< all blobs; beyond: 507
};

struct BlobInfo {
  std::string sha256;
  std::uint64_t bytes = 0;
  std::int64_t created_ms = 0;
};

class BlobStore {
 public:
  /// Opens (or creates) DATA/blobs.db and DATA/blobs/. `clock`: ms since
  /// the epoch (tests substitute theirs).
  BlobStore(const std::string& data_dir, BlobLimits limits,
            std::function<std::int64_t()> clock = {});
  ~BlobStore();
  BlobStore(const BlobStore&) = delete;
  BlobStore& operator=(const BlobStore&) = delete;

  const BlobLimits& limits() const { return limits_; }

  /// Stores `bytes` as blob `sha256`. Throws ApiError: 400 bad_hash (not 64
  /// lower-case hex digits), 400 hash_mismatch (the bytes hash otherwise),
  /// 413 too_large, 507 store_full. True when it was new; storing a blob
  /// again is a no-op.
  bool put(const std::string& sha256, const std::string& bytes);
  /// The blob's bytes, checked against its hash. Throws ApiError 404
  /// blob_not_found; a stored file that no longer matches is deleted and
  /// answered 404 too (the client uploads it again).
  std::string get(const std::string& sha256);
  /// The blob's row, or nullopt.
  std::optional<BlobInfo> info(const std::string& sha256);
  /// Records that job `job_id` names these blobs (kept while the job is).
  void add_refs(const std::string& job_id, const std::vector<std::string>& shas);
  /// Drops the references of jobs not in `live_jobs`, then deletes every
  /// blob no job refers to that was uploaded before `before_ms`; returns
  /// how many blobs it deleted.
  int purge(const std::set<std::string>& live_jobs, std::int64_t before_ms);
  std::uint64_t total_bytes();
  std::uint64_t count();

  static bool valid_hash(const std::string& sha256);

 private:
  std::string path_of(const std::string& sha256) const;
  std::int64_t now() const;

  std::string dir_;
  BlobLimits limits_;
  std::function<std::int64_t()> clock_;
  std::mutex mu_;
  std::unique_ptr<Db> db_;
};

}  // namespace relief::coordinator
