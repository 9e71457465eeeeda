// The worker daemon's state machine (worker.h): registration, the lease loop,
// one compiled renderer per job, heartbeats while a tile renders, uploads.
#include "worker/daemon/worker.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "image/image.h"
#include "proto/job.h"
#include "proto/relief.pb.h"
#include "proto/scene.h"
#include "worker/daemon/blob_cache.h"
#include "worker/render.h"
#include "worker/texture.h"

namespace relief::worker_daemon {

const char* to_string(State s) {
  switch (s) {
    case State::kStarting:
      return "starting";
    case State::kIdle:
      return "idle";
    case State::kRendering:
      return "rendering";
    case State::kDraining:
      return "draining";
    case State::kStopped:
      return "stopped";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr const char* kProtobuf = "application/x-protobuf";

// Stop levels (Worker::stop_level_): the first request drains, the second
// hurries.
constexpr int kStopDrain = 1;
constexpr int kStopHurry = 2;
/// How often a waiting thread looks at the stop level and its own wake-up.
constexpr int kStopPollMs = 20;
/// A heartbeat's timeout: the interval, but never under a second.
constexpr int kMinHeartbeatTimeoutMs = 1000;
constexpr int kSpecFetchRetries = 5;
/// Job specs kept by hash: a few per cached renderer, and at least 8.
constexpr std::size_t kMinCachedSpecs = 8;
constexpr std::size_t kCachedSpecsPerJob = 4;
constexpr long kReleaseTimeoutMs = 5000;
constexpr long kDeregisterTimeoutMs = 5000;
constexpr int kDeregisterAttempts = 3;
constexpr int kDeregisterRetryMs = 200;
/// An upload retries for two lease timeouts, and at least this long.
constexpr int kMinUploadRetryMs = 60000;

class CurlTransport : public Transport {
 public:
  CurlTransport(const std::string& base, const std::string& token, long connect_ms)
      : client_(base, token) {
    client_.connect_timeout_ms = connect_ms;
  }
  http::Response call(const std::string& method, const std::string& path, const std::string& body,
                      long timeout_ms) override {
    http::Request r = client_.request(method, path);
    r.body = body;
    if (method != "GET") r.content_type = kProtobuf;
    r.accept = kProtobuf;
    r.timeout_ms = timeout_ms;
    return http::perform(r);
  }

 private:
  http::Client client_;
};

std::string default_name() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "worker");
  return std::string(host) + ":" + std::to_string(getpid());
}

// A transport failure or a server-side error: the coordinator is away or
// restarting, so waiting and retrying makes sense.
bool retryable(const http::Response& r) { return r.transport_failed() || r.status >= 500; }

/// Why a render was cancelled.
enum class CancelReason { kNone, kLeaseGone, kHurry, kTimeLimit };

/// Heartbeats for one lease from a second thread while its job is set up
/// and its tile renders (every `interval_ms`, with the tile's progress), and
/// the cancel flag of both: raised when the coordinator cancels the lease or
/// forgets it, when the worker is told to hurry, or when `deadline` passes.
/// Stops (and joins) on stop() or destruction.
class LeaseHeartbeat {
 public:
  LeaseHeartbeat(Transport& t, std::string lease_id, std::string worker_id, int interval_ms,
                 const std::atomic<int>& stop_level, Clock::time_point deadline)
      : transport_(t),
        lease_id_(std::move(lease_id)),
        worker_id_(std::move(worker_id)),
        interval_ms_(interval_ms),
        stop_level_(stop_level),
        deadline_(deadline) {
    thread_ = std::thread([this] { run(); });
  }
  ~LeaseHeartbeat() { stop(); }
  LeaseHeartbeat(const LeaseHeartbeat&) = delete;
  LeaseHeartbeat& operator=(const LeaseHeartbeat&) = delete;

  /// Ends the heartbeats; returns once the thread has.
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  /// The fraction of the tile rendered, sent with the next heartbeat.
  void set_progress(double p) { progress_ = p; }
  const std::atomic<bool>& cancel_flag() const { return cancel_; }
  CancelReason cancel_reason() const { return cancel_reason_; }

