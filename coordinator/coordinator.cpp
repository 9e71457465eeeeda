// The coordinator's policy over its store (store.h): which job and tile a
// worker leases next, when a lease expires, when a tile or a job fails, and
// what a result must be to be accepted; plus the job status and the image
// assembled from accepted tiles. Every public call takes the one mutex and,
// where it changes state, runs as one store transaction.
#include "coordinator/coordinator.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/random.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "coordinator/blob_store.h"
#include "coordinator/store.h"
#include "proto/job.h"
#include "proto/scene_shaders.h"

namespace relief::coordinator {

using nlohmann::json;

namespace {

// Upper bounds of the tile latency histogram, seconds.
const std::vector<double> kLatencyBounds = {0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300};

/// Scene errors listed in one invalid_scene message; the rest are counted.
constexpr std::size_t kMaxListedErrors = 20;
/// The "job" object's limits.
constexpr std::size_t kMaxJobNameBytes = 1024;
constexpr double kMaxPriority = 1000000;
/// Worker-supplied text kept in the store and the log.
constexpr std::size_t kMaxWorkerTextBytes = 256;
constexpr std::size_t kMaxFailureMessageBytes = 4096;
/// Hex digits after the one-letter prefix of a job, lease or worker id.
constexpr int kIdHexDigits = 16;
/// /metrics counts a worker alive while it was seen within this many
/// heartbeat intervals.
constexpr std::int64_t kAliveHeartbeatIntervals = 9;
/// Bytes of a failure reason kept for the poison-job rule.
constexpr std::size_t kMaxReasonBytes = 200;
constexpr double kMsPerDay = 86400000.0;
/// A tile result carries the renderer's channels.
constexpr int kResultChannels = image::Image::kChannels;
constexpr double kMsPerSecond = 1000.0;

std::int64_t system_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// Worker-supplied text made safe for one log line and the store: control
/// characters (a newline would start a forged log line) become \xNN.
std::string escape_text(const std::string& s, std::size_t max_bytes) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char ch : s.substr(0, max_bytes)) {
    if (ch < 0x20 || ch == 0x7f) {
      out += "\\x";
      out += hex[ch >> 4];
      out += hex[ch & 15];
    } else {
      out += static_cast<char>(ch);
    }
  }
  return out;
}

/// What the poison-job rule compares: a failure message's first line
/// without its digits, so that the same fault on two tiles (whose
/// coordinates differ) counts as one reason.
std::string failure_reason(const std::string& message) {
  std::string out;
  for (char ch : message.substr(0, message.find('\n'))) {
    if (out.size() == kMaxReasonBytes) break;
    out += (ch >= '0' && ch <= '9') ? '#' : ch;
  }
  return out;
}

