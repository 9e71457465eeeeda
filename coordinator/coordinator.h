// The coordinator's service layer: jobs, tiles, leases and workers kept in
// SQLite (WAL) by its store (store.h), the lease scheduler, and tile
// assembly. It knows nothing of HTTP: every method either returns its reply
// or throws ApiError, which the HTTP layer (server.h) turns into a status and
// the JSON error body. Every state change is one SQLite transaction, so a
// process killed at any moment restarts on the same data directory with
// every accepted tile intact.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "coordinator/db.h"
#include "coordinator/states.h"
#include "coordinator/store.h"
#include "image/image.h"
#include "proto/relief.pb.h"
#include "proto/scene.h"

namespace relief::coordinator {

class BlobStore;

/// An error with its HTTP status and the fields of the JSON error body.
struct ApiError : std::runtime_error {
  ApiError(int status_, std::string code_, const std::string& message)
      : std::runtime_error(message), status(status_), code(std::move(code_)) {}
  int status;
  std::string code;
  int line = 0, column = 0;  ///< shader errors only (1-based)
  std::string file, path;    ///< shader file; JSON path of a scene error
};

struct Options {
  std::string data_dir;  ///< holds relief.db
  int lease_timeout_ms = 30000;
  int heartbeat_interval_ms = 5000;
  int max_tiles_per_job = 65536;
  int max_tile_failures = 3;    ///< a tile's third failure fails it, and its job
  int max_worker_failures = 3;  ///< failures of one worker on one job: blocklisted
  int max_tile_leases = 10;     ///< leases granted without a result: the tile fails
  /// A job's samples (width x height x spp); more: 400 at submission.
  std::int64_t max_job_samples = std::int64_t{1} << 32;
  /// A lease's lifetime from its grant, heartbeats included: past it the
  /// next heartbeat cancels the lease and the tile is queued again.
  std::int64_t max_lease_ms = 3600000;
  /// Live leases one worker may hold; a lease request beyond it gets none.
  int max_leases_per_worker = 8;
  /// A finished job (done, failed, cancelled) is deleted with its tiles'
  /// pixels this long after it finished; 0 keeps jobs forever.
  double retain_days = 7;
  /// Distinct workers whose tiles of one job fail with the same reason: the
  /// job fails with that reason (a poison job).
  int poison_workers = 2;
  /// The store may grow to this many bytes (SQLite's max_page_count); 0: no
  /// limit beyond the disk's.
  std::int64_t max_db_bytes = 0;
  scene::Limits limits;
  /// The blob store jobs' textures live in (blob_store.h); nullptr: a job
  /// that names a blob is refused.
  std::shared_ptr<BlobStore> blobs;
  /// Milliseconds since the Unix epoch; tests substitute a clock they advance.
  std::function<std::int64_t()> clock;
};

/// One tile's counters, for GET /v1/jobs/{id}?tiles=1 (tests read them to
/// prove no completed tile was rendered twice).
struct TileInfo {
  int index = 0;
  TileState state = TileState::kQueued;
  int attempts = 0;  ///< leases granted
  int failures = 0;
  int results_received = 0;  ///< valid results posted, duplicates included
  int results_accepted = 0;  ///< 0 or 1
};

/// A job's image assembled from its accepted tiles, and the job's state
/// and tile count it was assembled at (the server caches by them).
struct Assembled {
  image::Image image;
  bool complete = false;
  JobState state = JobState::kQueued;
  int tiles_done = 0;
};

/// Who submits a job: the owner its fair share is counted for, and the
/// highest priority the caller may set.
struct Submitter {
  std::string owner;
  int max_priority = 1000000;
};

struct Metrics {
  std::map<std::string, int> jobs;   ///< by state name (to_string(JobState))
  std::map<std::string, int> tiles;  ///< queued, running (leased), done, failed
  int workers_alive = 0;
  std::uint64_t lease_expiries_total = 0;
  std::uint64_t tiles_accepted_total = 0;
  std::vector<double> latency_bounds;          ///< histogram upper bounds, seconds
  std::vector<std::uint64_t> latency_buckets;  ///< cumulative counts per bound
  std::uint64_t latency_count = 0;
  double latency_sum_s = 0;
  bool read_only = false;
  std::uint64_t jobs_purged_total = 0;
};

class Coordinator {
 public:
  /// Opens (or creates) data_dir/relief.db and recovers: leases whose
  /// deadline passed are expired and their tiles re-queued; live ones stay.
  /// Throws when another coordinator holds the directory.
  explicit Coordinator(Options opt);
  ~Coordinator();
  Coordinator(const Coordinator&) = delete;
  Coordinator& operator=(const Coordinator&) = delete;

  const Options& options() const { return opt_; }

  // ----- client API
  /// `body`: scene JSON with inline shaders and an optional "job" object.
  wire::JobStatus submit(const std::string& body, const Submitter& who = {});
  std::vector<wire::JobStatus> list_jobs();
  wire::JobStatus job(const std::string& id);
  std::vector<TileInfo> tiles(const std::string& id);
  wire::JobStatus cancel(const std::string& id);
  /// Throws ApiError 503 `corrupt_tile` when a stored tile fails its
  /// checksum (the tile is queued to render again).
  /// `frame`: one frame of a sequence (nullopt: its first; 404 for a frame
  /// it does not have, or any frame of a job without frames).
  Assembled assemble(const std::string& id, std::optional<int> frame = std::nullopt);

  // ----- the dashboard's calls
  /// Every tile with its frame, rectangle, state, leaseholder, last failure
  /// and statistics.
  std::vector<TileDetail> tile_details(const std::string& id, std::optional<int> frame = {});
  std::vector<WorkerRow> workers();
  /// A failed or cancelled job: its failed and cancelled tiles queued
  /// again, the job active again (409 for any other state).
  wire::JobStatus retry(const std::string& id);

  // ----- worker API
  wire::RegistrationReply register_worker(const wire::WorkerRegistration& reg);
  void deregister_worker(const std::string& worker_id);
  wire::JobSpec spec(const std::string& content_hash);
  /// nullopt: no work now (HTTP 204).
  std::optional<wire::Lease> lease(const wire::LeaseRequest& req);
  wire::HeartbeatReply heartbeat(const std::string& lease_id, const wire::Heartbeat& hb);
  wire::TileResultReply result(const std::string& lease_id, const wire::TileResult& r);
  void fail(const std::string& lease_id, const wire::TileFailure& f);
  void release(const std::string& lease_id, const wire::LeaseRelease& r);

  /// Expires every live lease whose deadline has passed and re-queues its
  /// tile; returns how many. The server's sweeper calls it; every worker
  /// call runs it first too.
  int expire_leases();

  /// Deletes the jobs that finished more than retain_days ago, with their
  /// tiles, pixels and leases; returns how many.
  int purge_finished_jobs();

  /// Why the store takes no writes (a full disk, a failed integrity check);
  /// empty when it does. Write routes answer 503 `read_only` meanwhile; the
  /// lease sweeper's next successful write clears it.
  std::string read_only_reason();
  /// A store error that escaped a call: a full disk (or a failed write)
  /// makes the coordinator read-only until a write succeeds again.
  void note_storage_failure(const DbError& e);

  Metrics metrics();

 private:
  struct Impl;
  Options opt_;
  int lock_fd_ = -1;  ///< flock on data_dir/relief.lock: one coordinator per store
  std::unique_ptr<Impl> impl_;
};

}  // namespace relief::coordinator