 private:
  void run() {
    auto next = Clock::now() + std::chrono::milliseconds(interval_ms_);
    std::unique_lock<std::mutex> lock(mu_);
    while (!done_) {
      cv_.wait_for(lock, std::chrono::milliseconds(kStopPollMs));
      if (done_) break;
      if (stop_level_.load() >= kStopHurry && !cancel_) cancel_for(CancelReason::kHurry);
      if (Clock::now() >= deadline_ && !cancel_) cancel_for(CancelReason::kTimeLimit);
      if (Clock::now() < next) continue;
      lock.unlock();
      beat();
      next = Clock::now() + std::chrono::milliseconds(interval_ms_);
      lock.lock();
    }
  }

  // One heartbeat; its reply may cancel the render.
  void beat() {
    wire::Heartbeat h;
    h.set_worker_id(worker_id_);
    h.set_tile_progress(progress_.load());
    auto r = transport_.call("POST", "/v1/leases/" + lease_id_ + "/heartbeat",
                             h.SerializeAsString(), std::max(kMinHeartbeatTimeoutMs, interval_ms_));
    wire::HeartbeatReply reply;
    if (r.ok() && reply.ParseFromString(r.body)) {
      if (reply.cancel() && !cancel_) {
        spdlog::info("lease {}: the coordinator cancelled it", lease_id_);
        cancel_for(CancelReason::kLeaseGone);
      }
    } else if (r.status == 404 || r.status == 409 || r.status == 410) {
      spdlog::info("lease {} is gone ({})", lease_id_, r.error_message());
      if (!cancel_) cancel_for(CancelReason::kLeaseGone);
    } else {
      spdlog::warn("heartbeat for lease {}: {}", lease_id_, r.error_message());
    }
  }

  // The reason first, so that whoever sees the flag reads it.
  void cancel_for(CancelReason why) {
    cancel_reason_ = why;
    cancel_ = true;
  }

  Transport& transport_;
  const std::string lease_id_, worker_id_;
  const int interval_ms_;
  const std::atomic<int>& stop_level_;
  const Clock::time_point deadline_;
  std::atomic<bool> cancel_{false};
  std::atomic<CancelReason> cancel_reason_{CancelReason::kNone};
  std::atomic<double> progress_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace

std::unique_ptr<Transport> make_curl_transport(const std::string& base_url,
                                               const std::string& token, long connect_timeout_ms) {
  return std::make_unique<CurlTransport>(base_url, token, connect_timeout_ms);
}

// One job this worker has seen: its spec, and its compiled renderer (or why
// it could not be compiled, so every tile of a broken job fails fast).
struct Job {
  std::string hash;
  std::optional<int> frame;  ///< a frame sequence's frame: one renderer per frame
  std::unique_ptr<render::Renderer> renderer;
  std::string error;
};

struct Worker::Impl {
  Worker& w;
  Options opt;
  std::unique_ptr<Transport> t;
  mutable std::mutex id_mu;
  std::string worker_id;
  int heartbeat_ms = 2000;
  int lease_timeout_ms = 30000;
  std::list<std::shared_ptr<Job>> jobs;                  // most recently used first
  std::list<std::pair<std::string, std::string>> specs;  // hash -> JobSpec bytes, MRU first
  std::mt19937 rng{std::random_device{}()};
  int backoff_ms = 0, idle_ms = 0;
  int corrupt_left = 0;
  std::unique_ptr<BlobCache> blob_cache;  // made at the first job that names a blob

  /// A blob's file, fetched once by hash (GET /v1/blobs/{sha256}).
  std::string blob_path(const std::string& sha) {
    if (!blob_cache) {
      std::string dir = opt.blob_dir;
      if (dir.empty()) {
        const char* tmp = std::getenv("TMPDIR");
        dir = std::string(tmp && *tmp ? tmp : "/tmp") + "/relief-worker-blobs-" +
              std::to_string(getuid());
      }
      blob_cache = std::make_unique<BlobCache>(dir, opt.blob_cache_bytes, opt.max_blob_bytes);
    }
    return blob_cache->path(sha, [this](const std::string& h) {
      auto r = t->call("GET", "/v1/blobs/" + h, "", opt.upload_timeout_ms);
      if (!r.ok()) throw std::runtime_error("cannot fetch blob " + h + ": " + r.error_message());
      return r.body;
    });
  }