std::string join_errors(const std::vector<scene::Error>& errors) {
  std::string out;
  std::size_t n = 0;
  for (const scene::Error& e : errors) {
    if (n == kMaxListedErrors) {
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

ApiError not_found_job(const std::string& id) {
  return ApiError(404, "not_found", "no job '" + id + "'");
}

/// Takes the lock that makes a coordinator the only one on its store; the
/// lock goes with the process, so a killed coordinator does not hold it.
int lock_data_dir(const std::string& data_dir) {
  const std::string lock_path = data_dir + "/relief.lock";
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot open " + lock_path);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    throw std::runtime_error("another relief-coordinator is using " + data_dir);
  }
  return fd;
}

// ----- submit's steps

/// The body as a JSON object, or the invalid_scene error parse_scene words
/// for it (with its position), as it does for files.
json parse_scene_object(const std::string& body, const scene::Limits& limits) {
  // Depth, duplicate keys and overflowing numbers first: nothing recursive
  // may see a body nested 70,000 deep.
  if (std::vector<scene::Error> pre; !scene::check_json(body, pre, limits)) throw scene_error(pre);
  json j = json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    std::vector<scene::Error> errors;
    scene::parse_scene(body, "", errors, limits);
    if (errors.empty()) errors.push_back({"", "the body must be a JSON object (a scene)"});
    throw scene_error(errors);
  }
  return j;
}

/// The optional "job" object of a submission.
struct JobFields {
  std::string name;
  int priority = 0;
};

std::string read_job_name(const json& v) {
  if (!v.is_string()) throw scene_error({{"job.name", "must be a string"}});
  std::string name = v.get<std::string>();
  if (name.size() > kMaxJobNameBytes)
    throw scene_error({{"job.name", "longer than " + std::to_string(kMaxJobNameBytes) + " bytes"}});
  return name;
}

int read_job_priority(const json& v, int max_priority) {
  // Compared as double: a huge unsigned value must not wrap into range.
  if (!v.is_number_integer() || v.get<double>() < -kMaxPriority || v.get<double>() > kMaxPriority)
    throw scene_error({{"job.priority", "must be an integer in [-1000000, 1000000]"}});
  if (v.get<double>() > max_priority) {
    ApiError e(403, "priority_not_allowed",
               "job.priority " + std::to_string(v.get<int>()) + " is above " +
                   std::to_string(max_priority) +
                   ", the highest a client token may set; an operator token may set up to 1000000");
    e.path = "job.priority";
    throw e;
  }
  return v.get<int>();
}

/// Reads the "job" object and removes it, leaving the scene.
JobFields take_job_fields(json& j, int max_priority) {
  JobFields out;
  auto it = j.find("job");
  if (it == j.end()) return out;
  const json& jo = *it;
  if (!jo.is_object()) throw scene_error({{"job", "must be an object"}});
  for (auto f = jo.begin(); f != jo.end(); ++f) {
    if (f.key() == "name") {
      out.name = read_job_name(*f);
    } else if (f.key() == "priority") {
      out.priority = read_job_priority(*f, max_priority);
    } else {
      throw scene_error({{"job." + f.key(), "unknown field"}});
    }
  }
  j.erase(it);
  return out;
}

/// The first shader that does not compile, as a shader_syntax error.
void check_scene_shaders(const scene::Scene& sc) {
  std::vector<scene::ShaderError> serr = scene::check_shaders(sc);
  if (!serr.empty()) {
    const scene::ShaderError& e = serr.front();
    ApiError err(400, "shader_syntax", e.path + ": " + e.text);
    err.line = e.line;
    err.column = e.column;
    err.file = e.file;
    err.path = e.path;
    throw err;
  }
}

/// The job's blobs (docs/http-api.md, "Blobs"): every texture a shader
/// names must be listed under "textures" with its blob, every mesh must name
/// one, and every blob named must be in the store with its size. Returns the
/// blobs' hashes.
std::vector<std::string> check_scene_blobs(scene::Scene& sc, BlobStore* blobs) {
  std::vector<std::string> shas;
  for (const auto& [name, ref] : sc.textures) {
    if (ref.blob.empty()) continue;
    auto info = blobs ? blobs->info(ref.blob) : std::nullopt;
    if (!info || info->bytes != ref.bytes) {
      ApiError err(400, "missing_blob",
                   "texture '" + name + "': blob " + ref.blob + " (" + std::to_string(ref.bytes) +
                       " bytes) is not on the coordinator; upload it first with PUT /v1/blobs/" +
                       ref.blob + " (relief submit does)");
      err.path = "textures." + name;
      throw err;
    }
    shas.push_back(ref.blob);
  }
  auto missing = std::make_shared<std::set<std::string>>();
  sc.texture_resolver = [missing, &sc](const std::string& name, texture::Slot&, std::string&) {
    auto it = sc.textures.find(name);
    if (it == sc.textures.end() || it->second.blob.empty()) missing->insert(name);
    return true;  // no texels: the check's lookups read 0
  };
  check_scene_shaders(sc);
  if (!missing->empty()) {
    ApiError err(400, "missing_texture",
                 "texture '" + *missing->begin() +
                     "' is named by a shader but not shipped with the job: list it under "
                     "\"textures\" with its blob (relief submit uploads every texture a shader "
                     "names)");
    err.path = "textures." + *missing->begin();
    throw err;
  }
  sc.texture_resolver = nullptr;
  // Meshes: a job carries each model as a blob (relief submit uploads it).
  for (std::size_t i = 0; i < sc.objects.size(); ++i) {
    const scene::Shape& sh = sc.objects[i].shape;
    if (sh.type != "mesh") continue;
    const std::string path = "objects[" + std::to_string(i) + "].shape";
    auto info = blobs && !sh.blob.empty() ? blobs->info(sh.blob) : std::nullopt;
    if (sh.blob.empty() || !info || info->bytes != sh.bytes) {
      ApiError err(400, "missing_blob",
                   sh.blob.empty()
                       ? "mesh '" + sh.file +
                             "' is not shipped with the job: a job names each model by its "
                             "\"blob\" and \"bytes\" (relief submit uploads it)"
                       : "mesh '" + sh.file + "': blob " + sh.blob + " (" +
                             std::to_string(sh.bytes) +
                             " bytes) is not on the coordinator; upload it first with PUT "
                             "/v1/blobs/" +
                             sh.blob + " (relief submit does)");
      err.path = path;
      throw err;
    }
    shas.push_back(sh.blob);
  }
  return shas;
}

/// Refuses a job of more samples (width x height x spp) than the limit.
void check_job_size(const scene::Scene& sc, std::int64_t max_samples) {
  const double samples =
      static_cast<double>(sc.camera.width) * sc.camera.height * std::max(1, sc.camera.spp);
  if (max_samples > 0 && samples > static_cast<double>(max_samples)) {
    throw scene_error(
        {{"camera.spp", "the job has " + std::to_string(static_cast<long long>(samples)) +
                            " samples (width x height x spp); a job may have " +
                            std::to_string(max_samples) + " (--max-job-samples)"}});
  }
}

/// The job's tile grid (of one frame), refused when empty or when its
/// tiles over all `frames` are over the per-job limit.
std::vector<job::TileRect> job_tiles(const scene::Scene& sc, int max_tiles_per_job, int frames) {
  std::vector<job::TileRect> grid =
      job::tile_grid(sc.camera.width, sc.camera.height, sc.render.tile);
  if (grid.empty()) throw scene_error({{"render.tile", "the image has no tiles"}});
  const long long total = static_cast<long long>(grid.size()) * frames;
  if (total > max_tiles_per_job) {
    throw scene_error(
        {{frames > 1 ? "frames" : "render.tile",
          std::to_string(total) + " tiles (" + std::to_string(grid.size()) + " per frame x " +
              std::to_string(frames) + " frames); a job may have " +
              std::to_string(max_tiles_per_job) + " (use a larger tile or fewer frames)"}});
  }
  return grid;
}

/// The frames of a job (one entry, 0, without "frames"). Every frame is
/// parsed, so a keyframed value that leaves its range at some frame (a
/// scale through 0) is refused at submission with the frame named, not on
/// the workers.
std::vector<int> job_frames(const scene::Scene& sc, const std::string& canonical,
                            const scene::Limits& limits) {
  if (!sc.frames) return {0};
  std::vector<int> frames = sc.frames->list();
  for (int f : frames) {
    if (f == sc.frames->start) continue;  // parsed already
    std::vector<scene::Error> errors;
    if (!scene::parse_scene_at(canonical, "", f, errors, limits)) {
      for (scene::Error& e : errors) e.message += " (at frame " + std::to_string(f) + ")";
      throw scene_error(errors);
    }
  }
  return frames;
}

// ----- result's steps

/// Why a tile result cannot be accepted for `t`; empty when it can.
std::string result_defect(const TileRow& t, const wire::TileResult& r, bool checksum_ok) {
  const int w = t.x1 - t.x0, h = t.y1 - t.y0;
  const std::size_t expected_bytes =
      static_cast<std::size_t>(w) * h * kResultChannels * sizeof(float);
  if (r.width() != w || r.height() != h) {
    return "tile is " + std::to_string(w) + "x" + std::to_string(h) + ", result is " +
           std::to_string(r.width()) + "x" + std::to_string(r.height());
  }
  if (r.channels() != kResultChannels) {
    return "channels must be " + std::to_string(kResultChannels) + ", got " +
           std::to_string(r.channels());
  }
  if (r.pixels().size() != expected_bytes) {
    return "pixels hold " + std::to_string(r.pixels().size()) + " bytes, expected " +
           std::to_string(expected_bytes);
  }
  if (!checksum_ok) return "checksum mismatch";
  return {};
}

/// A tile still wanted: its job active and the tile neither done nor ended.
bool tile_open(TileState s) { return s == TileState::kQueued || s == TileState::kLeased; }

// ----- metrics

/// /metrics reports these tile states; a leased tile is "running" there.
constexpr TileState kReportedTileStates[] = {TileState::kQueued, TileState::kLeased,
                                             TileState::kDone, TileState::kFailed};
std::string tile_metric_label(TileState s) {
  return s == TileState::kLeased ? "running" : std::string(to_string(s));
}

}  // namespace

