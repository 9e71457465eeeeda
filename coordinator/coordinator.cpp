#include "coordinator/coordinator.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "coordinator/db.h"
#include "proto/job.h"
#include "proto/scene_shaders.h"

namespace relief::coordinator {

using nlohmann::json;

namespace {

constexpr const char* kSchema = R"sql(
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

// Upper bounds of the tile latency histogram, seconds.
const std::vector<double> kLatencyBounds = {0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300};

bool active_state(const std::string& s) { return s == "queued" || s == "running"; }

std::int64_t system_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string join_errors(const std::vector<scene::Error>& errors) {
  std::string out;
  std::size_t n = 0;
  for (const scene::Error& e : errors) {
    if (n == 20) {
      out += "; ... (" + std::to_string(errors.size() - n) + " more)";
      break;
    }
    if (!out.empty()) out += "; ";
    out += e.to_string();
    ++n;
  }
  return out;
}

ApiError scene_error(const std::vector<scene::Error>& errors) {
  ApiError e(400, "invalid_scene", errors.empty() ? "invalid scene" : join_errors(errors));
  if (!errors.empty()) e.path = errors.front().path;
  return e;
}

}  // namespace

struct Coordinator::Impl {
  explicit Impl(const Options& o)
      : opt(o), db(o.data_dir + "/relief.db"), rng(std::random_device{}()) {}

  const Options& opt;
  Db db;
  std::mutex mu;
  std::mt19937_64 rng;
  /// Each worker's affinity: the job it renders and the last tile it got.
  /// Soft state: lost on restart, rebuilt by the next leases.
  struct Cursor {
    std::string job;
    int last = -1;
  };
  std::map<std::string, Cursor> cursors;
  std::uint64_t expiries = 0, accepted = 0;
  std::vector<std::uint64_t> latency_hist = std::vector<std::uint64_t>(kLatencyBounds.size(), 0);
  std::uint64_t latency_count = 0;
  double latency_sum = 0;

  std::int64_t now() const { return opt.clock(); }

  std::string new_id(char prefix) {
    static const char* hex = "0123456789abcdef";
    std::uint64_t v = rng();
    std::string s(1, prefix);
    for (int i = 0; i < 16; ++i) s.push_back(hex[(v >> (4 * i)) & 15]);
    return s;
  }

  struct LeaseRow {
    std::string id, job, worker, state;
    int tile = 0, attempt = 0;
    std::int64_t deadline = 0, granted = 0;
  };
  std::optional<LeaseRow> lease_row(const std::string& id) {
    Stmt q(db,
           "SELECT job, tile, worker, deadline_ms, attempt, granted_ms, state FROM leases WHERE "
           "id=?");
    q.bind(1, id);
    if (!q.step()) return std::nullopt;
    LeaseRow r;
    r.id = id;
    r.job = q.text(0);
    r.tile = q.i32(1);
    r.worker = q.text(2);
    r.deadline = q.i64(3);
    r.attempt = q.i32(4);
    r.granted = q.i64(5);
    r.state = q.text(6);
    return r;
  }

  std::string job_state(const std::string& job) {
    Stmt q(db, "SELECT state FROM jobs WHERE id=?");
    q.bind(1, job);
    return q.step() ? q.text(0) : std::string();
  }

  std::string tile_state(const std::string& job, int tile) {
    Stmt q(db, "SELECT state FROM tiles WHERE job=? AND idx=?");
    q.bind(1, job).bind(2, tile);
    return q.step() ? q.text(0) : std::string();
  }

  void set_lease_state(const std::string& id, const char* state) {
    Stmt(db, "UPDATE leases SET state=? WHERE id=?").bind(1, state).bind(2, id).run();
  }

  void touch_worker(const std::string& worker) {
    Stmt(db, "UPDATE workers SET last_seen_ms=? WHERE id=?").bind(1, now()).bind(2, worker).run();
  }

  /// Ends a job early (failed or cancelled): live leases are cancelled (their
  /// next heartbeat says so) and tiles not done are dropped.
  void stop_job(const std::string& job, const char* state, const std::string& error) {
    Stmt(db, "UPDATE jobs SET state=?, error=?, finished_ms=? WHERE id=?")
        .bind(1, state)
        .bind(2, error)
        .bind(3, now())
        .bind(4, job)
        .run();
    Stmt(db, "UPDATE leases SET state='cancelled' WHERE job=? AND state='live'").bind(1, job).run();
    Stmt(db, "UPDATE tiles SET state='cancelled' WHERE job=? AND state IN ('queued','leased')")
        .bind(1, job)
        .run();
  }