  Impl(Worker& wk, Options o, std::unique_ptr<Transport> tr)
      : w(wk), opt(std::move(o)), t(std::move(tr)) {
    if (opt.name.empty()) opt.name = default_name();
    if (opt.max_jobs < 1) opt.max_jobs = 1;
    corrupt_left = opt.corrupt_tiles;
  }

  void set_state(State s) {
    State old = w.state_.exchange(s);
    if (old != s) spdlog::info("state: {} -> {}", to_string(old), to_string(s));
  }
  int stop_level() const { return w.stop_level_.load(); }
  std::string id() const {
    std::lock_guard<std::mutex> lock(id_mu);
    return worker_id;
  }

  // Sleeps up to ms, waking early when a stop is requested (any level above
  // the level at the start).
  void sleep_ms(int ms) {
    int level = stop_level();
    auto until = Clock::now() + std::chrono::milliseconds(ms);
    while (Clock::now() < until && stop_level() == level)
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min(kStopPollMs, ms)));
  }
  int jitter(int ms) {
    std::uniform_int_distribution<int> d(-ms / 4, ms / 4);
    return std::max(1, ms + d(rng));
  }
  // Exponential backoff with jitter, capped: the coordinator is away.
  void backoff(const std::string& why) {
    backoff_ms =
        backoff_ms == 0 ? opt.backoff_initial_ms : std::min(opt.backoff_max_ms, backoff_ms * 2);
    int ms = jitter(backoff_ms);
    spdlog::warn("coordinator unavailable ({}); retrying in {} ms", why, ms);
    sleep_ms(ms);
  }
  void idle_wait() {
    idle_ms = idle_ms == 0 ? opt.idle_poll_initial_ms : std::min(opt.idle_poll_max_ms, idle_ms * 2);
    sleep_ms(jitter(idle_ms));
  }

  // ------------------------------------------------------------ starting
  // Returns -1 to go on, or an exit code.
  int do_register() {
    wire::WorkerRegistration reg;
    reg.set_protocol_version(wire::PROTOCOL_VERSION);
    reg.set_name(opt.name);
    reg.set_threads(opt.threads > 0 ? opt.threads
                                    : static_cast<int>(std::thread::hardware_concurrency()));
    reg.set_cache_bytes(opt.cache_bytes == -2 ? -1 : opt.cache_bytes);
    reg.set_build("relief-worker " RELIEF_VERSION);
    auto r =
        t->call("POST", "/v1/workers/register", reg.SerializeAsString(), opt.request_timeout_ms);
    if (retryable(r)) {
      backoff(r.error_message());
      return -1;
    }
    if (r.status == 409) {
      spdlog::error(
          "protocol version mismatch: this worker speaks relief protocol v{}, the coordinator "
          "refused it ({}); upgrade the worker or the coordinator",
          static_cast<int>(wire::PROTOCOL_VERSION), r.error_message());
      return kExitProtocol;
    }
    if (r.status == 401 || r.status == 403) {
      spdlog::error(
          "the coordinator refused the worker token ({}); set --token or "
          "RELIEF_WORKER_TOKEN",
          r.error_message());
      return kExitUnauthorized;
    }
    wire::RegistrationReply reply;
    if (!r.ok() || !reply.ParseFromString(r.body) || reply.worker_id().empty()) {
      spdlog::error("registration failed: {}", r.ok() ? "unreadable reply" : r.error_message());
      return kExitFatal;
    }
    if (reply.protocol_version() != 0 && reply.protocol_version() != wire::PROTOCOL_VERSION) {
      spdlog::error("protocol version mismatch: worker v{}, coordinator v{}",
                    static_cast<int>(wire::PROTOCOL_VERSION), reply.protocol_version());
      return kExitProtocol;
    }
    {
      std::lock_guard<std::mutex> lock(id_mu);
      worker_id = reply.worker_id();
    }
    if (reply.heartbeat_interval_ms() > 0) heartbeat_ms = reply.heartbeat_interval_ms();
    if (reply.lease_timeout_ms() > 0) lease_timeout_ms = reply.lease_timeout_ms();
    backoff_ms = 0;
    w.registered_ = true;
    w.counters_.registrations++;
    spdlog::info("registered as {} (name {}, heartbeat {} ms, lease timeout {} ms)", worker_id,
                 opt.name, heartbeat_ms, lease_timeout_ms);
    set_state(State::kIdle);
    return -1;
  }