struct Coordinator::Impl {
  explicit Impl(const Options& o) : opt(o), store(o.data_dir + "/relief.db", false) {}

  const Options& opt;
  Store store;
  std::mutex mu;
  /// Why writes are refused; empty when they are not (read_only_reason()).
  std::string read_only;
  /// Set when recovery or the integrity check failed at startup: the store
  /// is not known to be sound, so only a restart clears read_only.
  bool read_only_until_restart = false;
  std::uint64_t purged = 0;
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

  /// An id no caller can predict: its bits come from the kernel's
  /// cryptographic generator (getrandom, as /dev/urandom).
  static std::string new_id(char prefix) {
    static const char* hex = "0123456789abcdef";
    std::uint64_t v = 0;
    if (::getrandom(&v, sizeof v, 0) != static_cast<ssize_t>(sizeof v))
      throw std::runtime_error("getrandom failed");
    std::string s(1, prefix);
    for (int i = 0; i < kIdHexDigits; ++i) s.push_back(hex[(v >> (4 * i)) & 15]);
    return s;
  }

  bool job_active(const std::string& job) {
    const std::optional<JobState> s = store.job_state(job);
    return s && is_active(*s);
  }

  bool worker_known(const std::string& worker) {
    return store.worker_state(worker) == WorkerState::kAlive;
  }

  /// Ends a job early (failed or cancelled): live leases are cancelled (their
  /// next heartbeat says so) and tiles not done are dropped.
  void stop_job(const std::string& job, JobState state, const std::string& error) {
    store.finish_job(job, state, error, now());
    store.cancel_live_leases(job);
    store.cancel_open_tiles(job);
  }

  std::string tile_name(const std::string& job, int tile) {
    const std::optional<TileRow> t = store.tile(job, tile);
    if (!t) return "tile " + std::to_string(tile);
    return "tile " + std::to_string(tile) + " (" + std::to_string(t->x0) + "," +
           std::to_string(t->y0) + ")-(" + std::to_string(t->x1) + "," + std::to_string(t->y1) +
           ")";
  }

  /// A tile past its retry limits fails, and its job with it.
  void fail_tile(const std::string& job, int tile, const std::string& why) {
    store.set_tile_state(job, tile, TileState::kFailed);
    stop_job(job, JobState::kFailed, tile_name(job, tile) + why);
  }

  /// Puts a tile held by a lease that ended unrendered back in the queue,
  /// or fails it (and its job) when it has been leased too often.
  void requeue(const std::string& job, int tile) {
    if (!store.requeue_leased_tile(job, tile)) return;
    const std::optional<TileRow> t = store.tile(job, tile);
    if (t && t->attempts >= opt.max_tile_leases && job_active(job)) {
      fail_tile(job, tile,
                " was leased " + std::to_string(opt.max_tile_leases) + " times without a result");
    }
  }

  /// A worker reported (or sent corrupt pixels for) a tile it held: counts a
  /// failure for the tile and for the worker on this job, re-queues the
  /// tile, and fails the job once the tile is past its retry limit.
  void record_failure(const LeaseRow& l, const std::string& message) {
    store.set_lease_state(l.id, LeaseState::kFailed);
    store.requeue_failed_tile(l.job, l.tile);
    store.set_tile_error(l.job, l.tile, l.worker + ": " + escape_text(message, kMaxReasonBytes));
    store.count_worker_failure(l.job, l.worker);
    const std::optional<TileRow> t = store.tile(l.job, l.tile);
    const int failures = t ? t->failures : 0;
    spdlog::warn("job {} tile {} failed on worker {} (failure {}): {}", l.job, l.tile, l.worker,
                 failures, escape_text(message, kMaxFailureMessageBytes));
    const int workers = store.count_reason_workers(l.job, failure_reason(message), l.worker);
    if (failures >= opt.max_tile_failures && job_active(l.job)) {
      fail_tile(l.job, l.tile,
                " failed " + std::to_string(failures) + " times; last error: " + message);
    } else if (opt.poison_workers > 0 && workers >= opt.poison_workers && job_active(l.job)) {
      // The same fault on different workers is the job's, not theirs: retrying
      // it on every worker would only take each of them down in turn.
      stop_job(l.job, JobState::kFailed,
               tile_name(l.job, l.tile) + " failed on " + std::to_string(workers) +
                   " workers for the same reason: " + message);
      spdlog::warn("job {} failed: its tiles fail on {} workers for the same reason", l.job,
                   workers);
    }
  }

  int expire_locked() {
    const std::vector<LeaseRow> gone = store.overdue_leases(now());
    for (const LeaseRow& r : gone) {
      store.set_lease_state(r.id, LeaseState::kExpired);
      requeue(r.job, r.tile);
      spdlog::info("lease {} (job {} tile {}, worker {}) expired; tile re-queued", r.id, r.job,
                   r.tile, r.worker);
    }
    expiries += gone.size();
    return static_cast<int>(gone.size());
  }

  /// The start of result, fail and release: overdue leases expired, the
  /// lease found (404 when never granted), its worker marked seen.
  LeaseRow begin_lease_call(const std::string& lease_id, const std::string& caller) {
    expire_locked();
    std::optional<LeaseRow> l = store.lease(lease_id);
    if (!l) throw ApiError(404, "unknown_lease", "no lease '" + lease_id + "'");
    check_owner(*l, caller);
    store.touch_worker(l->worker, now());
    return *l;
  }

