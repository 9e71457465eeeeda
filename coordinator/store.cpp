// The store's schema and statements. States are bound as parameters, spelled
// by states.h, so no state name is written in SQL here.
#include "coordinator/store.h"

#include <algorithm>

namespace relief::coordinator {

namespace {

/// Schema version 1. Every statement is idempotent, so it runs at every
/// open; a later version appends a migration step that reads
/// meta.schema_version and alters the tables, keeping existing data.
constexpr const char* kSchemaVersion1 = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS jobs(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT UNIQUE NOT NULL,
  state TEXT NOT NULL,
  priority INTEGER NOT NULL,
  name TEXT NOT NULL,
  scene TEXT NOT NULL,
  content_hash TEXT NOT NULL,
  spec_bytes INTEGER NOT NULL,
  width INTEGER NOT NULL,
  height INTEGER NOT NULL,
  tile INTEGER NOT NULL,
  created_ms INTEGER NOT NULL,
  started_ms INTEGER,
  finished_ms INTEGER,
  error TEXT NOT NULL DEFAULT '');
CREATE INDEX IF NOT EXISTS jobs_hash ON jobs(content_hash);
CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state);
CREATE TABLE IF NOT EXISTS tiles(
  job TEXT NOT NULL,
  idx INTEGER NOT NULL,
  x0 INTEGER NOT NULL, y0 INTEGER NOT NULL, x1 INTEGER NOT NULL, y1 INTEGER NOT NULL,
  state TEXT NOT NULL,
  attempts INTEGER NOT NULL DEFAULT 0,
  failures INTEGER NOT NULL DEFAULT 0,
  results_received INTEGER NOT NULL DEFAULT 0,
  results_accepted INTEGER NOT NULL DEFAULT 0,
  done_by TEXT,
  latency_ms INTEGER,
  PRIMARY KEY(job, idx)) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS tiles_state ON tiles(job, state, idx);
CREATE TABLE IF NOT EXISTS leases(
  id TEXT PRIMARY KEY,
  job TEXT NOT NULL,
  tile INTEGER NOT NULL,
  worker TEXT NOT NULL,
  deadline_ms INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  granted_ms INTEGER NOT NULL,
  state TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS leases_live ON leases(state, deadline_ms);
CREATE INDEX IF NOT EXISTS leases_job ON leases(job, state);
CREATE INDEX IF NOT EXISTS leases_worker ON leases(worker, state);
CREATE TABLE IF NOT EXISTS results(
  job TEXT NOT NULL,
  tile INTEGER NOT NULL,
  pixels BLOB NOT NULL,
  checksum INTEGER NOT NULL,
  PRIMARY KEY(job, tile));
CREATE TABLE IF NOT EXISTS workers(
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  threads INTEGER NOT NULL,
  cache_bytes INTEGER NOT NULL,
  build TEXT NOT NULL,
  registered_ms INTEGER NOT NULL,
  last_seen_ms INTEGER NOT NULL,
  state TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS blocklist(
  job TEXT NOT NULL,
  worker TEXT NOT NULL,
  failures INTEGER NOT NULL,
  PRIMARY KEY(job, worker));
INSERT OR IGNORE INTO meta(key, value) VALUES('schema_version', '1');
)sql";

/// The migrations in order; each is safe to run again on a store it
/// already brought up to date.
constexpr const char* kMigrations[] = {kSchemaVersion1};

/// Schema version 2, run once on a version-1 store: each job's owner (the
/// fair share's client), and the reasons tiles failed for, per worker (the
/// poison-job rule).
constexpr const char* kSchemaVersion2 = R"sql(
ALTER TABLE jobs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
CREATE TABLE IF NOT EXISTS failure_reasons(
  job TEXT NOT NULL,
  reason TEXT NOT NULL,
  worker TEXT NOT NULL,
  PRIMARY KEY(job, reason, worker)) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS jobs_finished ON jobs(finished_ms);
UPDATE meta SET value='2' WHERE key='schema_version';
)sql";
constexpr const char* kSchemaVersion2Name = "2";

/// Schema version 3, run once on a version-2 store: a job's frame range
/// (frame_step 0: a single image), each tile's frame, and what the
/// dashboard shows of a tile (its last failure, its render statistics).
constexpr const char* kSchemaVersion3 = R"sql(
ALTER TABLE jobs ADD COLUMN frame_start INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN frame_end INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN frame_step INTEGER NOT NULL DEFAULT 0;
ALTER TABLE tiles ADD COLUMN frame INTEGER NOT NULL DEFAULT 0;
ALTER TABLE tiles ADD COLUMN last_error TEXT NOT NULL DEFAULT '';
ALTER TABLE tiles ADD COLUMN time_s REAL;
ALTER TABLE tiles ADD COLUMN range_evals INTEGER;
ALTER TABLE tiles ADD COLUMN cache_hits INTEGER;
ALTER TABLE tiles ADD COLUMN cache_misses INTEGER;
CREATE INDEX IF NOT EXISTS tiles_done_by ON tiles(done_by);
UPDATE meta SET value='3' WHERE key='schema_version';
)sql";
constexpr const char* kSchemaVersion3Name = "3";