  // ---------------------------------------------------------------- idle
  int do_lease() {
    wire::LeaseRequest req;
    req.set_worker_id(id());
    for (const auto& j : jobs)
      if (j->renderer) req.add_cached_specs(j->hash);
    auto r = t->call("POST", "/v1/leases", req.SerializeAsString(), opt.request_timeout_ms);
    if (retryable(r)) {
      backoff(r.error_message());
      return -1;
    }
    backoff_ms = 0;
    if (r.status == 204) {
      idle_wait();
      return -1;
    }
    if (r.status == 404 || r.status == 410) {
      spdlog::warn("the coordinator forgot this worker ({}); registering again", r.error_message());
      w.registered_ = false;
      set_state(State::kStarting);
      return -1;
    }
    if (r.status == 401 || r.status == 403) {
      spdlog::error("the coordinator refused the worker token ({})", r.error_message());
      return kExitUnauthorized;
    }
    wire::Lease lease;
    if (r.status != 200 || !lease.ParseFromString(r.body) || lease.lease_id().empty()) {
      spdlog::warn("unexpected lease reply: {}", r.error_message());
      backoff("bad lease reply");
      return -1;
    }
    idle_ms = 0;
    handle_lease(lease);
    return -1;
  }

  // The spec bytes for a hash: from the cache, or fetched once.
  bool spec_bytes(const std::string& hash, std::string& out, std::string& err) {
    for (auto it = specs.begin(); it != specs.end(); ++it) {
      if (it->first == hash) {
        specs.splice(specs.begin(), specs, it);
        out = it->second;
        return true;
      }
    }
    for (int attempt = 0;; ++attempt) {
      auto r = t->call("GET", "/v1/workers/specs/" + hash, "", opt.request_timeout_ms);
      if (r.ok()) {
        w.counters_.spec_fetches++;
        out = r.body;
        specs.emplace_front(hash, r.body);
        while (specs.size() > std::max(kMinCachedSpecs,
                                       kCachedSpecsPerJob * static_cast<std::size_t>(opt.max_jobs)))
          specs.pop_back();
        return true;
      }
      if (!retryable(r) || attempt >= kSpecFetchRetries || stop_level() >= kStopHurry) {
        err = "cannot fetch job spec " + hash + ": " + r.error_message();
        return false;
      }
      backoff(r.error_message());
    }
  }

  // The job's compiled renderer, built on first use; LRU beyond max_jobs.
  // The words of a lease's time-limit failure: the same on every worker
  // with the same limit, so that the coordinator can tell that two workers
  // failed a job's tiles for one reason.
  std::string time_limit_message(const char* what) const {
    std::ostringstream limit;
    limit << opt.tile_time_limit_s;
    return std::string(what) + " ran past the worker's wall-clock limit of " + limit.str() +
           " s per tile (relief-worker --tile-time-limit)";
  }

