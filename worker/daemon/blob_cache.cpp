// The worker's blob cache (see blob_cache.h).
#include "worker/daemon/blob_cache.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "proto/job.h"

namespace relief::worker_daemon {

namespace fs = std::filesystem;

namespace {

bool valid_hash(const std::string& sha) {
  return sha.size() == 64 && sha.find_first_not_of("0123456789abcdef") == std::string::npos;
}

bool read_file(const std::string& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  out = ss.str();
  return static_cast<bool>(in) || in.eof();
}

}  // namespace

BlobCache::BlobCache(std::string dir, std::uint64_t max_bytes, std::uint64_t max_blob_bytes)
    : dir_(std::move(dir)), max_bytes_(max_bytes), max_blob_bytes_(max_blob_bytes) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw std::runtime_error("cannot create the blob cache " + dir_ + ": " + ec.message());
  std::vector<std::pair<fs::file_time_type, Entry>> found;
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    std::string name = e.path().filename().string();
    if (!e.is_regular_file() || !valid_hash(name)) continue;
    found.push_back({e.last_write_time(), Entry{name, e.file_size()}});
  }
  std::sort(found.begin(), found.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  for (const auto& [t, en] : found) {
    lru_.push_back(en);
    bytes_ += en.bytes;
  }
}

void BlobCache::touch(const std::string& sha, std::uint64_t bytes) {
  for (auto it = lru_.begin(); it != lru_.end(); ++it) {
    if (it->sha == sha) {
      bytes_ -= it->bytes;
      lru_.erase(it);
      break;
    }
  }
  lru_.push_front(Entry{sha, bytes});
  bytes_ += bytes;
}

void BlobCache::evict_locked(const std::string& keep) {
  while (bytes_ > max_bytes_ && lru_.size() > 1) {
    auto last = std::prev(lru_.end());
    if (last->sha == keep) break;
    std::error_code ec;
    fs::remove(file_of(last->sha), ec);
    spdlog::info("blob cache: evicted {} ({} bytes)", last->sha.substr(0, 12), last->bytes);
    bytes_ -= last->bytes;
    lru_.erase(last);
  }
}

std::string BlobCache::path(const std::string& sha, const Fetch& fetch) {
  if (!valid_hash(sha)) throw std::runtime_error("blob name '" + sha + "' is not a SHA-256");
  std::lock_guard lock(mu_);
  const std::string file = file_of(sha);
  std::string bytes;
  if (fs::exists(file) && read_file(file, bytes)) {
    if (job::sha256_hex(bytes) == sha) {
      touch(sha, bytes.size());
      return file;
    }
    ++damaged_;
    spdlog::warn("blob cache: {} does not match its hash on disk; fetching it again",
                 sha.substr(0, 12));
    std::error_code ec;
    fs::remove(file, ec);
  }
  bytes = fetch(sha);
  ++fetches_;
  if (bytes.size() > max_blob_bytes_) {
    throw std::runtime_error("blob " + sha + " is " + std::to_string(bytes.size()) +
                             " bytes, over this worker's limit of " +
                             std::to_string(max_blob_bytes_));
  }
  if (job::sha256_hex(bytes) != sha) {
    throw std::runtime_error("blob " + sha + " from the coordinator does not match its hash");
  }
  const std::string tmp = file + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error("cannot write blob " + sha + " to " + dir_);
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) throw std::runtime_error("cannot store blob " + sha + ": " + ec.message());
  touch(sha, bytes.size());
  evict_locked(sha);
  return file;
}

std::uint64_t BlobCache::bytes() const {
  std::lock_guard lock(mu_);
  return bytes_;
}
int BlobCache::fetches() const {
  std::lock_guard lock(mu_);
  return fetches_;
}
int BlobCache::damaged() const {
  std::lock_guard lock(mu_);
  return damaged_;
}

}  // namespace relief::worker_daemon