  std::string tile_name(const std::string& job, int tile) {
    Stmt q(db, "SELECT x0, y0, x1, y1 FROM tiles WHERE job=? AND idx=?");
    q.bind(1, job).bind(2, tile);
    if (!q.step()) return "tile " + std::to_string(tile);
    return "tile " + std::to_string(tile) + " (" + std::to_string(q.i32(0)) + "," +
           std::to_string(q.i32(1)) + ")-(" + std::to_string(q.i32(2)) + "," +
           std::to_string(q.i32(3)) + ")";
  }

  /// Puts a tile held by a lease that ended unrendered back in the queue,
  /// or fails it (and its job) when it has been leased too often.
  void requeue(const std::string& job, int tile) {
    Stmt(db, "UPDATE tiles SET state='queued' WHERE job=? AND idx=? AND state='leased'")
        .bind(1, job)
        .bind(2, tile)
        .run();
    if (db.changes() == 0) return;
    Stmt q(db, "SELECT attempts FROM tiles WHERE job=? AND idx=?");
    q.bind(1, job).bind(2, tile);
    if (q.step() && q.i32(0) >= opt.max_tile_leases && active_state(job_state(job))) {
      Stmt(db, "UPDATE tiles SET state='failed' WHERE job=? AND idx=?")
          .bind(1, job)
          .bind(2, tile)
          .run();
      stop_job(job, "failed",
               tile_name(job, tile) + " was leased " + std::to_string(opt.max_tile_leases) +
                   " times without a result");
    }
  }

  /// A worker reported (or sent corrupt pixels for) a tile it held: counts a
  /// failure for the tile and for the worker on this job, re-queues the
  /// tile, and fails the job once the tile is past its retry limit.
  void record_failure(const LeaseRow& l, const std::string& message) {
    set_lease_state(l.id, "failed");
    Stmt(db,
         "UPDATE tiles SET failures=failures+1, state='queued' WHERE job=? AND idx=? AND "
         "state='leased'")
        .bind(1, l.job)
        .bind(2, l.tile)
        .run();
    Stmt(db,
         "INSERT INTO blocklist(job, worker, failures) VALUES(?, ?, 1) ON CONFLICT(job, worker) "
         "DO UPDATE SET failures=failures+1")
        .bind(1, l.job)
        .bind(2, l.worker)
        .run();
    Stmt q(db, "SELECT failures FROM tiles WHERE job=? AND idx=?");
    q.bind(1, l.job).bind(2, l.tile);
    int failures = q.step() ? q.i32(0) : 0;
    spdlog::warn("job {} tile {} failed on worker {} (failure {}): {}", l.job, l.tile, l.worker,
                 failures, message);
    if (failures >= opt.max_tile_failures && active_state(job_state(l.job))) {
      Stmt(db, "UPDATE tiles SET state='failed' WHERE job=? AND idx=?")
          .bind(1, l.job)
          .bind(2, l.tile)
          .run();
      stop_job(l.job, "failed",
               tile_name(l.job, l.tile) + " failed " + std::to_string(failures) +
                   " times; last error: " + message);
    }
  }

  int expire_locked() {
    std::vector<LeaseRow> gone;
    {
      Stmt q(db, "SELECT id, job, tile, worker FROM leases WHERE state='live' AND deadline_ms<?");
      q.bind(1, now());
      while (q.step()) {
        LeaseRow r;
        r.id = q.text(0);
        r.job = q.text(1);
        r.tile = q.i32(2);
        r.worker = q.text(3);
        gone.push_back(std::move(r));
      }
    }
    for (const LeaseRow& r : gone) {
      set_lease_state(r.id, "expired");
      requeue(r.job, r.tile);
      spdlog::info("lease {} (job {} tile {}, worker {}) expired; tile re-queued", r.id, r.job,
                   r.tile, r.worker);
    }
    expiries += gone.size();
    return static_cast<int>(gone.size());
  }

  /// The start of result, fail and release: overdue leases expired, the
  /// lease found (404 when never granted), its worker marked seen.
  LeaseRow begin_lease_call(const std::string& lease_id) {
    expire_locked();
    auto l = lease_row(lease_id);
    if (!l) throw ApiError(404, "unknown_lease", "no lease '" + lease_id + "'");
    touch_worker(l->worker);
    return *l;
  }

  bool worker_known(const std::string& worker) {
    Stmt q(db, "SELECT state FROM workers WHERE id=?");
    q.bind(1, worker);
    return q.step() && q.text(0) == "alive";
  }