  /// A lease is its worker's: any other caller is refused (403), so one
  /// worker token cannot post, fail or release another worker's tiles.
  static void check_owner(const LeaseRow& l, const std::string& caller) {
    if (caller != l.worker) {
      throw ApiError(403, "not_your_lease",
                     "lease '" + l.id +
                         "' belongs to another worker (the message's worker_id is '" +
                         escape_text(caller, kIdHexDigits + 1) + "')");
    }
  }

  /// Throws 503 while the store takes no writes.
  void check_writable() const {
    if (!read_only.empty())
      throw ApiError(503, "read_only", "the coordinator is read-only: " + read_only);
  }

  /// The start of lease: overdue leases expired, the worker known (404
  /// otherwise) and marked seen.
  void begin_worker_call(const std::string& worker) {
    expire_locked();
    if (!worker_known(worker))
      throw ApiError(404, "unknown_worker", "no worker '" + worker + "'; register again");
    store.touch_worker(worker, now());
  }

  // ----- lease's steps

  /// Priority first; within a priority the job the worker is on, then jobs
  /// whose spec it holds, then FIFO.
  const LeasableJob& choose_job(const std::vector<LeasableJob>& cands, const std::string& worker,
                                const wire::LeaseRequest& req) {
    const std::string affinity = cursors.count(worker) ? cursors[worker].job : std::string();
    // The fair share: within a priority, the owner (client token) with the
    // fewest tiles in flight goes first, so the workers split between
    // clients instead of serving the oldest job's client alone.
    std::map<std::string, int> running = store.live_leases_by_owner();
    auto cached = [&](const std::string& h) {
      return std::find(req.cached_specs().begin(), req.cached_specs().end(), h) !=
             req.cached_specs().end();
    };
    auto key = [&](const LeasableJob& c) {
      return std::make_tuple(-c.priority, running[c.owner], c.id == affinity ? 0 : 1,
                             cached(c.content_hash) ? 0 : 1, c.seq);
    };
    return *std::min_element(
        cands.begin(), cands.end(),
        [&](const LeasableJob& a, const LeasableJob& b) { return key(a) < key(b); });
  }

  /// The tile a worker gets next from a job (see docs/http-api.md,
  /// "Scheduling"): the row-major successor of its last tile while that is
  /// queued; otherwise it steals from the longest run of queued tiles, at
  /// the run's start when nobody works just before it, else in its middle,
  /// the point farthest from the worker eating into the run from its start.
  int pick_tile(const std::string& job, const std::string& worker) {
    auto c = cursors.find(worker);
    if (c != cursors.end() && c->second.job == job) {
      const int next = c->second.last + 1;
      if (store.tile_state(job, next) == TileState::kQueued) return next;
    }
    const std::vector<TileState> st = store.tile_states(job);
    int best_a = -1, best_len = 0;
    for (int i = 0, n = static_cast<int>(st.size()); i < n;) {
      if (st[i] != TileState::kQueued) {
        ++i;
        continue;
      }
      int a = i;
      while (i < n && st[i] == TileState::kQueued) ++i;
      if (i - a > best_len) {
        best_len = i - a;
        best_a = a;
      }
    }
    if (best_a < 0) return -1;
    if (best_a == 0 || st[best_a - 1] != TileState::kLeased) return best_a;
    const int mid = best_a + best_len / 2;
    // A frame sequence: steal at the frame boundary nearest the middle when
    // the run spans one, so each worker stays on whole frames (its renderer
    // and box caches are per frame).
    const int per_frame = tiles_per_frame(job);
    if (per_frame > 0) {
      const int lo = (best_a + per_frame - 1) / per_frame * per_frame;  // first boundary in the run
      if (lo < best_a + best_len) {
        int b = (mid + per_frame / 2) / per_frame * per_frame;
        b = std::clamp(b, lo, (best_a + best_len - 1) / per_frame * per_frame);
        return b;
      }
    }
    return mid;
  }

  /// A frame sequence's tiles per frame; 0 for a single image.
  int tiles_per_frame(const std::string& job) {
    const std::optional<JobRow> j = store.job(job);
    if (!j || j->frame_step <= 0 || j->tile <= 0) return 0;
    return ((j->width + j->tile - 1) / j->tile) * ((j->height + j->tile - 1) / j->tile);
  }

  /// Leases `tile` of `job` to `worker`: the tile leased, the lease stored
  /// with its deadline, the job running.
  wire::Lease grant(const LeasableJob& job, int tile, const std::string& worker) {
    store.mark_tile_leased(job.id, tile);
    const std::optional<TileRow> t = store.tile(job.id, tile);
    if (!t) throw DbError("tile vanished");
    wire::Lease l;
    l.set_lease_id(new_id('l'));
    wire::TileTask* task = l.mutable_task();
    task->set_job_id(job.id);
    task->set_tile_index(tile);
    task->set_x0(t->x0);
    task->set_y0(t->y0);
    task->set_x1(t->x1);
    task->set_y1(t->y1);
    task->set_content_hash(job.content_hash);
    if (tiles_per_frame(job.id) > 0) task->set_frame(store.tile_frame(job.id, tile));
    l.set_attempt(t->attempts);
    const std::int64_t granted = now();
    l.set_deadline_unix_ms(granted + opt.lease_timeout_ms);
    LeaseRow row;
    row.id = l.lease_id();
    row.job = job.id;
    row.tile = tile;
    row.worker = worker;
    row.deadline_ms = l.deadline_unix_ms();
    row.attempt = l.attempt();
    row.granted_ms = granted;
    row.state = LeaseState::kLive;
    store.insert_lease(row);
    store.mark_job_running(job.id, granted);
    return l;
  }

  // ----- result's steps

  /// A result for a tile already done (a late duplicate): counted, not stored.
  void count_duplicate(const LeaseRow& l) {
    store.count_duplicate_result(l.job, l.tile);
    if (l.state == LeaseState::kLive) store.set_lease_state(l.id, LeaseState::kDone);
  }