constexpr const char* kLeaseColumns =
    "id, job, tile, worker, deadline_ms, attempt, granted_ms, state";
constexpr const char* kTileColumns =
    "idx, x0, y0, x1, y1, state, attempts, failures, results_received, results_accepted";

/// A state column's text as its enum; the store writes only names from
/// states.h, so anything else means the file was changed by hand.
template <class State>
State state_column(const Stmt& q, int c) {
  const std::string text = q.text(c);
  if (auto s = parse_state<State>(text)) return *s;
  throw DbError("unknown state '" + text + "' in the store");
}

LeaseRow read_lease(const Stmt& q) {
  LeaseRow r;
  r.id = q.text(0);
  r.job = q.text(1);
  r.tile = q.i32(2);
  r.worker = q.text(3);
  r.deadline_ms = q.i64(4);
  r.attempt = q.i32(5);
  r.granted_ms = q.i64(6);
  r.state = state_column<LeaseState>(q, 7);
  return r;
}

TileRow read_tile(const Stmt& q) {
  TileRow t;
  t.index = q.i32(0);
  t.x0 = q.i32(1);
  t.y0 = q.i32(2);
  t.x1 = q.i32(3);
  t.y1 = q.i32(4);
  t.state = state_column<TileState>(q, 5);
  t.attempts = q.i32(6);
  t.failures = q.i32(7);
  t.results_received = q.i32(8);
  t.results_accepted = q.i32(9);
  return t;
}

std::optional<std::int64_t> nullable_i64(const Stmt& q, int c) {
  if (q.is_null(c)) return std::nullopt;
  return q.i64(c);
}

/// Runs a `SELECT state, COUNT(*) ... GROUP BY state` already bound.
template <class State>
std::map<State, int> counts_by_state(Stmt& q) {
  std::map<State, int> out;
  while (q.step()) out[state_column<State>(q, 0)] = q.i32(1);
  return out;
}

int count(Stmt& q) { return q.step() ? q.i32(0) : 0; }

std::vector<LeaseRow> read_leases(Stmt& q) {
  std::vector<LeaseRow> out;
  while (q.step()) out.push_back(read_lease(q));
  return out;
}

}  // namespace

Store::Store(const std::string& path, bool migrate_now) : db_(path) {
  if (migrate_now) migrate();
}

void Store::migrate() {
  db_.exec("PRAGMA journal_mode=WAL");
  // NORMAL: a commit survives the process being killed (the WAL is in the
  // OS page cache); only a power loss could drop the last commits.
  db_.exec("PRAGMA synchronous=NORMAL");
  for (const char* migration : kMigrations) db_.exec(migration);
  Stmt q(db_, "SELECT value FROM meta WHERE key='schema_version'");
  std::string version = q.step() ? q.text(0) : std::string();
  q.reset();
  if (version == "1") {
    Txn t(db_);
    db_.exec(kSchemaVersion2);
    t.commit();
    version = kSchemaVersion2Name;
  }
  if (version == kSchemaVersion2Name) {
    Txn t(db_);
    db_.exec(kSchemaVersion3);
    t.commit();
  } else if (version != kSchemaVersion3Name) {
    throw DbError("the store has schema version '" + version +
                  "'; this coordinator reads 1, 2 and 3");
  }
}

std::string Store::quick_check() {
  Stmt q(db_, "PRAGMA quick_check");
  std::string out;
  try {
    while (q.step()) {
      if (!out.empty()) out += "; ";
      out += q.text(0);
    }
  } catch (const DbError& e) {
    // The check itself can stop on a page it cannot read (SQLITE_CORRUPT
    // after "Page 90: btreeInitPage() returns error code 11"): that is its
    // verdict too, not a failure of the startup.
    if (!out.empty()) out += "; ";
    out += e.what();
  }
  return out;
}