  /// The tile a worker gets next from a job (see docs/http-api.md,
  /// "Scheduling"): the row-major successor of its last tile while that is
  /// queued; otherwise it steals from the longest run of queued tiles, at
  /// the run's start when nobody works just before it, else in its middle,
  /// the point farthest from the worker eating into the run from its start.
  int pick_tile(const std::string& job, const std::string& worker) {
    auto c = cursors.find(worker);
    if (c != cursors.end() && c->second.job == job) {
      Stmt q(db, "SELECT idx FROM tiles WHERE job=? AND idx=? AND state='queued'");
      q.bind(1, job).bind(2, c->second.last + 1);
      if (q.step()) return q.i32(0);
    }
    std::vector<char> st;
    {
      Stmt q(db, "SELECT idx, state FROM tiles WHERE job=? ORDER BY idx");
      q.bind(1, job);
      while (q.step()) {
        std::string s = q.text(1);
        st.push_back(s == "queued" ? 'q' : s == "leased" ? 'l' : 'o');
      }
    }
    int best_a = -1, best_len = 0;
    for (int i = 0, n = static_cast<int>(st.size()); i < n;) {
      if (st[i] != 'q') {
        ++i;
        continue;
      }
      int a = i;
      while (i < n && st[i] == 'q') ++i;
      if (i - a > best_len) {
        best_len = i - a;
        best_a = a;
      }
    }
    if (best_a < 0) return -1;
    if (best_a == 0 || st[best_a - 1] != 'l') return best_a;
    return best_a + best_len / 2;
  }

  wire::JobStatus status(const std::string& id) {
    Stmt q(db,
           "SELECT state, name, priority, width, height, error, content_hash, spec_bytes, "
           "created_ms, started_ms, finished_ms FROM jobs WHERE id=?");
    q.bind(1, id);
    if (!q.step()) throw ApiError(404, "not_found", "no job '" + id + "'");
    wire::JobStatus s;
    s.set_id(id);
    s.set_state(q.text(0));
    s.set_name(q.text(1));
    s.set_priority(q.i32(2));
    s.set_width(q.i32(3));
    s.set_height(q.i32(4));
    s.set_error(q.text(5));
    s.set_content_hash(q.text(6));
    s.set_spec_bytes(q.i64(7));
    s.set_created_unix_ms(q.i64(8));
    s.set_started_unix_ms(q.is_null(9) ? 0 : q.i64(9));
    s.set_finished_unix_ms(q.is_null(10) ? 0 : q.i64(10));
    int total = 0;
    {
      Stmt c(db, "SELECT state, COUNT(*) FROM tiles WHERE job=? GROUP BY state");
      c.bind(1, id);
      while (c.step()) {
        std::string st = c.text(0);
        int n = c.i32(1);
        total += n;
        if (st == "queued") s.set_tiles_queued(n);
        if (st == "leased") s.set_tiles_running(n);
        if (st == "done") s.set_tiles_done(n);
        if (st == "failed") s.set_tiles_failed(n);
      }
    }
    s.set_tiles_total(total);
    s.set_progress(total ? static_cast<double>(s.tiles_done()) / total : 0.0);
    {
      Stmt w(db, "SELECT COUNT(DISTINCT worker) FROM leases WHERE job=? AND state='live'");
      w.bind(1, id);
      s.set_workers(w.step() ? w.i32(0) : 0);
    }
    double eta = -1;
    if (s.state() == "done") {
      eta = 0;
    } else if (active_state(s.state())) {
      Stmt m(db,
             "SELECT AVG(latency_ms) FROM tiles WHERE job=? AND state='done' AND latency_ms IS "
             "NOT NULL");
      m.bind(1, id);
      if (m.step() && !m.is_null(0)) {
        int remaining = total - s.tiles_done();
        eta = m.f64(0) / 1000.0 * remaining / std::max(1, s.workers());
      }
    }
    s.set_eta_s(eta);
    return s;
  }
};

Coordinator::Coordinator(Options opt) : opt_(std::move(opt)) {
  if (!opt_.clock) opt_.clock = system_ms;
  std::filesystem::create_directories(opt_.data_dir);
  // Two coordinators on one store would lease every tile twice. The lock
  // goes with the process, so a killed coordinator does not hold it.
  const std::string lock_path = opt_.data_dir + "/relief.lock";
  lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) throw std::runtime_error("cannot open " + lock_path);
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw std::runtime_error("another relief-coordinator is using " + opt_.data_dir);
  }
  impl_ = std::make_unique<Impl>(opt_);
  Db& db = impl_->db;
  db.exec("PRAGMA journal_mode=WAL");
  // NORMAL: a commit survives the process being killed (the WAL is in the
  // OS page cache); only a power loss could drop the last commits.
  db.exec("PRAGMA synchronous=NORMAL");
  db.exec(kSchema);
  std::lock_guard lock(impl_->mu);
  Txn t(db);
  int n = impl_->expire_locked();
  t.commit();
  Stmt q(db, "SELECT COUNT(*) FROM jobs WHERE state IN ('queued','running')");
  int active = q.step() ? q.i32(0) : 0;
  spdlog::info("store {}/relief.db open: {} active jobs, {} stale leases expired", opt_.data_dir,
               active, n);
}