  struct Accepted {
    std::int64_t latency_ms = 0;
    bool job_done = false;
  };
  /// Stores the result and marks the tile done; the job is done with its
  /// last tile.
  Accepted accept(const LeaseRow& l, const wire::TileResult& r) {
    const std::int64_t t_now = now();
    Accepted out;
    out.latency_ms = std::max<std::int64_t>(0, t_now - l.granted_ms);
    store.put_result(l.job, l.tile, r.pixels(), r.checksum());
    store.mark_tile_done(l.job, l.tile, l.worker, out.latency_ms);
    if (r.has_stats()) {
      store.set_tile_stats(l.job, l.tile, r.stats().time_s(),
                           static_cast<std::int64_t>(r.stats().range_evals()),
                           static_cast<std::int64_t>(r.stats().cache_hits()),
                           static_cast<std::int64_t>(r.stats().cache_misses()));
    }
    store.set_lease_state(l.id, LeaseState::kDone);
    out.job_done = !store.has_unfinished_tiles(l.job);
    if (out.job_done) store.mark_job_done(l.job, t_now);
    return out;
  }

  void record_latency(std::int64_t latency_ms) {
    const double sec = latency_ms / kMsPerSecond;
    for (std::size_t i = 0; i < kLatencyBounds.size(); ++i)
      if (sec <= kLatencyBounds[i]) latency_hist[i]++;
    latency_count++;
    latency_sum += sec;
  }

  // ----- status

  wire::JobStatus status(const std::string& id) {
    const std::optional<JobRow> row = store.job(id);
    if (!row) throw not_found_job(id);
    wire::JobStatus s = job_fields(*row);
    const int total = add_tile_counts(s);
    s.set_tiles_total(total);
    s.set_progress(total ? static_cast<double>(s.tiles_done()) / total : 0.0);
    s.set_workers(store.count_job_workers(id));
    s.set_eta_s(eta_s(*row, total, s));
    return s;
  }

  static wire::JobStatus job_fields(const JobRow& j) {
    wire::JobStatus s;
    s.set_id(j.id);
    s.set_state(std::string(to_string(j.state)));
    s.set_name(j.name);
    s.set_priority(j.priority);
    s.set_width(j.width);
    s.set_height(j.height);
    s.set_error(j.error);
    s.set_content_hash(j.content_hash);
    s.set_spec_bytes(j.spec_bytes);
    s.set_created_unix_ms(j.created_ms);
    s.set_started_unix_ms(j.started_ms.value_or(0));
    s.set_finished_unix_ms(j.finished_ms.value_or(0));
    s.set_owner(j.owner);
    s.set_frame_start(j.frame_start);
    s.set_frame_end(j.frame_end);
    s.set_frame_step(j.frame_step);
    s.set_frames(j.frame_step > 0 ? (j.frame_end - j.frame_start) / j.frame_step + 1 : 1);
    return s;
  }

  /// Sets the per-state tile counts; returns the job's tile count.
  int add_tile_counts(wire::JobStatus& s) {
    int total = 0;
    for (const auto& [state, n] : store.count_tiles_by_state(s.id())) {
      total += n;
      if (state == TileState::kQueued) s.set_tiles_queued(n);
      if (state == TileState::kLeased) s.set_tiles_running(n);
      if (state == TileState::kDone) s.set_tiles_done(n);
      if (state == TileState::kFailed) s.set_tiles_failed(n);
    }
    return total;
  }

  /// Seconds left at the mean tile latency over the workers on the job; 0
  /// once done, -1 when unknown (no tile done yet, or the job ended).
  double eta_s(const JobRow& j, int total, const wire::JobStatus& s) {
    if (j.state == JobState::kDone) return 0;
    if (!is_active(j.state)) return -1;
    const std::optional<double> mean_ms = store.mean_tile_latency_ms(j.id);
    if (!mean_ms) return -1;
    int remaining = total - s.tiles_done();
    return *mean_ms / kMsPerSecond * remaining / std::max(1, s.workers());
  }
};

Coordinator::Coordinator(Options opt) : opt_(std::move(opt)) {
  if (!opt_.clock) opt_.clock = system_ms;
  std::filesystem::create_directories(opt_.data_dir);
  // Two coordinators on one store would lease every tile twice.
  lock_fd_ = lock_data_dir(opt_.data_dir);
  impl_ = std::make_unique<Impl>(opt_);
  std::lock_guard lock(impl_->mu);
  Store& store = impl_->store;
  // Recovery must not exit on a full disk or a damaged file: the
  // coordinator stays up read-only, /healthz says why, and reads still work.
  try {
    if (opt_.max_db_bytes > 0) store.set_max_bytes(opt_.max_db_bytes);
    const std::string check = store.quick_check();
    if (check != "ok") {
      impl_->read_only = "the store failed its integrity check (PRAGMA quick_check): " + check;
      impl_->read_only_until_restart = true;
      spdlog::error("{}/relief.db: {}", opt_.data_dir, impl_->read_only);
      return;
    }
    store.migrate();
    Txn t = store.transaction();
    int n = impl_->expire_locked();
    t.commit();
    int active = store.count_active_jobs();
    spdlog::info("store {}/relief.db open: {} active jobs, {} stale leases expired", opt_.data_dir,
                 active, n);
  } catch (const DbError& e) {
    impl_->read_only = std::string("startup recovery failed: ") + e.what();
    impl_->read_only_until_restart = true;
    spdlog::error("{}/relief.db: {}; serving read-only", opt_.data_dir, e.what());
  }
}