  // When this lease's work must be done by.
  Clock::time_point tile_deadline() const {
    if (!(opt.tile_time_limit_s > 0)) return Clock::time_point::max();
    return Clock::now() + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(opt.tile_time_limit_s));
  }

  // `heartbeat` runs during the set-up: its flag cancels it. A set-up
  // cancelled for the lease (gone, or the worker hurrying) is not kept: the
  // job may be tried again; one past the time limit is kept as the job's
  // error, so its other tiles fail at once.
  std::shared_ptr<Job> job_for(const std::string& hash, std::optional<int> frame,
                               bool& transient_error, std::string& err,
                               const LeaseHeartbeat& heartbeat) {
    transient_error = false;
    for (auto it = jobs.begin(); it != jobs.end(); ++it) {
      if ((*it)->hash == hash && (*it)->frame == frame) {
        jobs.splice(jobs.begin(), jobs, it);
        return jobs.front();
      }
    }
    std::string bytes;
    if (!spec_bytes(hash, bytes, err)) {
      transient_error = true;
      return nullptr;
    }
    auto job = std::make_shared<Job>();
    job->hash = hash;
    job->frame = frame;
    wire::JobSpec spec;
    std::vector<scene::Error> errors;
    std::optional<scene::Scene> s;
    if (!spec.ParseFromString(bytes)) {
      job->error = "unreadable job spec";
    } else if (!(s = scene::parse_scene_at(spec.scene(), "", frame, errors))) {
      job->error = "invalid scene:";
      for (const auto& e : errors) job->error += " " + e.to_string() + ";";
    } else {
      render::RenderOptions ro;
      if (!spec.bounds().empty()) ro.bounds = spec.bounds();
      if (spec.tolerance_px() > 0) ro.tolerance_px = spec.tolerance_px();
      if (spec.spp() > 0) ro.spp = spec.spp();
      ro.threads = opt.threads;
      ro.setup_cancel = &heartbeat.cancel_flag();
      if (opt.cache_bytes != -2) s->render.cache_bytes = opt.cache_bytes;
      s->texture_resolver = render::blob_texture_resolver(
          *s, [this](const std::string& sha) { return blob_path(sha); });
      s->blob_path = [this](const std::string& sha) { return blob_path(sha); };
      try {
        auto t0 = Clock::now();
        job->renderer = std::make_unique<render::Renderer>(*s, ro);
        w.counters_.renderers_built++;
        spdlog::info("compiled job spec {} ({} bytes) in {:.3f} s", hash.substr(0, 12),
                     bytes.size(), std::chrono::duration<double>(Clock::now() - t0).count());
      } catch (const render::Cancelled&) {
        if (heartbeat.cancel_reason() != CancelReason::kTimeLimit) {
          transient_error = true;
          err = "the job's set-up was cancelled";
          return nullptr;
        }
        job->error = time_limit_message("the job's set-up");
      } catch (const std::exception& e) {
        job->error = e.what();
      }
    }
    jobs.push_front(job);
    while (jobs.size() > static_cast<std::size_t>(opt.max_jobs)) {
      spdlog::info("evicting the renderer of job spec {}", jobs.back()->hash.substr(0, 12));
      jobs.pop_back();
    }
    return job;
  }

  void post_fail(const wire::Lease& lease, const std::string& message) {
    wire::TileFailure f;
    f.set_worker_id(id());
    f.set_message(message);
    auto r = t->call("POST", "/v1/leases/" + lease.lease_id() + "/fail", f.SerializeAsString(),
                     opt.request_timeout_ms);
    w.counters_.tiles_failed++;
    if (!r.ok())
      spdlog::warn("reporting the failure of lease {}: {}", lease.lease_id(), r.error_message());
  }

  void post_release(const wire::Lease& lease) {
    wire::LeaseRelease rel;
    rel.set_worker_id(id());
    auto r = t->call("POST", "/v1/leases/" + lease.lease_id() + "/release", rel.SerializeAsString(),
                     kReleaseTimeoutMs);
    w.counters_.tiles_released++;
    if (r.ok())
      spdlog::info("released lease {}", lease.lease_id());
    else
      spdlog::warn("releasing lease {}: {}", lease.lease_id(), r.error_message());
  }

  void after_tile() { set_state(stop_level() >= kStopDrain ? State::kDraining : State::kIdle); }

  // ----------------------------------------------------------- rendering
  void handle_lease(const wire::Lease& lease) {
    set_state(stop_level() >= kStopDrain ? State::kDraining : State::kRendering);
    const auto& task = lease.task();
    spdlog::info("lease {}: job {} tile {} [{},{})x[{},{}){} attempt {}", lease.lease_id(),
                 task.job_id(), task.tile_index(), task.x0(), task.x1(), task.y0(), task.y1(),
                 task.has_frame() ? " frame " + std::to_string(task.frame()) : std::string(),
                 lease.attempt());
    if (stop_level() >= kStopDrain) {
      // Granted after the stop request: not the current tile; give it back
      // now rather than make the coordinator wait for the lease to expire.
      post_release(lease);
      return after_tile();
    }
    // Heartbeats (and the time limit) cover the job's set-up as well as the
    // tile: a set-up that runs long must neither lose the lease nor hang.
    LeaseHeartbeat heartbeat(*t, lease.lease_id(), id(), heartbeat_ms, w.stop_level_,
                             tile_deadline());
    if (std::shared_ptr<Job> job = renderable_job(lease, heartbeat))
      render_tile(lease, *job, heartbeat);
    after_tile();
  }

  // The lease's job with its compiled renderer, or nullptr when the tile
  // cannot be rendered (the failure reported where the tile should fail).
  std::shared_ptr<Job> renderable_job(const wire::Lease& lease, LeaseHeartbeat& heartbeat) {
    const auto& task = lease.task();
    bool transient = false;
    std::string err;
    const std::optional<int> frame =
        task.has_frame() ? std::optional<int>(task.frame()) : std::nullopt;
    auto job = job_for(task.content_hash(), frame, transient, err, heartbeat);
    if (!job) {
      // Spec unavailable: the coordinator is away or lost it; the lease
      // expires and the tile is re-queued. A set-up cancelled for a hurry
      // gives the lease back at once.
      spdlog::error("lease {}: {}", lease.lease_id(), err);
      heartbeat.stop();
      if (heartbeat.cancel_reason() == CancelReason::kHurry) {
        post_release(lease);
      } else if (!transient) {
        post_fail(lease, err);
      }
      return nullptr;
    }
    if (!job->renderer) {
      spdlog::error("lease {}: job {} cannot render: {}", lease.lease_id(), task.job_id(),
                    job->error);
      post_fail(lease, job->error);
      return nullptr;
    }
    if (task.x1() <= task.x0() || task.y1() <= task.y0()) {
      post_fail(lease, "empty tile region");
      return nullptr;
    }
    return job;
  }

  // Renders the leased crop with heartbeats running, then uploads it; a
  // cancelled render is released (hurry) or dropped (lease gone), a failed
  // one reported.
  void render_tile(const wire::Lease& lease, Job& job, LeaseHeartbeat& heartbeat) {
    const auto& task = lease.task();
    render::RenderStats stats;
    image::Image img;
    std::array<int, 4> crop{task.x0(), task.y0(), task.x1(), task.y1()};
    try {
      img = job.renderer->render(
          crop, stats,
          [&heartbeat](int d, int total, std::uint64_t) {
            heartbeat.set_progress(total > 0 ? static_cast<double>(d) / total : 0.0);
          },
          &heartbeat.cancel_flag());
    } catch (const render::Cancelled&) {
      heartbeat.stop();
      if (heartbeat.cancel_reason() == CancelReason::kHurry) {
        spdlog::info("lease {}: render cancelled (shutting down)", lease.lease_id());
        post_release(lease);
      } else if (heartbeat.cancel_reason() == CancelReason::kTimeLimit) {
        const std::string why = time_limit_message("the tile");
        spdlog::error("lease {}: {}", lease.lease_id(), why);
        post_fail(lease, why);
      } else {
        w.counters_.tiles_cancelled++;
        spdlog::info("lease {}: tile dropped", lease.lease_id());
      }
      return;
    } catch (const std::exception& e) {
      heartbeat.stop();
      spdlog::error("lease {}: render failed: {}", lease.lease_id(), e.what());
      post_fail(lease, e.what());
      return;
    }
    heartbeat.stop();
    w.counters_.tiles_rendered++;
    upload(lease, img, stats);
  }

  void upload(const wire::Lease& lease, const image::Image& img, const render::RenderStats& stats) {
    wire::TileResult res;
    res.set_worker_id(id());
    res.set_width(img.width);
    res.set_height(img.height);
    res.set_channels(image::Image::kChannels);
    std::string pixels = job::encode_floats(img.pixels.data(), img.pixels.size());
    res.set_checksum(job::checksum(pixels));
    if (corrupt_left > 0 && !pixels.empty()) {
      // Testing hook: the bytes no longer match their checksum.
      --corrupt_left;
      pixels[pixels.size() / 2] = static_cast<char>(pixels[pixels.size() / 2] ^ 0x40);
      spdlog::warn("RELIEF_WORKER_CORRUPT_TILES: corrupting the pixels of lease {}",
                   lease.lease_id());
    }
    res.set_pixels(std::move(pixels));
    auto* ts = res.mutable_stats();
    ts->set_time_s(stats.time_s);
    ts->set_rays(stats.rays);
    ts->set_range_evals(stats.range_evals);
    ts->set_boxes_tested(stats.boxes_tested);
    ts->set_cache_hits(stats.cache_hits);
    ts->set_cache_misses(stats.cache_misses);
    ts->set_cache_evictions(stats.cache_evictions);
    ts->set_cache_peak_bytes(stats.cache_peak_bytes);
    std::string body = res.SerializeAsString();

    // The coordinator may be restarting: retry for about two lease timeouts
    // (a persisted lease is still valid after a restart).
    auto give_up =
        Clock::now() + std::chrono::milliseconds(std::max(kMinUploadRetryMs, 2 * lease_timeout_ms));
    for (;;) {
      auto r = t->call("POST", "/v1/leases/" + lease.lease_id() + "/result", body,
                       opt.upload_timeout_ms);
      if (r.ok()) {
        backoff_ms = 0;
        wire::TileResultReply reply;
        reply.ParseFromString(r.body);
        w.counters_.results_accepted++;
        spdlog::info("lease {}: tile {} uploaded ({} bytes, {:.3f} s){}", lease.lease_id(),
                     lease.task().tile_index(), body.size(), stats.time_s,
                     reply.accepted() ? "" : " (duplicate)");
        return;
      }
      if (r.status == 422) {
        w.counters_.results_rejected++;
        spdlog::warn("lease {}: the coordinator rejected the tile ({})", lease.lease_id(),
                     r.error_message());
        return;
      }
      if (!retryable(r)) {
        spdlog::warn("lease {}: result not taken ({})", lease.lease_id(), r.error_message());
        return;
      }
      if (stop_level() >= kStopHurry || Clock::now() > give_up) {
        spdlog::error("lease {}: giving up the upload ({})", lease.lease_id(), r.error_message());
        return;
      }
      backoff(r.error_message());
    }
  }

  void deregister() {
    if (!w.registered_) return;
    for (int attempt = 0; attempt < kDeregisterAttempts; ++attempt) {
      auto r = t->call("POST", "/v1/workers/" + id() + "/deregister", "", kDeregisterTimeoutMs);
      if (r.ok() || !retryable(r)) {
        if (r.ok())
          spdlog::info("deregistered {}", id());
        else
          spdlog::warn("deregistering: {}", r.error_message());
        break;
      }
      if (attempt == kDeregisterAttempts - 1) spdlog::warn("deregistering: {}", r.error_message());
      std::this_thread::sleep_for(std::chrono::milliseconds(kDeregisterRetryMs));
    }
    w.registered_ = false;
  }
};

Worker::Worker(Options opt, std::unique_ptr<Transport> transport)
    : impl_(std::make_unique<Impl>(*this, std::move(opt), std::move(transport))) {}
Worker::~Worker() = default;

std::string Worker::worker_id() const { return impl_->id(); }

void Worker::request_stop() noexcept { stop_level_.fetch_add(1); }
void Worker::request_hurry() noexcept {
  int l = stop_level_.load();
  while (l < 2 && !stop_level_.compare_exchange_weak(l, 2)) {
  }
}

int Worker::run() {
  Impl& m = *impl_;
  m.set_state(State::kStarting);
  int rc = kExitOk;
  while (m.stop_level() == 0) {
    int r = -1;
    if (state_ == State::kStarting)
      r = m.do_register();
    else
      r = m.do_lease();
    if (r >= 0) {
      rc = r;
      break;
    }
  }
  if (rc == kExitOk) {
    m.set_state(State::kDraining);
    m.deregister();
  }
  m.jobs.clear();
  m.set_state(State::kStopped);
  return rc;
}

}  // namespace relief::worker_daemon