Coordinator::~Coordinator() {
  impl_.reset();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

wire::JobStatus Coordinator::submit(const std::string& body) {
  std::vector<scene::Error> errors;
  json j = json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    // parse_scene words the JSON error (with its position) as it does for files.
    scene::parse_scene(body, "", errors, opt_.limits);
    if (errors.empty()) errors.push_back({"", "the body must be a JSON object (a scene)"});
    throw scene_error(errors);
  }
  std::string name;
  int priority = 0;
  if (auto it = j.find("job"); it != j.end()) {
    const json& jo = *it;
    if (!jo.is_object()) throw scene_error({{"job", "must be an object"}});
    for (auto f = jo.begin(); f != jo.end(); ++f) {
      if (f.key() == "name") {
        if (!f->is_string()) throw scene_error({{"job.name", "must be a string"}});
        name = f->get<std::string>();
        if (name.size() > 1024) throw scene_error({{"job.name", "longer than 1024 bytes"}});
      } else if (f.key() == "priority") {
        // Compared as double: a huge unsigned value must not wrap into range.
        if (!f->is_number_integer() || f->get<double>() < -1000000 || f->get<double>() > 1000000)
          throw scene_error({{"job.priority", "must be an integer in [-1000000, 1000000]"}});
        priority = f->get<int>();
      } else {
        throw scene_error({{"job." + f.key(), "unknown field"}});
      }
    }
    j.erase(it);
  }
  // Canonical form: shaders inline, unused ones dropped; paths are refused.
  auto canonical = job::inline_scene(j.dump(), "", errors, opt_.limits);
  if (!canonical) throw scene_error(errors);
  auto sc = scene::parse_scene(*canonical, "", errors, opt_.limits);
  if (!sc) throw scene_error(errors);
  std::vector<scene::ShaderError> serr = scene::check_shaders(*sc);
  if (!serr.empty()) {
    const scene::ShaderError& e = serr.front();
    ApiError err(400, "shader_syntax", e.path + ": " + e.text);
    err.line = e.line;
    err.column = e.column;
    err.file = e.file;
    err.path = e.path;
    throw err;
  }
  const int w = sc->camera.width, h = sc->camera.height, tile = sc->render.tile;
  std::vector<job::TileRect> grid = job::tile_grid(w, h, tile);
  if (grid.empty()) throw scene_error({{"render.tile", "the image has no tiles"}});
  if (static_cast<long long>(grid.size()) > opt_.max_tiles_per_job) {
    throw scene_error(
        {{"render.tile", std::to_string(grid.size()) + " tiles; a job may have " +
                             std::to_string(opt_.max_tiles_per_job) + " (use a larger tile)"}});
  }
  wire::JobSpec spec;
  spec.set_scene(*canonical);
  const std::string hash = job::sha256_hex(*canonical);

  std::lock_guard lock(impl_->mu);
  Db& db = impl_->db;
  std::string id = impl_->new_id('j');
  Txn t(db);
  Stmt(db,
       "INSERT INTO jobs(id, state, priority, name, scene, content_hash, spec_bytes, width, "
       "height, tile, created_ms) VALUES(?, 'queued', ?, ?, ?, ?, ?, ?, ?, ?, ?)")
      .bind(1, id)
      .bind(2, priority)
      .bind(3, name)
      .bind(4, *canonical)
      .bind(5, hash)
      .bind(6, static_cast<std::int64_t>(spec.ByteSizeLong()))
      .bind(7, w)
      .bind(8, h)
      .bind(9, tile)
      .bind(10, impl_->now())
      .run();
  Stmt ins(db,
           "INSERT INTO tiles(job, idx, x0, y0, x1, y1, state) VALUES(?, ?, ?, ?, ?, ?, 'queued')");
  for (const job::TileRect& r : grid) {
    ins.bind(1, id).bind(2, r.index).bind(3, r.x0).bind(4, r.y0).bind(5, r.x1).bind(6, r.y1);
    ins.run();
  }
  t.commit();
  spdlog::info("job {} '{}' queued: {}x{}, {} tiles of {}, priority {}, spec {} bytes", id, name, w,
               h, grid.size(), tile, priority, spec.ByteSizeLong());
  return impl_->status(id);
}