Coordinator::~Coordinator() {
  impl_.reset();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

wire::JobStatus Coordinator::submit(const std::string& body, const Submitter& who) {
  json j = parse_scene_object(body, opt_.limits);
  const JobFields fields = take_job_fields(j, who.max_priority);
  // Canonical form: shaders inline, unused ones dropped; paths are refused.
  std::vector<scene::Error> errors;
  auto canonical = job::inline_scene(j.dump(), "", errors, opt_.limits);
  if (!canonical) throw scene_error(errors);
  auto sc = scene::parse_scene(*canonical, "", errors, opt_.limits);
  if (!sc) throw scene_error(errors);
  const std::vector<std::string> blobs = check_scene_blobs(*sc, opt_.blobs.get());
  check_job_size(*sc, opt_.max_job_samples);
  // The tile limit first: parsing 10^5 frames of a job that is refused anyway
  // would be wasted work.
  const std::vector<job::TileRect> grid =
      job_tiles(*sc, opt_.max_tiles_per_job, sc->frames ? sc->frames->count() : 1);
  const std::vector<int> frames = job_frames(*sc, *canonical, opt_.limits);
  wire::JobSpec spec;
  spec.set_scene(*canonical);

  NewJob job;
  job.priority = fields.priority;
  job.name = fields.name;
  job.scene = *canonical;
  job.content_hash = job::sha256_hex(*canonical);
  job.spec_bytes = static_cast<std::int64_t>(spec.ByteSizeLong());
  job.width = sc->camera.width;
  job.height = sc->camera.height;
  job.tile = sc->render.tile;
  job.owner = who.owner;
  if (sc->frames) {
    job.frame_start = sc->frames->start;
    job.frame_end = sc->frames->end;
    job.frame_step = sc->frames->step;
  }

  std::lock_guard lock(impl_->mu);
  impl_->check_writable();
  job.id = impl_->new_id('j');
  Txn t = impl_->store.transaction();
  job.created_ms = impl_->now();
  impl_->store.insert_job(job);
  if (sc->frames) {
    impl_->store.insert_frame_tiles(job.id, grid, frames);
  } else {
    impl_->store.insert_tiles(job.id, grid);
  }
  t.commit();
  if (opt_.blobs && !blobs.empty()) opt_.blobs->add_refs(job.id, blobs);
  spdlog::info("job {} '{}' queued: {}x{}, {} tiles of {} x {} frames, priority {}, spec {} bytes",
               job.id, job.name, job.width, job.height, grid.size(), job.tile, frames.size(),
               job.priority, spec.ByteSizeLong());
  return impl_->status(job.id);
}

std::vector<wire::JobStatus> Coordinator::list_jobs() {
  std::lock_guard lock(impl_->mu);
  std::vector<wire::JobStatus> out;
  for (const std::string& id : impl_->store.job_ids()) out.push_back(impl_->status(id));
  return out;
}

wire::JobStatus Coordinator::job(const std::string& id) {
  std::lock_guard lock(impl_->mu);
  return impl_->status(id);
}

std::vector<TileInfo> Coordinator::tiles(const std::string& id) {
  std::lock_guard lock(impl_->mu);
  if (!impl_->store.job_state(id)) throw not_found_job(id);
  std::vector<TileInfo> out;
  for (const TileRow& r : impl_->store.tiles(id)) {
    TileInfo t;
    t.index = r.index;
    t.state = r.state;
    t.attempts = r.attempts;
    t.failures = r.failures;
    t.results_received = r.results_received;
    t.results_accepted = r.results_accepted;
    out.push_back(t);
  }
  return out;
}

wire::JobStatus Coordinator::cancel(const std::string& id) {
  std::lock_guard lock(impl_->mu);
  impl_->check_writable();
  Txn t = impl_->store.transaction();
  const std::optional<JobState> st = impl_->store.job_state(id);
  if (!st) throw not_found_job(id);
  if (!is_active(*st)) {
    throw ApiError(409, "conflict", "job '" + id + "' is already " + std::string(to_string(*st)));
  }
  impl_->stop_job(id, JobState::kCancelled, "cancelled by a client");
  t.commit();
  spdlog::info("job {} cancelled", id);
  return impl_->status(id);
}

Assembled Coordinator::assemble(const std::string& id, std::optional<int> frame) {
  std::vector<TilePixels> pieces;
  Assembled out;
  {
    std::lock_guard lock(impl_->mu);
    const std::optional<JobRow> j = impl_->store.job(id);
    if (!j) throw not_found_job(id);
    out.image.width = j->width;
    out.image.height = j->height;
    out.complete = j->state == JobState::kDone;
    out.state = j->state;
    if (j->frame_step > 0) {
      // A sequence's image.exr is its first frame.
      const int f = frame.value_or(j->frame_start);
      if (f < j->frame_start || f > j->frame_end || (f - j->frame_start) % j->frame_step != 0) {
        throw ApiError(404, "not_found",
                       "job '" + id + "' has no frame " + std::to_string(f) + " (frames " +
                           std::to_string(j->frame_start) + " to " + std::to_string(j->frame_end) +
                           " step " + std::to_string(j->frame_step) + ")");
      }
      pieces = impl_->store.results_of_frame(id, f);
    } else {
      if (frame) throw ApiError(404, "not_found", "job '" + id + "' has no frames");
      pieces = impl_->store.results(id);
    }
    out.tiles_done = static_cast<int>(pieces.size());
  }
  // Stored pixels are checked again: a blob changed on disk is never served.
  std::vector<int> corrupt;
  for (const TilePixels& p : pieces)
    if (job::checksum(p.pixels) != p.checksum) corrupt.push_back(p.index);
  if (!corrupt.empty()) {
    std::string list;
    for (int i : corrupt) list += (list.empty() ? "" : ", ") + std::to_string(i);
    spdlog::error("job {}: the stored pixels of tiles {} fail their checksum; queued again", id,
                  list);
    {
      std::lock_guard lock(impl_->mu);
      if (impl_->read_only.empty()) {
        Txn t = impl_->store.transaction();
        for (int i : corrupt) impl_->store.discard_result(id, i);
        impl_->store.reopen_job(id);
        t.commit();
      }
    }
    ApiError e(503, "corrupt_tile",
               "the stored pixels of job " + id + " tile(s) " + list +
                   " fail their checksum; they are queued to render again");
    throw e;
  }
  image::Image& img = out.image;
  constexpr int C = kResultChannels;
  img.pixels.assign(static_cast<std::size_t>(img.width) * img.height * C, 0.0f);
  // Pixels no tile has covered yet: nothing hit (Z = +inf, A = 0), as the
  // renderer writes a miss.
  for (std::size_t i = image::Image::kDepth; i < img.pixels.size(); i += C)
    img.pixels[i] = std::numeric_limits<float>::infinity();
  std::vector<float> px;
  for (const TilePixels& p : pieces) {
    const int tw = p.x1 - p.x0, th = p.y1 - p.y0;
    if (!job::decode_floats(p.pixels, px) || px.size() != static_cast<std::size_t>(tw) * th * C)
      throw ApiError(
          500, "internal",
          "tile " + std::to_string(p.index) + " of job " + id + " is stored with the wrong size");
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
  NewWorker w;
  w.id = impl_->new_id('w');
  w.name = escape_text(reg.name(), kMaxWorkerTextBytes);
  w.threads = reg.threads();
  w.cache_bytes = static_cast<std::int64_t>(reg.cache_bytes());
  w.build = escape_text(reg.build(), kMaxWorkerTextBytes);
  impl_->check_writable();
  Txn t = impl_->store.transaction();
  w.registered_ms = impl_->now();
  w.last_seen_ms = impl_->now();
  impl_->store.insert_worker(w);
  t.commit();
  spdlog::info("worker {} registered: '{}', {} threads, build '{}'", w.id, w.name, reg.threads(),
               w.build);
  wire::RegistrationReply r;
  r.set_worker_id(w.id);
  r.set_protocol_version(wire::PROTOCOL_VERSION);
  r.set_heartbeat_interval_ms(opt_.heartbeat_interval_ms);
  r.set_lease_timeout_ms(opt_.lease_timeout_ms);
  return r;
}

void Coordinator::deregister_worker(const std::string& worker_id) {
  std::lock_guard lock(impl_->mu);
  Store& store = impl_->store;
  impl_->check_writable();
  Txn t = store.transaction();
  if (!impl_->worker_known(worker_id))
    throw ApiError(404, "unknown_worker", "no worker '" + worker_id + "'");
  const std::vector<LeaseRow> held = store.live_leases_of_worker(worker_id);
  for (const LeaseRow& h : held) {
    store.set_lease_state(h.id, LeaseState::kReleased);
    impl_->requeue(h.job, h.tile);
  }
  store.mark_worker_gone(worker_id, impl_->now());
  t.commit();
  impl_->cursors.erase(worker_id);
  spdlog::info("worker {} deregistered; {} leases re-queued", worker_id, held.size());
}

wire::JobSpec Coordinator::spec(const std::string& content_hash) {
  std::lock_guard lock(impl_->mu);
  std::optional<std::string> scene = impl_->store.scene_by_hash(content_hash);
  if (!scene) throw ApiError(404, "not_found", "no job spec with hash '" + content_hash + "'");
  wire::JobSpec s;
  s.set_scene(*scene);
  return s;
}

std::optional<wire::Lease> Coordinator::lease(const wire::LeaseRequest& req) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  m.check_writable();
  Txn t = m.store.transaction();
  const std::string& worker = req.worker_id();
  m.begin_worker_call(worker);
  if (opt_.max_leases_per_worker > 0 &&
      static_cast<int>(m.store.live_leases_of_worker(worker).size()) >=
          opt_.max_leases_per_worker) {
    t.commit();  // the expiries and last_seen
    spdlog::warn("worker {} holds {} live leases, the most one may; no lease", worker,
                 opt_.max_leases_per_worker);
    return std::nullopt;
  }
  const std::vector<LeasableJob> cands = m.store.leasable_jobs(worker, opt_.max_worker_failures);
  const LeasableJob* best = cands.empty() ? nullptr : &m.choose_job(cands, worker, req);
  const int tile = best ? m.pick_tile(best->id, worker) : -1;
  if (tile < 0) {
    t.commit();  // the expiries and last_seen
    return std::nullopt;
  }
  wire::Lease l = m.grant(*best, tile, worker);
  t.commit();
  m.cursors[worker] = {best->id, tile};
  spdlog::debug("lease {}: job {} tile {} to worker {} (attempt {})", l.lease_id(), best->id, tile,
                worker, l.attempt());
  return l;
}

wire::HeartbeatReply Coordinator::heartbeat(const std::string& lease_id,
                                            const wire::Heartbeat& hb) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  m.check_writable();
  Txn t = m.store.transaction();
  m.expire_locked();
  wire::HeartbeatReply r;
  const std::optional<LeaseRow> l = m.store.lease(lease_id);
  if (l) Impl::check_owner(*l, hb.worker_id());
  if (l) m.store.touch_worker(l->worker, m.now());
  if (!l || l->state != LeaseState::kLive) {
    r.set_cancel(true);
  } else if (opt_.max_lease_ms > 0 && m.now() - l->granted_ms >= opt_.max_lease_ms) {
    // Renewals are not forever: a worker that heartbeats a tile it never
    // finishes would hold it for good.
    m.store.set_lease_state(l->id, LeaseState::kExpired);
    m.requeue(l->job, l->tile);
    m.expiries++;
    spdlog::warn(
        "lease {} (job {} tile {}, worker {}) reached its maximum lifetime of {} ms; tile "
        "re-queued",
        l->id, l->job, l->tile, l->worker, opt_.max_lease_ms);
    r.set_cancel(true);
  } else if (!m.job_active(l->job) || m.store.tile_state(l->job, l->tile) != TileState::kLeased) {
    // The job ended, or a late result from an earlier lease finished the tile.
    m.store.set_lease_state(l->id, LeaseState::kCancelled);
    r.set_cancel(true);
  } else {
    const std::int64_t deadline = m.now() + opt_.lease_timeout_ms;
    m.store.set_lease_deadline(lease_id, deadline);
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
  m.check_writable();
  Txn t = m.store.transaction();
  const LeaseRow l = m.begin_lease_call(lease_id, r.worker_id());
  const std::optional<TileRow> tile = m.store.tile(l.job, l.tile);
  if (!tile) throw DbError("lease without a tile");
  const bool live = l.state == LeaseState::kLive;
  wire::TileResultReply reply;
  reply.set_accepted(false);
  if (const std::string bad = result_defect(*tile, r, checksum_ok); !bad.empty()) {
    if (live) m.record_failure(l, "bad tile: " + bad);
    t.commit();
    throw ApiError(422, "bad_tile",
                   "job " + l.job + " tile " + std::to_string(l.tile) + ": " + bad);
  }
  if (tile->state == TileState::kDone) {
    m.count_duplicate(l);
    t.commit();
    spdlog::info("duplicate result for job {} tile {} from lease {} ignored", l.job, l.tile, l.id);
    return reply;
  }
  if (!m.job_active(l.job) || !tile_open(tile->state)) {
    // The job was cancelled or failed: the work is no longer wanted.
    if (live) m.store.set_lease_state(l.id, LeaseState::kCancelled);
    t.commit();
    return reply;
  }
  const Impl::Accepted a = m.accept(l, r);
  t.commit();
  reply.set_accepted(true);
  m.accepted++;
  m.record_latency(a.latency_ms);
  if (a.job_done) spdlog::info("job {} done", l.job);
  return reply;
}

void Coordinator::fail(const std::string& lease_id, const wire::TileFailure& f) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  m.check_writable();
  Txn t = m.store.transaction();
  const LeaseRow l = m.begin_lease_call(lease_id, f.worker_id());
  if (l.state == LeaseState::kLive)
    m.record_failure(l, f.message().substr(0, kMaxFailureMessageBytes));
  t.commit();
}

