// The blob store (see blob_store.h).
#include "coordinator/blob_store.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "coordinator/coordinator.h"
#include "proto/job.h"

namespace relief::coordinator {

namespace fs = std::filesystem;

BlobStore::BlobStore(const std::string& data_dir, BlobLimits limits,
                     std::function<std::int64_t()> clock)
    : dir_((fs::path(data_dir) / "blobs").string()), limits_(limits), clock_(std::move(clock)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw DbError("cannot create " + dir_ + ": " + ec.message());
  db_ = std::make_unique<Db>((fs::path(data_dir) / "blobs.db").string());
  db_->exec("PRAGMA journal_mode=WAL");
  db_->exec("PRAGMA synchronous=NORMAL");
  db_->exec(
      "CREATE TABLE IF NOT EXISTS blobs (sha256 TEXT PRIMARY KEY, bytes INTEGER NOT NULL, "
      "created_ms INTEGER NOT NULL)");
  db_->exec(
      "CREATE TABLE IF NOT EXISTS blob_refs (job_id TEXT NOT NULL, sha256 TEXT NOT NULL, "
      "PRIMARY KEY (job_id, sha256))");
  db_->exec("CREATE INDEX IF NOT EXISTS blob_refs_sha ON blob_refs (sha256)");
}

BlobStore::~BlobStore() = default;

bool BlobStore::valid_hash(const std::string& sha256) {
  return sha256.size() == 64 && sha256.find_first_not_of("0123456789abcdef") == std::string::npos;
}

std::string BlobStore::path_of(const std::string& sha256) const {
  return (fs::path(dir_) / sha256.substr(0, 2) / sha256).string();
}

std::int64_t BlobStore::now() const {
  if (clock_) return clock_();
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool BlobStore::put(const std::string& sha256, const std::string& bytes) {
  if (!valid_hash(sha256)) {
    throw ApiError(400, "bad_hash", "a blob is named by its SHA-256 in lower-case hex");
  }
  if (bytes.size() > limits_.max_blob_bytes) {
    throw ApiError(413, "too_large",
                   "the blob is " + std::to_string(bytes.size()) + " bytes; the limit is " +
                       std::to_string(limits_.max_blob_bytes) + " (--max-blob-bytes)");
  }
  const std::string actual = job::sha256_hex(bytes);
  if (actual != sha256) {
    throw ApiError(400, "hash_mismatch",
                   "the body's SHA-256 is " + actual + ", not " + sha256 + " as the path says");
  }
  std::lock_guard lock(mu_);
  {
    Stmt q(*db_, "SELECT bytes FROM blobs WHERE sha256 = ?");
    q.bind(1, sha256);
    if (q.step() && fs::exists(path_of(sha256))) return false;
  }
  std::uint64_t total = 0;
  {
    Stmt q(*db_, "SELECT COALESCE(SUM(bytes), 0) FROM blobs");
    if (q.step()) total = static_cast<std::uint64_t>(q.i64(0));
  }
  if (total + bytes.size() > limits_.max_total_bytes) {
    throw ApiError(507, "store_full",
                   "the blob store holds " + std::to_string(total) + " bytes; " +
                       std::to_string(bytes.size()) + " more would pass its limit of " +
                       std::to_string(limits_.max_total_bytes) + " (--max-blob-store-bytes)");
  }
  // Written to a temporary name and renamed: a crash leaves no half blob
  // under the real name.
  const std::string path = path_of(sha256);
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      fs::remove(tmp, ec);
      throw DbError("cannot write blob " + sha256, 13 /* SQLITE_FULL: read-only until it works */);
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) throw DbError("cannot store blob " + sha256 + ": " + ec.message());
  Stmt ins(*db_, "INSERT OR REPLACE INTO blobs (sha256, bytes, created_ms) VALUES (?, ?, ?)");
  ins.bind(1, sha256).bind(2, static_cast<std::int64_t>(bytes.size())).bind(3, now());
  ins.run();
  return true;
}

std::string BlobStore::get(const std::string& sha256) {
  if (!valid_hash(sha256)) {
    throw ApiError(400, "bad_hash", "a blob is named by its SHA-256 in lower-case hex");
  }
  std::lock_guard lock(mu_);
  Stmt q(*db_, "SELECT bytes FROM blobs WHERE sha256 = ?");
  q.bind(1, sha256);
  if (!q.step()) throw ApiError(404, "blob_not_found", "no blob " + sha256);
  std::ifstream in(path_of(sha256), std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string bytes = ss.str();
  if (!in || job::sha256_hex(bytes) != sha256) {
    // A damaged file is never served: forget it, and the next upload
    // stores it again.
    std::error_code ec;
    fs::remove(path_of(sha256), ec);
    Stmt del(*db_, "DELETE FROM blobs WHERE sha256 = ?");
    del.bind(1, sha256);
    del.run();
    throw ApiError(404, "blob_not_found",
                   "blob " + sha256 +
                       " was damaged on the coordinator's disk and is gone; "
                       "upload it again");
  }
  return bytes;
}

std::optional<BlobInfo> BlobStore::info(const std::string& sha256) {
  std::lock_guard lock(mu_);
  Stmt q(*db_, "SELECT bytes, created_ms FROM blobs WHERE sha256 = ?");
  q.bind(1, sha256);
  if (!q.step()) return std::nullopt;
  if (!fs::exists(path_of(sha256))) return std::nullopt;
  return BlobInfo{sha256, static_cast<std::uint64_t>(q.i64(0)), q.i64(1)};
}

void BlobStore::add_refs(const std::string& job_id, const std::vector<std::string>& shas) {
  std::lock_guard lock(mu_);
  Txn t(*db_);
  for (const std::string& sha : shas) {
    Stmt ins(*db_, "INSERT OR IGNORE INTO blob_refs (job_id, sha256) VALUES (?, ?)");
    ins.bind(1, job_id).bind(2, sha);
    ins.run();
  }
  t.commit();
}

int BlobStore::purge(const std::set<std::string>& live_jobs, std::int64_t before_ms) {
  std::lock_guard lock(mu_);
  Txn t(*db_);
  std::vector<std::string> gone_jobs;
  {
    Stmt q(*db_, "SELECT DISTINCT job_id FROM blob_refs");
    while (q.step()) {
      std::string id = q.text(0);
      if (!live_jobs.count(id)) gone_jobs.push_back(id);
    }
  }
  for (const std::string& id : gone_jobs) {
    Stmt del(*db_, "DELETE FROM blob_refs WHERE job_id = ?");
    del.bind(1, id);
    del.run();
  }
  std::vector<std::string> doomed;
  {
    Stmt q(*db_,
           "SELECT sha256 FROM blobs WHERE created_ms < ? AND sha256 NOT IN "
           "(SELECT sha256 FROM blob_refs)");
    q.bind(1, before_ms);
    while (q.step()) doomed.push_back(q.text(0));
  }
  for (const std::string& sha : doomed) {
    Stmt del(*db_, "DELETE FROM blobs WHERE sha256 = ?");
    del.bind(1, sha);
    del.run();
  }
  t.commit();
  for (const std::string& sha : doomed) {
    std::error_code ec;
    fs::remove(path_of(sha), ec);
  }
  return static_cast<int>(doomed.size());
}

std::uint64_t BlobStore::total_bytes() {
  std::lock_guard lock(mu_);
  Stmt q(*db_, "SELECT COALESCE(SUM(bytes), 0) FROM blobs");
  return q.step() ? static_cast<std::uint64_t>(q.i64(0)) : 0;
}

std::uint64_t BlobStore::count() {
  std::lock_guard lock(mu_);
  Stmt q(*db_, "SELECT COUNT(*) FROM blobs");
  return q.step() ? static_cast<std::uint64_t>(q.i64(0)) : 0;
}

}  // namespace relief::coordinator