std::vector<wire::JobStatus> Coordinator::list_jobs() {
  std::lock_guard lock(impl_->mu);
  std::vector<std::string> ids;
  {
    Stmt q(impl_->db, "SELECT id FROM jobs ORDER BY seq");
    while (q.step()) ids.push_back(q.text(0));
  }
  std::vector<wire::JobStatus> out;
  for (const std::string& id : ids) out.push_back(impl_->status(id));
  return out;
}

wire::JobStatus Coordinator::job(const std::string& id) {
  std::lock_guard lock(impl_->mu);
  return impl_->status(id);
}

std::vector<TileInfo> Coordinator::tiles(const std::string& id) {
  std::lock_guard lock(impl_->mu);
  if (impl_->job_state(id).empty()) throw ApiError(404, "not_found", "no job '" + id + "'");
  Stmt q(impl_->db,
         "SELECT idx, state, attempts, failures, results_received, results_accepted FROM tiles "
         "WHERE job=? ORDER BY idx");
  q.bind(1, id);
  std::vector<TileInfo> out;
  while (q.step()) {
    TileInfo t;
    t.index = q.i32(0);
    t.state = q.text(1);
    t.attempts = q.i32(2);
    t.failures = q.i32(3);
    t.results_received = q.i32(4);
    t.results_accepted = q.i32(5);
    out.push_back(std::move(t));
  }
  return out;
}

wire::JobStatus Coordinator::cancel(const std::string& id) {
  std::lock_guard lock(impl_->mu);
  Txn t(impl_->db);
  std::string st = impl_->job_state(id);
  if (st.empty()) throw ApiError(404, "not_found", "no job '" + id + "'");
  if (!active_state(st)) {
    throw ApiError(409, "conflict", "job '" + id + "' is already " + st);
  }
  impl_->stop_job(id, "cancelled", "cancelled by a client");
  t.commit();
  spdlog::info("job {} cancelled", id);
  return impl_->status(id);
}

Assembled Coordinator::assemble(const std::string& id) {
  struct Piece {
    int x0, y0, x1, y1;
    std::string pixels;
  };
  std::vector<Piece> pieces;
  Assembled out;
  {
    std::lock_guard lock(impl_->mu);
    Stmt q(impl_->db, "SELECT width, height, state FROM jobs WHERE id=?");
    q.bind(1, id);
    if (!q.step()) throw ApiError(404, "not_found", "no job '" + id + "'");
    out.image.width = q.i32(0);
    out.image.height = q.i32(1);
    out.complete = q.text(2) == "done";
    Stmt r(impl_->db,
           "SELECT t.x0, t.y0, t.x1, t.y1, r.pixels FROM results r JOIN tiles t ON t.job=r.job "
           "AND t.idx=r.tile WHERE r.job=?");
    r.bind(1, id);
    while (r.step()) pieces.push_back({r.i32(0), r.i32(1), r.i32(2), r.i32(3), r.blob(4)});
  }
  image::Image& img = out.image;
  constexpr int C = image::Image::kChannels;
  img.pixels.assign(static_cast<std::size_t>(img.width) * img.height * C, 0.0f);
  // Pixels no tile has covered yet: nothing hit (Z = +inf, A = 0), as the
  // renderer writes a miss.
  for (std::size_t i = 4; i < img.pixels.size(); i += C)
    img.pixels[i] = std::numeric_limits<float>::infinity();
  std::vector<float> px;
  for (const Piece& p : pieces) {
    const int tw = p.x1 - p.x0, th = p.y1 - p.y0;
    if (!job::decode_floats(p.pixels, px) || px.size() != static_cast<std::size_t>(tw) * th * C)
      continue;  // verified at upload; never expected
    for (int y = 0; y < th; ++y) {
      std::memcpy(img.at(p.x0, p.y0 + y), &px[static_cast<std::size_t>(y) * tw * C],
                  sizeof(float) * tw * C);
    }
  }
  return out;
}