void Coordinator::release(const std::string& lease_id, const wire::LeaseRelease& r) {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  m.check_writable();
  Txn t = m.store.transaction();
  const LeaseRow l = m.begin_lease_call(lease_id, r.worker_id());
  if (l.state == LeaseState::kLive) {
    m.store.set_lease_state(l.id, LeaseState::kReleased);
    m.requeue(l.job, l.tile);
  }
  t.commit();
  m.cursors.erase(l.worker);
}

int Coordinator::expire_leases() {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  if (!m.read_only.empty() && !m.read_only_until_restart) {
    // A write failed on a full disk: this sweep's write is the probe.
    try {
      Txn t = m.store.transaction();
      int n = m.expire_locked();
      t.commit();
      spdlog::info("the store takes writes again");
      m.read_only.clear();
      return n;
    } catch (const DbError&) {
      return 0;
    }
  }
  if (!m.read_only.empty()) return 0;
  Txn t = m.store.transaction();
  int n = m.expire_locked();
  t.commit();
  return n;
}

int Coordinator::purge_finished_jobs() {
  if (opt_.retain_days <= 0) return 0;
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  if (!m.read_only.empty()) return 0;
  const auto before = m.now() - static_cast<std::int64_t>(opt_.retain_days * kMsPerDay);
  const std::vector<std::string> old = m.store.jobs_finished_before(before);
  if (opt_.blobs) {
    // Blobs go with the last job that names them, once as old as the jobs.
    std::set<std::string> live;
    for (const std::string& id : m.store.job_ids())
      if (std::find(old.begin(), old.end(), id) == old.end()) live.insert(id);
    opt_.blobs->purge(live, before);
  }
  if (old.empty()) return 0;
  Txn t = m.store.transaction();
  for (const std::string& id : old) m.store.delete_job(id);
  t.commit();
  m.purged += old.size();
  spdlog::info("{} finished jobs older than {} days deleted", old.size(), opt_.retain_days);
  return static_cast<int>(old.size());
}

