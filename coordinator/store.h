// The coordinator's store: the SQLite schema of data_dir/relief.db, its
// migrations, and every statement the coordinator runs, behind typed methods
// (rows as structs, states as enums). It holds no policy: which tile to lease,
// when a tile or job fails, how long a lease lives are Coordinator's; the
// store only reads and writes what it is told, with the times it is given.
// Every change belongs in a transaction(), so a process killed at any moment
// leaves the last committed state on disk.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "coordinator/db.h"
#include "coordinator/states.h"
#include "proto/job.h"

namespace relief::coordinator {

/// A row of `jobs` without its scene (spec_by_hash() reads that).
struct JobRow {
  std::string id;
  JobState state = JobState::kQueued;
  int priority = 0;
  std::string name;
  std::string content_hash;
  std::int64_t spec_bytes = 0;
  int width = 0, height = 0, tile = 0;
  std::int64_t created_ms = 0;
  std::optional<std::int64_t> started_ms, finished_ms;  ///< NULL until then
  std::string error;
  std::string owner;
  int frame_start = 0, frame_end = 0, frame_step = 0;  ///< frame_step 0: one image
};

/// What a new job is stored with; it starts queued.
struct NewJob {
  std::string id;
  int priority = 0;
  std::string name;
  std::string scene;  ///< the canonical scene, shaders inline
  std::string content_hash;
  std::int64_t spec_bytes = 0;
  int width = 0, height = 0, tile = 0;
  std::int64_t created_ms = 0;
  std::string owner;                                   ///< the client its fair share counts for
  int frame_start = 0, frame_end = 0, frame_step = 0;  ///< frame_step 0: one image
};

/// A tile as the dashboard shows it (GET /v1/jobs/{id}/tiles).
struct TileDetail {
  int index = 0, frame = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  TileState state = TileState::kQueued;
  int attempts = 0, failures = 0;
  std::string done_by, last_error, leased_to;
  std::optional<double> time_s;
  std::optional<std::int64_t> range_evals, cache_hits, cache_misses, latency_ms;
};

/// A worker as the dashboard shows it (GET /v1/workers).
struct WorkerRow {
  std::string id, name, build;
  WorkerState state = WorkerState::kAlive;
  int threads = 0;
  std::int64_t registered_ms = 0, last_seen_ms = 0;
  int tiles_done = 0;
  int failures = 0;          ///< over all jobs
  int blocklisted_jobs = 0;  ///< jobs it may no longer lease tiles of
  std::string current_job;   ///< its newest live lease; empty: none
  int current_tile = -1;
};

/// A row of `tiles`.
struct TileRow {
  int index = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  TileState state = TileState::kQueued;
  int attempts = 0;  ///< leases granted
  int failures = 0;
  int results_received = 0;
  int results_accepted = 0;
};

/// A row of `leases`.
struct LeaseRow {
  std::string id, job, worker;
  int tile = 0, attempt = 0;
  std::int64_t deadline_ms = 0, granted_ms = 0;
  LeaseState state = LeaseState::kLive;
};

/// What a new worker is registered with; it starts alive.
struct NewWorker {
  std::string id, name, build;
  int threads = 0;
  std::int64_t cache_bytes = 0;
  std::int64_t registered_ms = 0, last_seen_ms = 0;
};

/// An active job with a queued tile, as lease() weighs it.
struct LeasableJob {
  std::string id, content_hash;
  int priority = 0;
  std::int64_t seq = 0;  ///< submission order
  std::string owner;
};

/// An accepted tile's rectangle and its encoded pixels.
struct TilePixels {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  std::string pixels;
  std::uint64_t checksum = 0;  ///< as the worker sent it (job::checksum)
  int index = 0;
};

class Store {
 public:
  /// Opens (or creates) the database at `path`, and migrate()s it unless
  /// told not to (the coordinator checks the file first). Throws DbError.
  explicit Store(const std::string& path, bool migrate_now = true);

  /// WAL mode, and the schema brought up to date. Throws DbError (a full
  /// disk, a newer schema).
  void migrate();
  /// SQLite's PRAGMA quick_check: "ok", or what is wrong.
  std::string quick_check();
  /// Caps the database file's size (PRAGMA max_page_count): past it every
  /// write fails as on a full disk.
  void set_max_bytes(std::int64_t bytes);

  /// BEGIN IMMEDIATE now; rolled back unless committed.
  Txn transaction() { return Txn(db_); }

  // ----- jobs
  void insert_job(const NewJob& job);
  std::optional<JobRow> job(const std::string& id);
  std::optional<JobState> job_state(const std::string& id);
  /// Every job id, in submission order.
  std::vector<std::string> job_ids();
  /// The scene of the newest job with that content hash.
  std::optional<std::string> scene_by_hash(const std::string& content_hash);
  /// Queued and running jobs.
  int count_active_jobs();
  std::map<JobState, int> count_jobs_by_state();
  /// Sets the state, error and finish time of a job that ends.
  void finish_job(const std::string& id, JobState state, const std::string& error,
                  std::int64_t now_ms);
  /// The job's last tile is done: so is the job.
  void mark_job_done(const std::string& id, std::int64_t now_ms);
  /// A queued job becomes running; its start time is kept if it has one.
  void mark_job_running(const std::string& id, std::int64_t now_ms);
  /// Active jobs with a queued tile that `worker` has failed fewer than
  /// `max_worker_failures` times.
  std::vector<LeasableJob> leasable_jobs(const std::string& worker, int max_worker_failures);
  /// Live leases per job owner.
  std::map<std::string, int> live_leases_by_owner();
  /// Jobs that ended (done, failed, cancelled) before `before_ms`.
  std::vector<std::string> jobs_finished_before(std::int64_t before_ms);
  /// The job and everything of it: tiles, results, leases, counters.
  void delete_job(const std::string& id);
  /// A done job becomes running again (a tile of it must be rendered again).
  void reopen_job(const std::string& id);