wire::RegistrationReply Coordinator::register_worker(const wire::WorkerRegistration& reg) {
  if (reg.protocol_version() != wire::PROTOCOL_VERSION) {
    throw ApiError(409, "protocol_version",
                   "worker speaks protocol version " + std::to_string(reg.protocol_version()) +
                       "; this coordinator speaks version " +
                       std::to_string(wire::PROTOCOL_VERSION));
  }
  std::lock_guard lock(impl_->mu);
  Db& db = impl_->db;
  std::string id = impl_->new_id('w');
  Txn t(db);
  Stmt(db,
       "INSERT INTO workers(id, name, threads, cache_bytes, build, registered_ms, last_seen_ms, "
       "state) VALUES(?, ?, ?, ?, ?, ?, ?, 'alive')")
      .bind(1, id)
      .bind(2, reg.name().substr(0, 256))
      .bind(3, reg.threads())
      .bind(4, static_cast<std::int64_t>(reg.cache_bytes()))
      .bind(5, reg.build().substr(0, 256))
      .bind(6, impl_->now())
      .bind(7, impl_->now())
      .run();
  t.commit();
  spdlog::info("worker {} registered: '{}', {} threads, build '{}'", id, reg.name(), reg.threads(),
               reg.build());
  wire::RegistrationReply r;
  r.set_worker_id(id);
  r.set_protocol_version(wire::PROTOCOL_VERSION);
  r.set_heartbeat_interval_ms(opt_.heartbeat_interval_ms);
  r.set_lease_timeout_ms(opt_.lease_timeout_ms);
  return r;
}

void Coordinator::deregister_worker(const std::string& worker_id) {
  std::lock_guard lock(impl_->mu);
  Db& db = impl_->db;
  Txn t(db);
  if (!impl_->worker_known(worker_id))
    throw ApiError(404, "unknown_worker", "no worker '" + worker_id + "'");
  struct Held {
    std::string lease, job;
    int tile;
  };
  std::vector<Held> held;
  {
    Stmt q(db, "SELECT id, job, tile FROM leases WHERE worker=? AND state='live'");
    q.bind(1, worker_id);
    while (q.step()) held.push_back({q.text(0), q.text(1), q.i32(2)});
  }
  for (const Held& h : held) {
    impl_->set_lease_state(h.lease, "released");
    impl_->requeue(h.job, h.tile);
  }
  Stmt(db, "UPDATE workers SET state='gone', last_seen_ms=? WHERE id=?")
      .bind(1, impl_->now())
      .bind(2, worker_id)
      .run();
  t.commit();
  impl_->cursors.erase(worker_id);
  spdlog::info("worker {} deregistered; {} leases re-queued", worker_id, held.size());
}

wire::JobSpec Coordinator::spec(const std::string& content_hash) {
  std::lock_guard lock(impl_->mu);
  Stmt q(impl_->db, "SELECT scene FROM jobs WHERE content_hash=? ORDER BY seq DESC LIMIT 1");
  q.bind(1, content_hash);
  if (!q.step()) throw ApiError(404, "not_found", "no job spec with hash '" + content_hash + "'");
  wire::JobSpec s;
  s.set_scene(q.text(0));
  return s;
}

std::optional<wire::Lease> Coordinator::lease(const wire::LeaseRequest& req) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  Db& db = m.db;
  Txn t(db);
  m.expire_locked();
  const std::string& worker = req.worker_id();
  if (!m.worker_known(worker))
    throw ApiError(404, "unknown_worker", "no worker '" + worker + "'; register again");
  m.touch_worker(worker);

  struct Cand {
    std::string id, hash;
    int priority;
    std::int64_t seq;
  };
  std::vector<Cand> cands;
  {
    Stmt q(db,
           "SELECT j.id, j.content_hash, j.priority, j.seq FROM jobs j WHERE j.state IN "
           "('queued','running') AND NOT EXISTS (SELECT 1 FROM blocklist b WHERE b.job=j.id AND "
           "b.worker=?1 AND b.failures>=?2) AND EXISTS (SELECT 1 FROM tiles t WHERE t.job=j.id "
           "AND t.state='queued')");
    q.bind(1, worker).bind(2, opt_.max_worker_failures);
    while (q.step()) cands.push_back({q.text(0), q.text(1), q.i32(2), q.i64(3)});
  }
  if (cands.empty()) {
    t.commit();  // the expiries and last_seen
    return std::nullopt;
  }
  // Priority first; within a priority the job the worker is on, then jobs
  // whose spec it holds, then FIFO.
  const std::string affinity = m.cursors.count(worker) ? m.cursors[worker].job : std::string();
  auto cached = [&](const std::string& h) {
    return std::find(req.cached_specs().begin(), req.cached_specs().end(), h) !=
           req.cached_specs().end();
  };
  auto key = [&](const Cand& c) {
    return std::make_tuple(-c.priority, c.id == affinity ? 0 : 1, cached(c.hash) ? 0 : 1, c.seq);
  };
  const Cand& best = *std::min_element(
      cands.begin(), cands.end(), [&](const Cand& a, const Cand& b) { return key(a) < key(b); });
  int tile = m.pick_tile(best.id, worker);
  if (tile < 0) {
    t.commit();
    return std::nullopt;
  }
  Stmt(db, "UPDATE tiles SET state='leased', attempts=attempts+1 WHERE job=? AND idx=?")
      .bind(1, best.id)
      .bind(2, tile)
      .run();
  Stmt q(db, "SELECT x0, y0, x1, y1, attempts FROM tiles WHERE job=? AND idx=?");
  q.bind(1, best.id).bind(2, tile);
  if (!q.step()) throw DbError("tile vanished");
  wire::Lease l;
  l.set_lease_id(m.new_id('l'));
  wire::TileTask* task = l.mutable_task();
  task->set_job_id(best.id);
  task->set_tile_index(tile);
  task->set_x0(q.i32(0));
  task->set_y0(q.i32(1));
  task->set_x1(q.i32(2));
  task->set_y1(q.i32(3));
  task->set_content_hash(best.hash);
  l.set_attempt(q.i32(4));
  const std::int64_t now = m.now();
  l.set_deadline_unix_ms(now + opt_.lease_timeout_ms);
  Stmt(db,
       "INSERT INTO leases(id, job, tile, worker, deadline_ms, attempt, granted_ms, state) "
       "VALUES(?, ?, ?, ?, ?, ?, ?, 'live')")
      .bind(1, l.lease_id())
      .bind(2, best.id)
      .bind(3, tile)
      .bind(4, worker)
      .bind(5, l.deadline_unix_ms())
      .bind(6, l.attempt())
      .bind(7, now)
      .run();
  Stmt(db,
       "UPDATE jobs SET state='running', started_ms=COALESCE(started_ms, ?) WHERE id=? AND "
       "state='queued'")
      .bind(1, now)
      .bind(2, best.id)
      .run();
  t.commit();
  m.cursors[worker] = {best.id, tile};
  spdlog::debug("lease {}: job {} tile {} to worker {} (attempt {})", l.lease_id(), best.id, tile,
                worker, l.attempt());
  return l;
}