std::string Coordinator::read_only_reason() {
  std::lock_guard lock(impl_->mu);
  return impl_->read_only;
}

void Coordinator::note_storage_failure(const DbError& e) {
  if (!e.storage_failed()) return;
  std::lock_guard lock(impl_->mu);
  if (impl_->read_only.empty()) {
    impl_->read_only = std::string("a write failed: ") + e.what();
    spdlog::error("the store refused a write ({}); read-only until a write succeeds", e.what());
  }
}

Metrics Coordinator::metrics() {
  std::lock_guard lock(impl_->mu);
  Impl& m = *impl_;
  Metrics out;
  for (JobState s : all_states<JobState>()) out.jobs[std::string(to_string(s))] = 0;
  for (TileState s : kReportedTileStates) out.tiles[tile_metric_label(s)] = 0;
  for (const auto& [s, n] : m.store.count_jobs_by_state()) out.jobs[std::string(to_string(s))] = n;
  for (const auto& [s, n] : m.store.count_tiles_by_state()) {
    if (std::find(std::begin(kReportedTileStates), std::end(kReportedTileStates), s) !=
        std::end(kReportedTileStates))
      out.tiles[tile_metric_label(s)] = n;
  }
  out.workers_alive = m.store.count_workers_seen_since(
      m.now() - kAliveHeartbeatIntervals * static_cast<std::int64_t>(opt_.heartbeat_interval_ms));
  out.lease_expiries_total = m.expiries;
  out.tiles_accepted_total = m.accepted;
  out.latency_bounds = kLatencyBounds;
  out.latency_buckets = m.latency_hist;
  out.latency_count = m.latency_count;
  out.latency_sum_s = m.latency_sum;
  out.read_only = !m.read_only.empty();
  out.jobs_purged_total = m.purged;
  return out;
}

// ----- the dashboard's calls (farm-ui)

std::vector<TileDetail> Coordinator::tile_details(const std::string& id, std::optional<int> frame) {
  std::lock_guard lock(impl_->mu);
  if (!impl_->store.job_state(id)) throw not_found_job(id);
  return impl_->store.tile_details(id, frame);
}

std::vector<WorkerRow> Coordinator::workers() {
  std::lock_guard lock(impl_->mu);
  return impl_->store.workers(opt_.max_worker_failures);
}

wire::JobStatus Coordinator::retry(const std::string& id) {
  std::lock_guard lock(impl_->mu);
  impl_->check_writable();
  Txn t = impl_->store.transaction();
  const std::optional<JobState> st = impl_->store.job_state(id);
  if (!st) throw not_found_job(id);
  if (*st != JobState::kFailed && *st != JobState::kCancelled) {
    throw ApiError(409, "conflict",
                   "job '" + id + "' is " + std::string(to_string(*st)) +
                       "; only a failed or cancelled job's tiles can be queued again");
  }
  const int n = impl_->store.requeue_unfinished_tiles(id);
  t.commit();
  spdlog::info("job {}: {} failed or cancelled tiles queued again", id, n);
  return impl_->status(id);
}

}  // namespace relief::coordinator