  // ----- tiles
  void insert_tiles(const std::string& job, const std::vector<job::TileRect>& grid);
  std::optional<TileRow> tile(const std::string& job, int index);
  std::optional<TileState> tile_state(const std::string& job, int index);
  /// A job's tiles in index order.
  std::vector<TileRow> tiles(const std::string& job);
  std::vector<TileState> tile_states(const std::string& job);
  std::map<TileState, int> count_tiles_by_state(const std::string& job);
  /// Over all jobs.
  std::map<TileState, int> count_tiles_by_state();
  /// Tiles of the job that are not done.
  int count_unfinished_tiles(const std::string& job);
  /// Whether any tile of the job is not done, from the index alone.
  bool has_unfinished_tiles(const std::string& job);
  /// The mean latency of the job's done tiles; nullopt when none has one.
  std::optional<double> mean_tile_latency_ms(const std::string& job);
  void set_tile_state(const std::string& job, int index, TileState state);
  /// Counts one more lease of the tile and marks it leased.
  void mark_tile_leased(const std::string& job, int index);
  /// A leased tile goes back to queued; false when it was not leased.
  bool requeue_leased_tile(const std::string& job, int index);
  /// A leased tile counts one more failure and goes back to queued.
  void requeue_failed_tile(const std::string& job, int index);
  /// The job's tiles that are queued or leased become cancelled.
  void cancel_open_tiles(const std::string& job);
  /// A result for a tile already done: counted, not stored.
  void count_duplicate_result(const std::string& job, int index);
  /// The tile is done by `worker`, its result counted and accepted.
  void mark_tile_done(const std::string& job, int index, const std::string& worker,
                      std::int64_t latency_ms);

  // ----- results
  void put_result(const std::string& job, int tile, const std::string& pixels,
                  std::uint64_t checksum);
  std::vector<TilePixels> results(const std::string& job);
  /// Drops a tile's stored pixels and queues the tile again.
  void discard_result(const std::string& job, int tile);

  // ----- leases
  void insert_lease(const LeaseRow& lease);
  std::optional<LeaseRow> lease(const std::string& id);
  void set_lease_state(const std::string& id, LeaseState state);
  void set_lease_deadline(const std::string& id, std::int64_t deadline_ms);
  /// Live leases whose deadline is before `now_ms`.
  std::vector<LeaseRow> overdue_leases(std::int64_t now_ms);
  std::vector<LeaseRow> live_leases_of_worker(const std::string& worker);
  /// Distinct workers holding a live lease on the job.
  int count_job_workers(const std::string& job);
  /// The job's live leases become cancelled.
  void cancel_live_leases(const std::string& job);

  // ----- workers
  void insert_worker(const NewWorker& worker);
  std::optional<WorkerState> worker_state(const std::string& id);
  void touch_worker(const std::string& id, std::int64_t now_ms);
  void mark_worker_gone(const std::string& id, std::int64_t now_ms);
  /// Alive workers seen at or after `since_ms`.
  int count_workers_seen_since(std::int64_t since_ms);

  // ----- failure reasons
  /// Records that `worker` failed a tile of `job` for `reason`; returns how
  /// many distinct workers did.
  int count_reason_workers(const std::string& job, const std::string& reason,
                           const std::string& worker);

  // ----- blocklist
  /// Counts one more failure of `worker` on `job`.
  void count_worker_failure(const std::string& job, const std::string& worker);

  // ----- frames and the dashboard
  /// A tile per frame per grid rectangle: frame k's tiles are indices
  /// k * grid.size() ... (k + 1) * grid.size() - 1, in grid order.
  void insert_frame_tiles(const std::string& job, const std::vector<job::TileRect>& grid,
                          const std::vector<int>& frames);
  /// The accepted tiles of one frame.
  std::vector<TilePixels> results_of_frame(const std::string& job, int frame);
  int tile_frame(const std::string& job, int index);
  void set_tile_stats(const std::string& job, int index, double time_s, std::int64_t range_evals,
                      std::int64_t cache_hits, std::int64_t cache_misses);
  void set_tile_error(const std::string& job, int index, const std::string& message);
  /// The job's tiles (of one frame when `frame` is set), in index order.
  std::vector<TileDetail> tile_details(const std::string& job, std::optional<int> frame = {});
  std::vector<WorkerRow> workers(int max_worker_failures);
  /// A failed or cancelled job's failed and cancelled tiles are queued again
  /// (their counts reset, the job's blocklist and failure reasons cleared),
  /// and the job is active again; returns the tiles re-queued.
  int requeue_unfinished_tiles(const std::string& job);

 private:
  Db db_;
};

}  // namespace relief::coordinator