wire::HeartbeatReply Coordinator::heartbeat(const std::string& lease_id,
                                            const wire::Heartbeat& hb) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  Txn t(m.db);
  m.expire_locked();
  if (!hb.worker_id().empty()) m.touch_worker(hb.worker_id());
  wire::HeartbeatReply r;
  auto l = m.lease_row(lease_id);
  if (!l || l->state != "live") {
    r.set_cancel(true);
  } else if (!active_state(m.job_state(l->job)) || m.tile_state(l->job, l->tile) != "leased") {
    // The job ended, or a late result from an earlier lease finished the tile.
    m.set_lease_state(l->id, "cancelled");
    r.set_cancel(true);
  } else {
    const std::int64_t deadline = m.now() + opt_.lease_timeout_ms;
    Stmt(m.db, "UPDATE leases SET deadline_ms=? WHERE id=?")
        .bind(1, deadline)
        .bind(2, lease_id)
        .run();
    r.set_deadline_unix_ms(deadline);
  }
  t.commit();
  return r;
}

wire::TileResultReply Coordinator::result(const std::string& lease_id, const wire::TileResult& r) {
  // The checksum is the costly part: outside the lock.
  const bool checksum_ok = job::checksum(r.pixels()) == r.checksum();
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  Db& db = m.db;
  Txn t(db);
  const Impl::LeaseRow l = m.begin_lease_call(lease_id);
  wire::TileResultReply reply;
  reply.set_accepted(false);
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  std::string tstate;
  {
    Stmt q(db, "SELECT x0, y0, x1, y1, state FROM tiles WHERE job=? AND idx=?");
    q.bind(1, l.job).bind(2, l.tile);
    if (!q.step()) throw DbError("lease without a tile");
    x0 = q.i32(0);
    y0 = q.i32(1);
    x1 = q.i32(2);
    y1 = q.i32(3);
    tstate = q.text(4);
  }
  const int w = x1 - x0, h = y1 - y0;
  std::string bad;
  if (r.width() != w || r.height() != h) {
    bad = "tile is " + std::to_string(w) + "x" + std::to_string(h) + ", result is " +
          std::to_string(r.width()) + "x" + std::to_string(r.height());
  } else if (r.channels() != image::Image::kChannels) {
    bad = "channels must be 9, got " + std::to_string(r.channels());
  } else if (r.pixels().size() != static_cast<std::size_t>(w) * h * 9 * sizeof(float)) {
    bad = "pixels hold " + std::to_string(r.pixels().size()) + " bytes, expected " +
          std::to_string(static_cast<std::size_t>(w) * h * 9 * sizeof(float));
  } else if (!checksum_ok) {
    bad = "checksum mismatch";
  }
  if (!bad.empty()) {
    if (l.state == "live") m.record_failure(l, "bad tile: " + bad);
    t.commit();
    throw ApiError(422, "bad_tile",
                   "job " + l.job + " tile " + std::to_string(l.tile) + ": " + bad);
  }
  if (tstate == "done") {
    // Already done (a late duplicate): counted, not stored.
    Stmt(db, "UPDATE tiles SET results_received=results_received+1 WHERE job=? AND idx=?")
        .bind(1, l.job)
        .bind(2, l.tile)
        .run();
    if (l.state == "live") m.set_lease_state(l.id, "done");
    t.commit();
    spdlog::info("duplicate result for job {} tile {} from lease {} ignored", l.job, l.tile, l.id);
    return reply;
  }
  if (!active_state(m.job_state(l.job)) || (tstate != "queued" && tstate != "leased")) {
    // The job was cancelled or failed: the work is no longer wanted.
    if (l.state == "live") m.set_lease_state(l.id, "cancelled");
    t.commit();
    return reply;
  }
  const std::int64_t now = m.now();
  const std::int64_t latency = std::max<std::int64_t>(0, now - l.granted);
  Stmt(db, "INSERT OR REPLACE INTO results(job, tile, pixels, checksum) VALUES(?, ?, ?, ?)")
      .bind(1, l.job)
      .bind(2, l.tile)
      .bind_blob(3, r.pixels())
      .bind(4, static_cast<std::int64_t>(r.checksum()))
      .run();
  Stmt(db,
       "UPDATE tiles SET state='done', done_by=?, latency_ms=?, "
       "results_received=results_received+1, results_accepted=1 WHERE job=? AND idx=?")
      .bind(1, l.worker)
      .bind(2, latency)
      .bind(3, l.job)
      .bind(4, l.tile)
      .run();
  m.set_lease_state(l.id, "done");
  Stmt left(db, "SELECT COUNT(*) FROM tiles WHERE job=? AND state!='done'");
  left.bind(1, l.job);
  const bool finished = left.step() && left.i64(0) == 0;
  if (finished) {
    Stmt(db, "UPDATE jobs SET state='done', finished_ms=? WHERE id=?")
        .bind(1, now)
        .bind(2, l.job)
        .run();
  }
  t.commit();
  reply.set_accepted(true);
  m.accepted++;
  const double sec = latency / 1000.0;
  for (std::size_t i = 0; i < kLatencyBounds.size(); ++i)
    if (sec <= kLatencyBounds[i]) m.latency_hist[i]++;
  m.latency_count++;
  m.latency_sum += sec;
  if (finished) spdlog::info("job {} done", l.job);
  return reply;
}