void Store::set_max_bytes(std::int64_t bytes) {
  Stmt q(db_, "PRAGMA page_size");
  const std::int64_t page = q.step() ? q.i64(0) : 4096;
  q.reset();
  db_.exec("PRAGMA max_page_count=" + std::to_string(std::max<std::int64_t>(1, bytes / page)));
}

// ----- jobs

void Store::insert_job(const NewJob& j) {
  Stmt(db_,
       "INSERT INTO jobs(id, state, priority, name, scene, content_hash, spec_bytes, width, "
       "height, tile, created_ms, owner, frame_start, frame_end, frame_step) VALUES(?, ?, ?, ?, "
       "?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)")
      .bind(1, j.id)
      .bind(2, to_string(JobState::kQueued))
      .bind(3, j.priority)
      .bind(4, j.name)
      .bind(5, j.scene)
      .bind(6, j.content_hash)
      .bind(7, j.spec_bytes)
      .bind(8, j.width)
      .bind(9, j.height)
      .bind(10, j.tile)
      .bind(11, j.created_ms)
      .bind(12, j.owner)
      .bind(13, j.frame_start)
      .bind(14, j.frame_end)
      .bind(15, j.frame_step)
      .run();
}

std::optional<JobRow> Store::job(const std::string& id) {
  Stmt q(db_,
         "SELECT state, name, priority, width, height, error, content_hash, spec_bytes, "
         "created_ms, started_ms, finished_ms, tile, owner, frame_start, frame_end, frame_step "
         "FROM jobs WHERE id=?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  JobRow j;
  j.id = id;
  j.state = state_column<JobState>(q, 0);
  j.name = q.text(1);
  j.priority = q.i32(2);
  j.width = q.i32(3);
  j.height = q.i32(4);
  j.error = q.text(5);
  j.content_hash = q.text(6);
  j.spec_bytes = q.i64(7);
  j.created_ms = q.i64(8);
  j.started_ms = nullable_i64(q, 9);
  j.finished_ms = nullable_i64(q, 10);
  j.tile = q.i32(11);
  j.owner = q.text(12);
  j.frame_start = q.i32(13);
  j.frame_end = q.i32(14);
  j.frame_step = q.i32(15);
  return j;
}

std::optional<JobState> Store::job_state(const std::string& id) {
  Stmt q(db_, "SELECT state FROM jobs WHERE id=?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  return state_column<JobState>(q, 0);
}

std::vector<std::string> Store::job_ids() {
  Stmt q(db_, "SELECT id FROM jobs ORDER BY seq");
  std::vector<std::string> ids;
  while (q.step()) ids.push_back(q.text(0));
  return ids;
}

std::optional<std::string> Store::scene_by_hash(const std::string& content_hash) {
  Stmt q(db_, "SELECT scene FROM jobs WHERE content_hash=? ORDER BY seq DESC LIMIT 1");
  q.bind(1, content_hash);
  if (!q.step()) return std::nullopt;
  return q.text(0);
}

int Store::count_active_jobs() {
  Stmt q(db_, "SELECT COUNT(*) FROM jobs WHERE state IN (?1, ?2)");
  q.bind(1, to_string(JobState::kQueued)).bind(2, to_string(JobState::kRunning));
  return count(q);
}

std::map<JobState, int> Store::count_jobs_by_state() {
  Stmt q(db_, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
  return counts_by_state<JobState>(q);
}

void Store::finish_job(const std::string& id, JobState state, const std::string& error,
                       std::int64_t now_ms) {
  Stmt(db_, "UPDATE jobs SET state=?, error=?, finished_ms=? WHERE id=?")
      .bind(1, to_string(state))
      .bind(2, error)
      .bind(3, now_ms)
      .bind(4, id)
      .run();
}

void Store::mark_job_done(const std::string& id, std::int64_t now_ms) {
  Stmt(db_, "UPDATE jobs SET state=?, finished_ms=? WHERE id=?")
      .bind(1, to_string(JobState::kDone))
      .bind(2, now_ms)
      .bind(3, id)
      .run();
}

void Store::mark_job_running(const std::string& id, std::int64_t now_ms) {
  Stmt(db_,
       "UPDATE jobs SET state=?1, started_ms=COALESCE(started_ms, ?2) WHERE id=?3 AND state=?4")
      .bind(1, to_string(JobState::kRunning))
      .bind(2, now_ms)
      .bind(3, id)
      .bind(4, to_string(JobState::kQueued))
      .run();
}

std::vector<LeasableJob> Store::leasable_jobs(const std::string& worker, int max_worker_failures) {
  Stmt q(db_,
         "SELECT j.id, j.content_hash, j.priority, j.seq, j.owner FROM jobs j WHERE j.state IN "
         "(?3, ?4) "
         "AND NOT EXISTS (SELECT 1 FROM blocklist b WHERE b.job=j.id AND b.worker=?1 AND "
         "b.failures>=?2) AND EXISTS (SELECT 1 FROM tiles t WHERE t.job=j.id AND t.state=?5)");
  q.bind(1, worker)
      .bind(2, max_worker_failures)
      .bind(3, to_string(JobState::kQueued))
      .bind(4, to_string(JobState::kRunning))
      .bind(5, to_string(TileState::kQueued));
  std::vector<LeasableJob> out;
  while (q.step()) out.push_back({q.text(0), q.text(1), q.i32(2), q.i64(3), q.text(4)});
  return out;
}

std::map<std::string, int> Store::live_leases_by_owner() {
  Stmt q(db_,
         "SELECT j.owner, COUNT(*) FROM leases l JOIN jobs j ON j.id=l.job WHERE l.state=? "
         "GROUP BY j.owner");
  q.bind(1, to_string(LeaseState::kLive));
  std::map<std::string, int> out;
  while (q.step()) out[q.text(0)] = q.i32(1);
  return out;
}

std::vector<std::string> Store::jobs_finished_before(std::int64_t before_ms) {
  Stmt q(db_,
         "SELECT id FROM jobs WHERE finished_ms IS NOT NULL AND finished_ms<? AND state NOT IN (?, "
         "?)");
  q.bind(1, before_ms).bind(2, to_string(JobState::kQueued)).bind(3, to_string(JobState::kRunning));
  std::vector<std::string> out;
  while (q.step()) out.push_back(q.text(0));
  return out;
}

void Store::delete_job(const std::string& id) {
  for (const char* table : {"results", "tiles", "leases", "blocklist", "failure_reasons"}) {
    Stmt(db_, std::string("DELETE FROM ") + table + " WHERE job=?").bind(1, id).run();
  }
  Stmt(db_, "DELETE FROM jobs WHERE id=?").bind(1, id).run();
}

// ----- tiles

void Store::insert_tiles(const std::string& job, const std::vector<job::TileRect>& grid) {
  Stmt ins(db_, "INSERT INTO tiles(job, idx, x0, y0, x1, y1, state) VALUES(?, ?, ?, ?, ?, ?, ?)");
  for (const job::TileRect& r : grid) {
    ins.bind(1, job).bind(2, r.index).bind(3, r.x0).bind(4, r.y0).bind(5, r.x1).bind(6, r.y1);
    ins.bind(7, to_string(TileState::kQueued));
    ins.run();
  }
}

std::optional<TileRow> Store::tile(const std::string& job, int index) {
  Stmt q(db_, std::string("SELECT ") + kTileColumns + " FROM tiles WHERE job=? AND idx=?");
  q.bind(1, job).bind(2, index);
  if (!q.step()) return std::nullopt;
  return read_tile(q);
}

std::optional<TileState> Store::tile_state(const std::string& job, int index) {
  Stmt q(db_, "SELECT state FROM tiles WHERE job=? AND idx=?");
  q.bind(1, job).bind(2, index);
  if (!q.step()) return std::nullopt;
  return state_column<TileState>(q, 0);
}

std::vector<TileRow> Store::tiles(const std::string& job) {
  Stmt q(db_, std::string("SELECT ") + kTileColumns + " FROM tiles WHERE job=? ORDER BY idx");
  q.bind(1, job);
  std::vector<TileRow> out;
  while (q.step()) out.push_back(read_tile(q));
  return out;
}

std::vector<TileState> Store::tile_states(const std::string& job) {
  Stmt q(db_, "SELECT state FROM tiles WHERE job=? ORDER BY idx");
  q.bind(1, job);
  std::vector<TileState> out;
  while (q.step()) out.push_back(state_column<TileState>(q, 0));
  return out;
}

std::map<TileState, int> Store::count_tiles_by_state(const std::string& job) {
  Stmt q(db_, "SELECT state, COUNT(*) FROM tiles WHERE job=? GROUP BY state");
  q.bind(1, job);
  return counts_by_state<TileState>(q);
}

std::map<TileState, int> Store::count_tiles_by_state() {
  Stmt q(db_, "SELECT state, COUNT(*) FROM tiles GROUP BY state");
  return counts_by_state<TileState>(q);
}

int Store::count_unfinished_tiles(const std::string& job) {
  Stmt q(db_, "SELECT COUNT(*) FROM tiles WHERE job=? AND state!=?");
  q.bind(1, job).bind(2, to_string(TileState::kDone));
  return count(q);
}

bool Store::has_unfinished_tiles(const std::string& job) {
  // One probe per state on the (job, state, idx) index: O(log n), where
  // counting them reads every tile of the job (20 ms of CPU per accepted
  // tile with 10^5 tiles queued; docs/results/farm.md).
  Stmt q(db_,
         "SELECT EXISTS(SELECT 1 FROM tiles WHERE job=?1 AND state IN (?2, ?3, ?4, ?5) LIMIT 1)");
  q.bind(1, job)
      .bind(2, to_string(TileState::kQueued))
      .bind(3, to_string(TileState::kLeased))
      .bind(4, to_string(TileState::kFailed))
      .bind(5, to_string(TileState::kCancelled));
  return count(q) != 0;
}

std::optional<double> Store::mean_tile_latency_ms(const std::string& job) {
  Stmt q(db_,
         "SELECT AVG(latency_ms) FROM tiles WHERE job=? AND state=? AND latency_ms IS NOT NULL");
  q.bind(1, job).bind(2, to_string(TileState::kDone));
  if (!q.step() || q.is_null(0)) return std::nullopt;
  return q.f64(0);
}

void Store::set_tile_state(const std::string& job, int index, TileState state) {
  Stmt(db_, "UPDATE tiles SET state=? WHERE job=? AND idx=?")
      .bind(1, to_string(state))
      .bind(2, job)
      .bind(3, index)
      .run();
}

void Store::mark_tile_leased(const std::string& job, int index) {
  Stmt(db_, "UPDATE tiles SET state=?, attempts=attempts+1 WHERE job=? AND idx=?")
      .bind(1, to_string(TileState::kLeased))
      .bind(2, job)
      .bind(3, index)
      .run();
}

bool Store::requeue_leased_tile(const std::string& job, int index) {
  Stmt(db_, "UPDATE tiles SET state=?1 WHERE job=?2 AND idx=?3 AND state=?4")
      .bind(1, to_string(TileState::kQueued))
      .bind(2, job)
      .bind(3, index)
      .bind(4, to_string(TileState::kLeased))
      .run();
  return db_.changes() != 0;
}

void Store::requeue_failed_tile(const std::string& job, int index) {
  Stmt(db_, "UPDATE tiles SET failures=failures+1, state=?1 WHERE job=?2 AND idx=?3 AND state=?4")
      .bind(1, to_string(TileState::kQueued))
      .bind(2, job)
      .bind(3, index)
      .bind(4, to_string(TileState::kLeased))
      .run();
}

void Store::cancel_open_tiles(const std::string& job) {
  Stmt(db_, "UPDATE tiles SET state=?1 WHERE job=?2 AND state IN (?3, ?4)")
      .bind(1, to_string(TileState::kCancelled))
      .bind(2, job)
      .bind(3, to_string(TileState::kQueued))
      .bind(4, to_string(TileState::kLeased))
      .run();
}

void Store::count_duplicate_result(const std::string& job, int index) {
  Stmt(db_, "UPDATE tiles SET results_received=results_received+1 WHERE job=? AND idx=?")
      .bind(1, job)
      .bind(2, index)
      .run();
}

void Store::mark_tile_done(const std::string& job, int index, const std::string& worker,
                           std::int64_t latency_ms) {
  Stmt(db_,
       "UPDATE tiles SET state=?1, done_by=?2, latency_ms=?3, "
       "results_received=results_received+1, results_accepted=1 WHERE job=?4 AND idx=?5")
      .bind(1, to_string(TileState::kDone))
      .bind(2, worker)
      .bind(3, latency_ms)
      .bind(4, job)
      .bind(5, index)
      .run();
}

// ----- results

void Store::put_result(const std::string& job, int tile, const std::string& pixels,
                       std::uint64_t checksum) {
  Stmt(db_, "INSERT OR REPLACE INTO results(job, tile, pixels, checksum) VALUES(?, ?, ?, ?)")
      .bind(1, job)
      .bind(2, tile)
      .bind_blob(3, pixels)
      .bind(4, static_cast<std::int64_t>(checksum))
      .run();
}

std::vector<TilePixels> Store::results(const std::string& job) {
  Stmt q(db_,
         "SELECT t.x0, t.y0, t.x1, t.y1, r.pixels, r.checksum, r.tile FROM results r JOIN tiles t "
         "ON t.job=r.job AND t.idx=r.tile WHERE r.job=?");
  q.bind(1, job);
  std::vector<TilePixels> out;
  while (q.step()) {
    out.push_back({q.i32(0), q.i32(1), q.i32(2), q.i32(3), q.blob(4),
                   static_cast<std::uint64_t>(q.i64(5)), q.i32(6)});
  }
  return out;
}

void Store::discard_result(const std::string& job, int tile) {
  Stmt(db_, "DELETE FROM results WHERE job=? AND tile=?").bind(1, job).bind(2, tile).run();
  Stmt(db_,
       "UPDATE tiles SET state=?1, results_accepted=0, done_by=NULL, latency_ms=NULL WHERE "
       "job=?2 AND idx=?3")
      .bind(1, to_string(TileState::kQueued))
      .bind(2, job)
      .bind(3, tile)
      .run();
}

void Store::reopen_job(const std::string& id) {
  Stmt(db_, "UPDATE jobs SET state=?1, finished_ms=NULL WHERE id=?2 AND state=?3")
      .bind(1, to_string(JobState::kRunning))
      .bind(2, id)
      .bind(3, to_string(JobState::kDone))
      .run();
}

// ----- leases

void Store::insert_lease(const LeaseRow& l) {
  Stmt(db_,
       "INSERT INTO leases(id, job, tile, worker, deadline_ms, attempt, granted_ms, state) "
       "VALUES(?, ?, ?, ?, ?, ?, ?, ?)")
      .bind(1, l.id)
      .bind(2, l.job)
      .bind(3, l.tile)
      .bind(4, l.worker)
      .bind(5, l.deadline_ms)
      .bind(6, l.attempt)
      .bind(7, l.granted_ms)
      .bind(8, to_string(l.state))
      .run();
}

std::optional<LeaseRow> Store::lease(const std::string& id) {
  Stmt q(db_, std::string("SELECT ") + kLeaseColumns + " FROM leases WHERE id=?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  return read_lease(q);
}

void Store::set_lease_state(const std::string& id, LeaseState state) {
  Stmt(db_, "UPDATE leases SET state=? WHERE id=?").bind(1, to_string(state)).bind(2, id).run();
}

void Store::set_lease_deadline(const std::string& id, std::int64_t deadline_ms) {
  Stmt(db_, "UPDATE leases SET deadline_ms=? WHERE id=?").bind(1, deadline_ms).bind(2, id).run();
}

std::vector<LeaseRow> Store::overdue_leases(std::int64_t now_ms) {
  Stmt q(db_,
         std::string("SELECT ") + kLeaseColumns + " FROM leases WHERE state=? AND deadline_ms<?");
  q.bind(1, to_string(LeaseState::kLive)).bind(2, now_ms);
  return read_leases(q);
}

std::vector<LeaseRow> Store::live_leases_of_worker(const std::string& worker) {
  Stmt q(db_, std::string("SELECT ") + kLeaseColumns + " FROM leases WHERE worker=? AND state=?");
  q.bind(1, worker).bind(2, to_string(LeaseState::kLive));
  return read_leases(q);
}

int Store::count_job_workers(const std::string& job) {
  Stmt q(db_, "SELECT COUNT(DISTINCT worker) FROM leases WHERE job=? AND state=?");
  q.bind(1, job).bind(2, to_string(LeaseState::kLive));
  return count(q);
}

void Store::cancel_live_leases(const std::string& job) {
  Stmt(db_, "UPDATE leases SET state=?1 WHERE job=?2 AND state=?3")
      .bind(1, to_string(LeaseState::kCancelled))
      .bind(2, job)
      .bind(3, to_string(LeaseState::kLive))
      .run();
}

// ----- workers

void Store::insert_worker(const NewWorker& w) {
  Stmt(db_,
       "INSERT INTO workers(id, name, threads, cache_bytes, build, registered_ms, last_seen_ms, "
       "state) VALUES(?, ?, ?, ?, ?, ?, ?, ?)")
      .bind(1, w.id)
      .bind(2, w.name)
      .bind(3, w.threads)
      .bind(4, w.cache_bytes)
      .bind(5, w.build)
      .bind(6, w.registered_ms)
      .bind(7, w.last_seen_ms)
      .bind(8, to_string(WorkerState::kAlive))
      .run();
}

std::optional<WorkerState> Store::worker_state(const std::string& id) {
  Stmt q(db_, "SELECT state FROM workers WHERE id=?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  return state_column<WorkerState>(q, 0);
}

void Store::touch_worker(const std::string& id, std::int64_t now_ms) {
  Stmt(db_, "UPDATE workers SET last_seen_ms=? WHERE id=?").bind(1, now_ms).bind(2, id).run();
}

void Store::mark_worker_gone(const std::string& id, std::int64_t now_ms) {
  Stmt(db_, "UPDATE workers SET state=?, last_seen_ms=? WHERE id=?")
      .bind(1, to_string(WorkerState::kGone))
      .bind(2, now_ms)
      .bind(3, id)
      .run();
}

int Store::count_workers_seen_since(std::int64_t since_ms) {
  Stmt q(db_, "SELECT COUNT(*) FROM workers WHERE state=? AND last_seen_ms>=?");
  q.bind(1, to_string(WorkerState::kAlive)).bind(2, since_ms);
  return count(q);
}

// ----- failure reasons

int Store::count_reason_workers(const std::string& job, const std::string& reason,
                                const std::string& worker) {
  Stmt(db_, "INSERT OR IGNORE INTO failure_reasons(job, reason, worker) VALUES(?, ?, ?)")
      .bind(1, job)
      .bind(2, reason)
      .bind(3, worker)
      .run();
  Stmt q(db_, "SELECT COUNT(*) FROM failure_reasons WHERE job=? AND reason=?");
  q.bind(1, job).bind(2, reason);
  return count(q);
}

// ----- blocklist

void Store::count_worker_failure(const std::string& job, const std::string& worker) {
  Stmt(db_,
       "INSERT INTO blocklist(job, worker, failures) VALUES(?, ?, 1) ON CONFLICT(job, worker) "
       "DO UPDATE SET failures=failures+1")
      .bind(1, job)
      .bind(2, worker)
      .run();
}

// ----- frames and the dashboard (farm-ui)

void Store::insert_frame_tiles(const std::string& job, const std::vector<job::TileRect>& grid,
                               const std::vector<int>& frames) {
  Stmt ins(db_,
           "INSERT INTO tiles(job, idx, x0, y0, x1, y1, state, frame) VALUES(?, ?, ?, ?, ?, ?, ?, "
           "?)");
  const int n = static_cast<int>(grid.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    for (const job::TileRect& r : grid) {
      ins.bind(1, job).bind(2, static_cast<int>(f) * n + r.index).bind(3, r.x0).bind(4, r.y0);
      ins.bind(5, r.x1).bind(6, r.y1).bind(7, to_string(TileState::kQueued)).bind(8, frames[f]);
      ins.run();
    }
  }
}

std::vector<TilePixels> Store::results_of_frame(const std::string& job, int frame) {
  Stmt q(db_,
         "SELECT t.x0, t.y0, t.x1, t.y1, r.pixels, r.checksum, r.tile FROM results r JOIN tiles t "
         "ON t.job=r.job AND t.idx=r.tile WHERE r.job=? AND t.frame=?");
  q.bind(1, job).bind(2, frame);
  std::vector<TilePixels> out;
  while (q.step()) {
    out.push_back({q.i32(0), q.i32(1), q.i32(2), q.i32(3), q.blob(4),
                   static_cast<std::uint64_t>(q.i64(5)), q.i32(6)});
  }
  return out;
}

int Store::tile_frame(const std::string& job, int index) {
  Stmt q(db_, "SELECT frame FROM tiles WHERE job=? AND idx=?");
  q.bind(1, job).bind(2, index);
  return q.step() ? q.i32(0) : 0;
}

void Store::set_tile_stats(const std::string& job, int index, double time_s,
                           std::int64_t range_evals, std::int64_t cache_hits,
                           std::int64_t cache_misses) {
  Stmt(db_,
       "UPDATE tiles SET time_s=?, range_evals=?, cache_hits=?, cache_misses=? WHERE job=? AND "
       "idx=?")
      .bind(1, time_s)
      .bind(2, range_evals)
      .bind(3, cache_hits)
      .bind(4, cache_misses)
      .bind(5, job)
      .bind(6, index)
      .run();
}

void Store::set_tile_error(const std::string& job, int index, const std::string& message) {
  Stmt(db_, "UPDATE tiles SET last_error=? WHERE job=? AND idx=?")
      .bind(1, message)
      .bind(2, job)
      .bind(3, index)
      .run();
}

std::vector<TileDetail> Store::tile_details(const std::string& job, std::optional<int> frame) {
  Stmt q(db_,
         "SELECT t.idx, t.frame, t.x0, t.y0, t.x1, t.y1, t.state, t.attempts, t.failures, "
         "COALESCE(t.done_by, ''), t.last_error, t.time_s, t.range_evals, t.cache_hits, "
         "t.cache_misses, t.latency_ms, (SELECT l.worker FROM leases l WHERE l.job=t.job AND "
         "l.tile=t.idx AND l.state=?2 LIMIT 1) FROM tiles t WHERE t.job=?1 AND (?3 = 0 OR "
         "t.frame=?4) ORDER BY t.idx");
  q.bind(1, job)
      .bind(2, to_string(LeaseState::kLive))
      .bind(3, frame ? 1 : 0)
      .bind(4, frame.value_or(0));
  std::vector<TileDetail> out;
  while (q.step()) {
    TileDetail d;
    d.index = q.i32(0);
    d.frame = q.i32(1);
    d.x0 = q.i32(2);
    d.y0 = q.i32(3);
    d.x1 = q.i32(4);
    d.y1 = q.i32(5);
    d.state = state_column<TileState>(q, 6);
    d.attempts = q.i32(7);
    d.failures = q.i32(8);
    d.done_by = q.text(9);
    d.last_error = q.text(10);
    if (!q.is_null(11)) d.time_s = q.f64(11);
    if (!q.is_null(12)) d.range_evals = q.i64(12);
    if (!q.is_null(13)) d.cache_hits = q.i64(13);
    if (!q.is_null(14)) d.cache_misses = q.i64(14);
    if (!q.is_null(15)) d.latency_ms = q.i64(15);
    if (!q.is_null(16)) d.leased_to = q.text(16);
    out.push_back(d);
  }
  return out;
}

std::vector<WorkerRow> Store::workers(int max_worker_failures) {
  Stmt q(db_,
         "SELECT w.id, w.name, w.state, w.threads, w.build, w.registered_ms, w.last_seen_ms, "
         "(SELECT COUNT(*) FROM tiles t WHERE t.done_by=w.id), "
         "(SELECT COALESCE(SUM(b.failures), 0) FROM blocklist b WHERE b.worker=w.id), "
         "(SELECT COUNT(*) FROM blocklist b WHERE b.worker=w.id AND b.failures>=?1), "
         "(SELECT l.job || ' ' || l.tile FROM leases l WHERE l.worker=w.id AND l.state=?2 "
         "ORDER BY l.granted_ms DESC LIMIT 1) FROM workers w ORDER BY w.registered_ms");
  q.bind(1, max_worker_failures).bind(2, to_string(LeaseState::kLive));
  std::vector<WorkerRow> out;
  while (q.step()) {
    WorkerRow w;
    w.id = q.text(0);
    w.name = q.text(1);
    w.state = state_column<WorkerState>(q, 2);
    w.threads = q.i32(3);
    w.build = q.text(4);
    w.registered_ms = q.i64(5);
    w.last_seen_ms = q.i64(6);
    w.tiles_done = q.i32(7);
    w.failures = q.i32(8);
    w.blocklisted_jobs = q.i32(9);
    if (!q.is_null(10)) {
      const std::string cur = q.text(10);
      const std::size_t sp = cur.find(' ');
      w.current_job = cur.substr(0, sp);
      w.current_tile = std::stoi(cur.substr(sp + 1));
    }
    out.push_back(w);
  }
  return out;
}

int Store::requeue_unfinished_tiles(const std::string& job) {
  Stmt(db_,
       "UPDATE tiles SET state=?1, attempts=0, failures=0, last_error='' WHERE job=?2 AND state "
       "IN (?3, ?4)")
      .bind(1, to_string(TileState::kQueued))
      .bind(2, job)
      .bind(3, to_string(TileState::kFailed))
      .bind(4, to_string(TileState::kCancelled))
      .run();
  const int requeued = static_cast<int>(db_.changes());
  for (const char* table : {"blocklist", "failure_reasons"})
    Stmt(db_, std::string("DELETE FROM ") + table + " WHERE job=?").bind(1, job).run();
  Stmt(db_,
       "UPDATE jobs SET state=CASE WHEN started_ms IS NULL THEN ?1 ELSE ?2 END, error='', "
       "finished_ms=NULL WHERE id=?3")
      .bind(1, to_string(JobState::kQueued))
      .bind(2, to_string(JobState::kRunning))
      .bind(3, job)
      .run();
  return requeued;
}

}  // namespace relief::coordinator