void Coordinator::fail(const std::string& lease_id, const wire::TileFailure& f) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  Txn t(m.db);
  const Impl::LeaseRow l = m.begin_lease_call(lease_id);
  if (l.state == "live") m.record_failure(l, f.message().substr(0, 4096));
  t.commit();
}

void Coordinator::release(const std::string& lease_id, const wire::LeaseRelease&) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  Txn t(m.db);
  const Impl::LeaseRow l = m.begin_lease_call(lease_id);
  if (l.state == "live") {
    m.set_lease_state(l.id, "released");
    m.requeue(l.job, l.tile);
  }
  t.commit();
  m.cursors.erase(l.worker);
}

int Coordinator::expire_leases() {
  std::lock_guard lock(impl_->mu);
  Txn t(impl_->db);
  int n = impl_->expire_locked();
  t.commit();
  return n;
}

Metrics Coordinator::metrics() {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  Metrics out;
  for (const char* s : {"queued", "running", "done", "failed", "cancelled"}) out.jobs[s] = 0;
  for (const char* s : {"queued", "running", "done", "failed"}) out.tiles[s] = 0;
  {
    Stmt q(m.db, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
    while (q.step()) out.jobs[q.text(0)] = q.i32(1);
  }
  {
    Stmt q(m.db,
           "SELECT state, COUNT(*) FROM tiles WHERE state IN ('queued','leased','done','failed') "
           "GROUP BY state");
    while (q.step()) out.tiles[q.text(0) == "leased" ? "running" : q.text(0)] = q.i32(1);
  }
  {
    Stmt q(m.db, "SELECT COUNT(*) FROM workers WHERE state='alive' AND last_seen_ms>=?");
    q.bind(1, m.now() - 9 * static_cast<std::int64_t>(opt_.heartbeat_interval_ms));
    out.workers_alive = q.step() ? q.i32(0) : 0;
  }
  out.lease_expiries_total = m.expiries;
  out.tiles_accepted_total = m.accepted;
  out.latency_bounds = kLatencyBounds;
  out.latency_buckets = m.latency_hist;
  out.latency_count = m.latency_count;
  out.latency_sum_s = m.latency_sum;
  return out;
}

}  // namespace relief::coordinator
