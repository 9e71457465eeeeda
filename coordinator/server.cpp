// The HTTP layer's routing and handlers: one table of (method, path pattern,
// auth role, handler) routes that a catch-all dispatcher matches, checks the
// bearer token for, and calls; every error leaves as the JSON error body.
#include "coordinator/server.h"

#include <httplib.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <list>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "coordinator/blob_store.h"
#include "coordinator/ui_files.h"
#include "proto/job.h"

namespace relief::coordinator {

using nlohmann::json;

namespace {

constexpr const char* kProtobuf = "application/x-protobuf";
constexpr const char* kJson = "application/json";
constexpr const char* kPrometheusText = "text/plain; version=0.0.4";
constexpr const char* kBearerScheme = "bearer";  // compared case-insensitively
/// The body limit of the worker routes other than a tile result (their
/// messages are a few hundred bytes).
constexpr std::size_t kSmallBodyBytes = 64u << 10;
/// The Retry-After of a 503, seconds.
constexpr int kRetryAfterS = 1;
/// Finished jobs are purged at most every this many lease sweeps, and
/// this many times per retention period when that is shorter.
constexpr int kSweepsPerPurge = 60;
constexpr double kPurgesPerRetention = 4;
constexpr double kMsPerDay = 86400000.0;
/// The owner id of a token: this many hex digits of its SHA-256.
constexpr std::size_t kOwnerHexDigits = 12;

/// The id in a route's path (a job, worker or lease id), and a spec's hash.
constexpr const char* kIdPattern = "([A-Za-z0-9_-]{1,64})";
constexpr const char* kContentHashPattern = "([0-9a-f]{64})";

/// A tile result's bytes per pixel (9 float channels), and room for the
/// rest of its message: the server's body limit fits the largest tile.
constexpr std::size_t kResultBytesPerPixel = 36;
constexpr std::size_t kResultOverheadBytes = 1u << 20;
constexpr int kMinHttpThreads = 2;

/// The lease sweeper runs this many times per lease timeout, within bounds.
constexpr int kSweepsPerLeaseTimeout = 4;
constexpr int kMinSweepMs = 50, kMaxSweepMs = 1000;

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

void send_error(httplib::Response& res, const ApiError& e) {
  json err = {{"code", e.code}, {"message", e.what()}};
  if (e.code == "shader_syntax") {
    err["line"] = e.line;
    err["column"] = e.column;
    err["file"] = e.file;
  }
  if (!e.path.empty()) err["path"] = e.path;
  res.status = e.status;
  res.set_content(dump(json{{"error", err}}), kJson);
}

json status_json(const wire::JobStatus& s) {
  return json{{"id", s.id()},
              {"state", s.state()},
              {"name", s.name()},
              {"priority", s.priority()},
              {"width", s.width()},
              {"height", s.height()},
              {"tiles_total", s.tiles_total()},
              {"tiles_queued", s.tiles_queued()},
              {"tiles_running", s.tiles_running()},
              {"tiles_done", s.tiles_done()},
              {"tiles_failed", s.tiles_failed()},
              {"progress", s.progress()},
              {"eta_s", s.eta_s()},
              {"error", s.error()},
              {"content_hash", s.content_hash()},
              {"spec_bytes", s.spec_bytes()},
              {"created_unix_ms", s.created_unix_ms()},
              {"started_unix_ms", s.started_unix_ms()},
              {"finished_unix_ms", s.finished_unix_ms()},
              {"workers", s.workers()},
              {"owner", s.owner()},
              {"frame_start", s.frame_start()},
              {"frame_end", s.frame_end()},
              {"frame_step", s.frame_step()},
              {"frames", s.frames()}};
}

/// Constant-time comparison: a token check must not leak how much matched.
bool same_token(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= a[i] ^ b[i % std::max<std::size_t>(1, b.size())];
  return diff == 0;
}

template <class Msg>
Msg parse_body(const std::string& body) {
  Msg m;
  if (!m.ParseFromString(body)) {
    throw ApiError(
        400, "bad_request",
        "the body is not a valid relief.wire." + m.GetDescriptor()->name() + " protobuf message");
  }
  return m;
}

void send_proto(httplib::Response& res, const google::protobuf::Message& m) {
  res.status = 200;
  res.set_content(m.SerializeAsString(), kProtobuf);
}

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

std::string metrics_text(const Metrics& m) {
  std::ostringstream o;
  o << "# HELP relief_jobs Jobs by state.\n# TYPE relief_jobs gauge\n";
  for (const auto& [s, n] : m.jobs) o << "relief_jobs{state=\"" << s << "\"} " << n << "\n";
  o << "# HELP relief_tiles Tiles of all jobs by state.\n# TYPE relief_tiles gauge\n";
  for (const auto& [s, n] : m.tiles) o << "relief_tiles{state=\"" << s << "\"} " << n << "\n";
  o << "# HELP relief_workers_alive Registered workers seen within 9 heartbeat intervals.\n"
    << "# TYPE relief_workers_alive gauge\nrelief_workers_alive " << m.workers_alive << "\n";
  o << "# HELP relief_lease_expiries_total Leases that passed their deadline.\n"
    << "# TYPE relief_lease_expiries_total counter\nrelief_lease_expiries_total "
    << m.lease_expiries_total << "\n";
  o << "# HELP relief_tiles_accepted_total Tile results accepted.\n"
    << "# TYPE relief_tiles_accepted_total counter\nrelief_tiles_accepted_total "
    << m.tiles_accepted_total << "\n";
  o << "# HELP relief_tile_latency_seconds From lease grant to accepted result.\n"
    << "# TYPE relief_tile_latency_seconds histogram\n";
  for (std::size_t i = 0; i < m.latency_bounds.size(); ++i) {
    o << "relief_tile_latency_seconds_bucket{le=\"" << m.latency_bounds[i] << "\"} "
      << m.latency_buckets[i] << "\n";
  }
  o << "relief_tile_latency_seconds_bucket{le=\"+Inf\"} " << m.latency_count << "\n"
    << "relief_tile_latency_seconds_sum " << m.latency_sum_s << "\n"
    << "relief_tile_latency_seconds_count " << m.latency_count << "\n";
  o << "# HELP relief_coordinator_cpu_seconds_total CPU time of the coordinator process.\n"
    << "# TYPE relief_coordinator_cpu_seconds_total counter\n"
    << "relief_coordinator_cpu_seconds_total " << cpu_seconds() << "\n";
  return o.str();
}

/// Who may call a route: anyone, or the holder of the client or worker token.
enum class Auth { kNone, kClient, kWorker };

/// Who called: the role its token gives, and the owner its jobs count for.
struct Caller {
  bool is_operator = false;
  std::string owner;
};

/// A handled request's reply with an empty protobuf body.
void send_empty_proto(httplib::Response& res) { res.set_content("", kProtobuf); }

json tile_json(const TileInfo& t) {
  return json{{"index", t.index},
              {"state", std::string(to_string(t.state))},
              {"attempts", t.attempts},
              {"leases_granted", t.attempts},
              {"failures", t.failures},
              {"results_received", t.results_received},
              {"results_accepted", t.results_accepted}};
}

/// Removes a temporary file when it goes out of scope.
struct RemoveOnExit {
  std::string path;
  ~RemoveOnExit() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
  }
};

/// httplib's own refusals (body over the limit, malformed requests) reach
/// the error handler with no body; ours already carry their JSON.
httplib::Server::HandlerResponse fill_empty_error(const httplib::Request&, httplib::Response& res) {
  if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
  std::string code = "bad_request", msg = "bad request";
  if (res.status == 413) {
    code = "too_large";
    msg = "the body is over the server's limit";
  } else if (res.status == 404) {
    code = "not_found";
    msg = "not found";
  } else if (res.status >= 500) {
    code = "internal";
    msg = "internal error";
  }
  send_error(res, ApiError(res.status, code, msg));
  return httplib::Server::HandlerResponse::Handled;
}

/// An exception that escaped a handler (dispatch catches them all; this is
/// the last line): a 500.
void send_exception(const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
  std::string what = "unknown error";
  try {
    std::rethrow_exception(ep);
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
  }
  send_error(res, ApiError(500, "internal", what));
}

/// The front's limits with the server's thread count on both busy lanes.
FrontLimits front_limits(const ServerOptions& o) {
  FrontLimits l = o.front;
  l.client_threads = l.worker_threads = std::max(kMinHttpThreads, o.threads);
  return l;
}

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

/// The token of an `Authorization: Bearer TOKEN` header (the scheme in any
/// case, RFC 9110 section 11.1); nullopt for any other header.
std::optional<std::string> bearer_token(const std::string& h) {
  const std::size_t sp = h.find(' ');
  if (sp == std::string::npos || lower(h.substr(0, sp)) != kBearerScheme) return std::nullopt;
  const std::size_t t = h.find_first_not_of(' ', sp);
  if (t == std::string::npos) return std::nullopt;
  return h.substr(t);
}

std::string owner_of(const std::string& token) {
  return "c" + job::sha256_hex(token).substr(0, kOwnerHexDigits);
}

/// One encoded image kept while its job's state and tile count stay.
struct CachedImage {
  std::string key;  ///< job id and extension
  std::string state;
  int tiles_done = 0;
  bool complete = false;
  std::string bytes;
};

}  // namespace

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host == "[::1]" || host.rfind("127.", 0) == 0;
}

struct Server::Impl {
  using Request = const httplib::Request&;
  using Response = httplib::Response&;
  using Match = const std::smatch&;
  using Body = const std::string&;
  using Handler = void (Impl::*)(Request, Response, Match, Body, const Caller&);

  struct Route {
    std::string method;
    std::regex pattern;
    Auth auth;
    Handler handle;
    std::size_t body_limit;
  };

  Impl(Coordinator& coord, const ServerOptions& o) : c(coord), opt(o), http(front_limits(o)) {}

  Coordinator& c;
  const ServerOptions& opt;
  GuardedServer http;
  std::vector<Route> routes;
  std::thread listener, sweeper;
  std::mutex mu;
  std::condition_variable cv;
  bool stopping = false;
  std::atomic<bool> listen_returned{false};
  std::size_t result_limit = 0;  ///< the largest tile result's body
  /// Image assemblies running now, and the cache of encoded images (most
  /// recent first).
  std::atomic<int> assembling{0};
  std::mutex cache_mu;
  std::list<CachedImage> cache;
  std::size_t cache_bytes = 0;
  std::atomic<std::uint64_t> images_refused{0}, image_cache_hits{0};
  std::atomic<std::uint64_t> tmp_seq{0};  ///< names the temporary image files

  /// The route table (docs/http-api.md), matched in this order.
  void add_routes(std::size_t max_tile) {
    result_limit = max_tile * max_tile * kResultBytesPerPixel + kResultOverheadBytes;
    const std::string id = kIdPattern;
    const std::size_t small = kSmallBodyBytes;
    const struct {
      const char* method;
      std::string pattern;
      Auth auth;
      Handler handle;
      std::size_t body_limit;
    } table[] = {
        {"GET", "/healthz", Auth::kNone, &Impl::healthz, 0},
        {"GET", "/metrics", Auth::kNone, &Impl::metrics, 0},
        // ----- client routes
        {"POST", "/v1/jobs", Auth::kClient, &Impl::submit_job, opt.max_body_bytes},
        {"GET", "/v1/jobs", Auth::kClient, &Impl::list_jobs, 0},
        {"GET", "/v1/jobs/" + id, Auth::kClient, &Impl::get_job, 0},
        {"DELETE", "/v1/jobs/" + id, Auth::kClient, &Impl::cancel_job, small},
        {"GET", "/v1/jobs/" + id + "/image\\.(exr|png)", Auth::kClient, &Impl::job_image, 0},
        // ----- frames and the dashboard (docs/http-api.md, "Frames" and "Dashboard")
        {"GET", "/v1/jobs/" + id + "/frames/(-?[0-9]{1,7})/image\\.(exr|png)", Auth::kClient,
         &Impl::frame_image, 0},
        {"GET", "/v1/jobs/" + id + "/tiles", Auth::kClient, &Impl::job_tiles, 0},
        {"POST", "/v1/jobs/" + id + "/retry", Auth::kClient, &Impl::retry_job, small},
        {"GET", "/v1/workers", Auth::kClient, &Impl::list_workers, 0},
        {"GET", "/", Auth::kNone, &Impl::ui_file, 0},
        {"GET", "/ui/([a-z0-9_-]{1,64}\\.(html|js|css|svg))", Auth::kNone, &Impl::ui_file, 0},
        {"PUT", "/v1/blobs/([^/]{1,128})", Auth::kClient, &Impl::put_blob, blob_limit()},
        {"GET", "/v1/blobs/([^/]{1,128})", Auth::kWorker, &Impl::get_blob, 0},
        // ----- worker routes
        {"POST", "/v1/workers/register", Auth::kWorker, &Impl::register_worker, small},
        {"POST", "/v1/workers/" + id + "/deregister", Auth::kWorker, &Impl::deregister_worker,
         small},
        {"GET", std::string("/v1/workers/specs/") + kContentHashPattern, Auth::kWorker,
         &Impl::job_spec, 0},
        {"POST", "/v1/leases", Auth::kWorker, &Impl::lease, small},
        {"POST", "/v1/leases/" + id + "/heartbeat", Auth::kWorker, &Impl::heartbeat, small},
        {"POST", "/v1/leases/" + id + "/result", Auth::kWorker, &Impl::result, result_limit},
        {"POST", "/v1/leases/" + id + "/fail", Auth::kWorker, &Impl::fail, small},
        {"POST", "/v1/leases/" + id + "/release", Auth::kWorker, &Impl::release, small},
    };
    for (const auto& r : table)
      routes.push_back({r.method, std::regex(r.pattern), r.auth, r.handle, r.body_limit});
  }

  // ----- blobs (blob_store.h; docs/http-api.md, "Blobs")

  std::size_t blob_limit() const {
    return c.options().blobs ? static_cast<std::size_t>(c.options().blobs->limits().max_blob_bytes)
                             : 0;
  }
  BlobStore& blob_store() const {
    if (!c.options().blobs) throw ApiError(404, "not_found", "this coordinator keeps no blobs");
    return *c.options().blobs;
  }
  void put_blob(Request, Response res, Match m, Body body, const Caller&) {
    if (!c.read_only_reason().empty()) {
      throw ApiError(503, "read_only", "the store takes no writes: " + c.read_only_reason());
    }
    const bool created = blob_store().put(m[1], body);
    res.status = created ? 201 : 200;
    res.set_content(dump(json{{"blob", std::string(m[1])}, {"bytes", body.size()}}), kJson);
  }
  void get_blob(Request, Response res, Match m, Body, const Caller&) {
    res.set_content(blob_store().get(m[1]), "application/octet-stream");
  }

  // ----- public routes

  void healthz(Request, Response res, Match, Body, const Caller&) {
    const std::string why = c.read_only_reason();
    if (why.empty()) {
      res.set_content(R"({"status":"ok"})", kJson);
    } else {
      // Still 200: the process is up and serves reads; a liveness probe
      // must not restart it into the same full disk. The body says why.
      res.set_content(dump(json{{"status", "read_only"}, {"reason", why}}), kJson);
    }
  }

  void metrics(Request, Response res, Match, Body, const Caller&) {
    const FrontCounters f = http.counters();
    std::ostringstream o;
    o << metrics_text(c.metrics());
    o << "# HELP relief_http_refused_total Connections and requests the HTTP front refused.\n"
      << "# TYPE relief_http_refused_total counter\n"
      << "relief_http_refused_total{reason=\"head_timeout\"} " << f.head_timeouts << "\n"
      << "relief_http_refused_total{reason=\"busy\"} " << f.refused_busy << "\n"
      << "relief_http_refused_total{reason=\"head_too_large\"} " << f.refused_head_size << "\n"
      << "relief_http_refused_total{reason=\"image_busy\"} " << images_refused << "\n"
      << "# HELP relief_http_connections Open client connections.\n"
      << "# TYPE relief_http_connections gauge\nrelief_http_connections " << f.open_connections
      << "\n"
      << "# HELP relief_image_cache_hits_total Image requests served from the cache.\n"
      << "# TYPE relief_image_cache_hits_total counter\nrelief_image_cache_hits_total "
      << image_cache_hits << "\n";
    res.set_content(o.str(), kPrometheusText);
  }

  // ----- client routes

  void submit_job(Request, Response res, Match, Body body, const Caller& who) {
    if (body.size() > opt.max_body_bytes) {
      throw ApiError(413, "too_large",
                     "the job is " + std::to_string(body.size()) + " bytes; the limit is " +
                         std::to_string(opt.max_body_bytes));
    }
    Submitter s;
    s.owner = who.owner;
    s.max_priority = who.is_operator ? 1000000 : opt.max_client_priority;
    wire::JobStatus st = c.submit(body, s);
    res.status = 201;
    res.set_header("Location", "/v1/jobs/" + st.id());
    res.set_content(dump(status_json(st)), kJson);
  }

  void list_jobs(Request, Response res, Match, Body, const Caller&) {
    json jobs = json::array();
    for (const wire::JobStatus& s : c.list_jobs()) jobs.push_back(status_json(s));
    res.set_content(dump(json{{"jobs", jobs}}), kJson);
  }

  void get_job(Request req, Response res, Match m, Body, const Caller&) {
    json j = status_json(c.job(m[1]));
    if (req.has_param("tiles") && req.get_param_value("tiles") != "0") {
      json tiles = json::array();
      for (const TileInfo& t : c.tiles(m[1])) tiles.push_back(tile_json(t));
      j["tiles"] = tiles;
    }
    res.set_content(dump(j), kJson);
  }

  void cancel_job(Request, Response res, Match m, Body, const Caller&) {
    res.set_content(dump(status_json(c.cancel(m[1]))), kJson);
  }

  /// Counts an image assembly for its lifetime; `ok` is false when
  /// max_image_assemblies already run.
  struct AssemblySlot {
    explicit AssemblySlot(std::atomic<int>& n, int max) : n_(n) { ok = ++n_ <= max; }
    ~AssemblySlot() { --n_; }
    AssemblySlot(const AssemblySlot&) = delete;
    AssemblySlot& operator=(const AssemblySlot&) = delete;
    bool ok;

   private:
    std::atomic<int>& n_;
  };

  /// The image of a job: from the cache while the job's state and tile
  /// count are those it was assembled at; else assembled (at most
  /// max_image_assemblies at once: beyond, 503 and Retry-After), written to
  /// a temporary file in the data directory (the writers take a path) and
  /// read back. An image that cannot be written is an error, never 200 with
  /// no bytes.
  void job_image(Request, Response res, Match m, Body, const Caller&) {
    send_image(res, m[1], m[2], std::nullopt);
  }

  void send_image(Response res, const std::string& id, const std::string& ext,
                  std::optional<int> frame) {
    const std::string key = id + (frame ? "." + std::to_string(*frame) : "") + "." + ext;
    const wire::JobStatus st = c.job(id);  // 404 for an unknown job
    if (serve_cached(res, key, st.state(), st.tiles_done(), ext)) return;
    AssemblySlot slot(assembling, opt.max_image_assemblies);
    if (!slot.ok) {
      images_refused++;
      res.set_header("Retry-After", std::to_string(kRetryAfterS));
      throw ApiError(
          503, "busy",
          std::to_string(opt.max_image_assemblies) + " images are being assembled; retry later");
    }
    Assembled a = c.assemble(id, frame);
    const std::string tmp = c.options().data_dir + "/tmp-" + std::to_string(++tmp_seq) + "." + ext;
    RemoveOnExit remove{tmp};
    std::string bytes;
    try {
      if (ext == "exr") {
        image::write_exr(a.image, tmp);
      } else {
        image::write_png(a.image, tmp);
      }
      std::ifstream in(tmp, std::ios::binary);
      std::ostringstream ss;
      ss << in.rdbuf();
      bytes = ss.str();
    } catch (const std::exception& e) {
      throw ApiError(500, "image_unavailable",
                     "the image of job " + id + " could not be written: " + e.what());
    }
    if (bytes.empty()) {
      throw ApiError(500, "image_unavailable",
                     "the image of job " + id + " could not be written (is the disk full?)");
    }
    // Kept under the job's state and done tiles as the status read them, the
    // key the next request compares: for a frame, a.tiles_done counts only
    // that frame's tiles.
    remember(key, st.state(), st.tiles_done(), a.complete, bytes);
    res.set_header("X-Relief-Complete", a.complete ? "true" : "false");
    res.set_content(std::move(bytes), ext == "exr" ? "image/x-exr" : "image/png");
  }

  bool serve_cached(Response res, const std::string& key, const std::string& state, int tiles_done,
                    const std::string& ext) {
    std::lock_guard lock(cache_mu);
    for (auto it = cache.begin(); it != cache.end(); ++it) {
      if (it->key != key) continue;
      if (it->state != state || it->tiles_done != tiles_done) return false;
      cache.splice(cache.begin(), cache, it);
      image_cache_hits++;
      res.set_header("X-Relief-Complete", it->complete ? "true" : "false");
      res.set_content(it->bytes, ext == "exr" ? "image/x-exr" : "image/png");
      return true;
    }
    return false;
  }

  void remember(const std::string& key, const std::string& state, int tiles_done, bool complete,
                const std::string& bytes) {
    if (bytes.size() > opt.image_cache_bytes) return;
    std::lock_guard lock(cache_mu);
    for (auto it = cache.begin(); it != cache.end(); ++it) {
      if (it->key == key) {
        cache_bytes -= it->bytes.size();
        cache.erase(it);
        break;
      }
    }
    cache.push_front({key, state, tiles_done, complete, bytes});
    cache_bytes += bytes.size();
    while (cache_bytes > opt.image_cache_bytes) {
      cache_bytes -= cache.back().bytes.size();
      cache.pop_back();
    }
  }

  // ----- frames and the dashboard

  void frame_image(Request, Response res, Match m, Body, const Caller&) {
    send_image(res, m[1], m[3], std::stoi(m[2]));
  }

  void job_tiles(Request req, Response res, Match m, Body, const Caller&) {
    std::optional<int> frame;
    if (req.has_param("frame")) {
      const std::string f = req.get_param_value("frame");
      static const std::regex kFrame("-?[0-9]{1,7}");
      if (!std::regex_match(f, kFrame))
        throw ApiError(400, "bad_request", "frame must be an integer, not '" + f + "'");
      frame = std::stoi(f);
    }
    json tiles = json::array();
    for (const TileDetail& t : c.tile_details(m[1], frame)) {
      json j = {{"index", t.index},
                {"frame", t.frame},
                {"x0", t.x0},
                {"y0", t.y0},
                {"x1", t.x1},
                {"y1", t.y1},
                {"state", std::string(to_string(t.state))},
                {"attempts", t.attempts},
                {"failures", t.failures},
                {"done_by", t.done_by},
                {"leased_to", t.leased_to},
                {"last_error", t.last_error}};
      if (t.time_s) j["time_s"] = *t.time_s;
      if (t.range_evals) j["range_evals"] = *t.range_evals;
      if (t.cache_hits) j["cache_hits"] = *t.cache_hits;
      if (t.cache_misses) j["cache_misses"] = *t.cache_misses;
      if (t.latency_ms) j["latency_ms"] = *t.latency_ms;
      tiles.push_back(j);
    }
    res.set_content(dump(json{{"id", std::string(m[1])}, {"tiles", tiles}}), kJson);
  }

  void retry_job(Request, Response res, Match m, Body, const Caller&) {
    res.set_content(dump(status_json(c.retry(m[1]))), kJson);
  }

  void list_workers(Request, Response res, Match, Body, const Caller&) {
    json out = json::array();
    const std::int64_t now = c.options().clock();
    for (const WorkerRow& w : c.workers()) {
      json j = {{"id", w.id},
                {"name", w.name},
                {"state", std::string(to_string(w.state))},
                {"threads", w.threads},
                {"build", w.build},
                {"registered_unix_ms", w.registered_ms},
                {"last_seen_unix_ms", w.last_seen_ms},
                {"last_seen_s_ago", std::max<std::int64_t>(0, now - w.last_seen_ms) / 1000.0},
                {"tiles_done", w.tiles_done},
                {"failures", w.failures},
                {"blocklisted_jobs", w.blocklisted_jobs},
                {"rendering", !w.current_job.empty()}};
      if (!w.current_job.empty()) j["current"] = {{"job", w.current_job}, {"tile", w.current_tile}};
      out.push_back(j);
    }
    res.set_content(dump(json{{"workers", out}}), kJson);
  }

  /// The dashboard's static files (coordinator/ui/, embedded at build time).
  /// They hold no data and no secret: every datum comes from the API with
  /// the client token the page keeps in sessionStorage.
  void ui_file(Request, Response res, Match m, Body, const Caller&) {
    const std::string name = m.size() > 1 && m[1].matched ? std::string(m[1]) : "index.html";
    const UiFile* f = find_ui_file(name);
    if (!f) throw ApiError(404, "not_found", "no dashboard file '" + name + "'");
    res.set_header("Content-Security-Policy",
                   "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob:; "
                   "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors "
                   "'none'");
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("X-Frame-Options", "DENY");
    res.set_header("Referrer-Policy", "no-referrer");
    res.set_header("Cache-Control", "no-cache");
    res.set_content(std::string(f->data, f->size), f->content_type);
  }

  // ----- worker routes

  void register_worker(Request, Response res, Match, Body body, const Caller&) {
    send_proto(res, c.register_worker(parse_body<wire::WorkerRegistration>(body)));
  }

  void deregister_worker(Request, Response res, Match m, Body, const Caller&) {
    c.deregister_worker(m[1]);
    send_empty_proto(res);
  }

  void job_spec(Request, Response res, Match m, Body, const Caller&) {
    send_proto(res, c.spec(m[1]));
  }

  void lease(Request, Response res, Match, Body body, const Caller&) {
    auto l = c.lease(parse_body<wire::LeaseRequest>(body));
    if (!l) {
      res.status = 204;
      return;
    }
    send_proto(res, *l);
  }

  void heartbeat(Request, Response res, Match m, Body body, const Caller&) {
    send_proto(res, c.heartbeat(m[1], parse_body<wire::Heartbeat>(body)));
  }

  void result(Request, Response res, Match m, Body body, const Caller&) {
    send_proto(res, c.result(m[1], parse_body<wire::TileResult>(body)));
  }

  void fail(Request, Response res, Match m, Body body, const Caller&) {
    c.fail(m[1], parse_body<wire::TileFailure>(body));
    send_empty_proto(res);
  }

  void release(Request, Response res, Match m, Body body, const Caller&) {
    c.release(m[1], parse_body<wire::LeaseRelease>(body));
    send_empty_proto(res);
  }

  // ----- dispatch

  /// Every request: routed, and any error sent as the JSON error body.
  void dispatch(Request req, Response res, Body body) {
    try {
      route(req, res, body);
    } catch (const ApiError& e) {
      if (e.status >= 500) spdlog::error("{} {}: {}", req.method, req.path, e.what());
      if (e.status == 503 && !res.has_header("Retry-After"))
        res.set_header("Retry-After", std::to_string(kRetryAfterS));
      send_error(res, e);
    } catch (const DbError& e) {
      spdlog::error("{} {}: {}", req.method, req.path, e.what());
      c.note_storage_failure(e);
      send_error(res, ApiError(500, "internal", e.what()));
    } catch (const std::exception& e) {
      spdlog::error("{} {}: {}", req.method, req.path, e.what());
      send_error(res, ApiError(500, "internal", e.what()));
    }
  }

  /// The route of a request (HEAD as GET); nullptr with `allowed` filled
  /// when only other methods match the path, nullptr and empty when none.
  const Route* find_route(Request req, std::smatch& m, std::set<std::string>& allowed) const {
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    for (const Route& rt : routes) {
      if (!std::regex_match(req.path, m, rt.pattern)) continue;
      if (rt.method != method) {
        allowed.insert(rt.method);
        continue;
      }
      return &rt;
    }
    return nullptr;
  }

  /// The first route whose pattern and method match handles the request; a
  /// path that matches only other methods is a 405, one that matches
  /// nothing a 404.
  void route(Request req, Response res, Body body) {
    std::smatch m;
    std::set<std::string> allowed;
    const Route* rt = find_route(req, m, allowed);
    if (!rt) {
      if (!allowed.empty()) throw method_not_allowed(allowed, req, res);
      throw ApiError(404, "not_found", "no route " + req.method + " " + req.path);
    }
    const Caller who = authorize(rt->auth, req, res);
    (this->*rt->handle)(req, res, m, body, who);
  }

  /// Before any body is read (httplib's pre-routing handler): a request
  /// with a body is refused here, its body unread and its connection closed
  /// after the reply, when its route, method or token is wrong, its body is
  /// compressed (no request is ever decompressed), multipart, or declared
  /// larger than its route's limit. So no unauthenticated byte of a body is
  /// buffered, and gzip or chunked bodies cannot pass the limits.
  httplib::Server::HandlerResponse screen(Request req, Response res) {
    const bool has_body =
        req.has_header("Transfer-Encoding") ||
        (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0");
    const bool reads_body = req.method == "POST" || req.method == "PUT" || req.method == "PATCH" ||
                            req.method == "DELETE";
    if (!has_body) {
      if (reads_body && !req.has_header("Content-Length") && req.method != "DELETE") {
        // httplib would read such a body until the connection closes.
        GuardedServer::close_after_reply();
        send_error(res, ApiError(400, "bad_request",
                                 "a " + req.method + " needs a Content-Length header"));
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    }
    if (!reads_body) GuardedServer::close_after_reply();  // its body is never read
    try {
      std::smatch m;
      std::set<std::string> allowed;
      const Route* rt = find_route(req, m, allowed);
      if (!rt) {
        if (!allowed.empty()) throw method_not_allowed(allowed, req, res);
        throw ApiError(404, "not_found", "no route " + req.method + " " + req.path);
      }
      authorize(rt->auth, req, res);
      const std::string encoding = lower(req.get_header_value("Content-Encoding"));
      if (!encoding.empty() && encoding != "identity") {
        throw ApiError(415, "unsupported_encoding",
                       "request bodies are not decompressed (Content-Encoding: " + encoding +
                           "); send the body uncompressed");
      }
      if (lower(req.get_header_value("Content-Type")).rfind("multipart/", 0) == 0) {
        throw ApiError(415, "unsupported_media_type",
                       "send the body itself, not a multipart form (for a job: "
                       "--data-binary @job.json -H 'Content-Type: application/json')");
      }
      if (req.has_header("Content-Length")) {
        const std::string len = req.get_header_value("Content-Length");
        const bool digits = !len.empty() && len.size() < 20 &&
                            len.find_first_not_of("0123456789") == std::string::npos;
        if (!digits) throw ApiError(400, "bad_request", "Content-Length is not a number");
        if (std::stoull(len) > rt->body_limit) throw too_large(*rt, std::stoull(len));
      }
    } catch (const ApiError& e) {
      GuardedServer::close_after_reply();
      send_error(res, e);
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  ApiError too_large(const Route& rt, std::uint64_t bytes) const {
    if (rt.handle == &Impl::submit_job) {
      return ApiError(413, "too_large",
                      "the job is " + std::to_string(bytes) + " bytes; the limit is " +
                          std::to_string(opt.max_body_bytes) +
                          " (--max-body-bytes; set Content-Type: application/json)");
    }
    return ApiError(413, "too_large",
                    "the body is " + std::to_string(bytes) + " bytes; this route takes at most " +
                        std::to_string(rt.body_limit) +
                        (rt.handle == &Impl::put_blob ? " (--max-blob-bytes)" : ""));
  }

  /// A request with a body (screened already): the body read under its
  /// route's limit, counted as it arrives (chunked bodies too), then
  /// dispatched.
  void with_body(Request req, Response res, const httplib::ContentReader& reader) {
    std::smatch m;
    std::set<std::string> allowed;
    const Route* rt = find_route(req, m, allowed);
    const std::size_t limit = rt ? rt->body_limit : kSmallBodyBytes;
    std::string body;
    bool over = false;
    const bool ok = reader([&](const char* data, std::size_t n) {
      if (body.size() + n > limit) {
        over = true;
        return false;
      }
      body.append(data, n);
      return true;
    });
    if (over || !ok) {
      GuardedServer::close_after_reply();
      if (over && rt) {
        send_error(res, too_large(*rt, body.size() + 1));
      } else {
        send_error(res, ApiError(400, "bad_request", "the body could not be read"));
      }
      return;
    }
    dispatch(req, res, body);
  }

  /// Throws 401 unless the request carries the route's bearer token (a
  /// side with no token configured is open); the caller's role and owner.
  Caller authorize(Auth auth, Request req, Response res) const {
    Caller who;
    if (auth == Auth::kNone) return who;
    const std::optional<std::string> given = bearer_token(req.get_header_value("Authorization"));
    if (auth == Auth::kWorker) {
      if (opt.worker_token.empty() || (given && same_token(*given, opt.worker_token))) return who;
    } else {
      if (opt.client_token.empty()) {
        who.is_operator = true;  // client auth off: loopback only, every caller trusted
        return who;
      }
      if (given && !opt.operator_token.empty() && same_token(*given, opt.operator_token)) {
        who.is_operator = true;
        who.owner = "operator";
        return who;
      }
      bool match = given && same_token(*given, opt.client_token);
      for (const std::string& t : opt.more_client_tokens)
        match = match || (given && same_token(*given, t));
      if (match) {
        who.owner = owner_of(*given);
        return who;
      }
    }
    res.set_header("WWW-Authenticate", "Bearer");
    throw ApiError(401, "unauthorized",
                   std::string("missing or wrong bearer token (") +
                       (auth == Auth::kClient ? "RELIEF_CLIENT_TOKEN" : "RELIEF_WORKER_TOKEN") +
                       ")");
  }

  static ApiError method_not_allowed(const std::set<std::string>& allowed, Request req,
                                     Response res) {
    std::string allow;
    for (const std::string& a : allowed) allow += (allow.empty() ? "" : ", ") + a;
    res.set_header("Allow", allow);
    return ApiError(405, "method_not_allowed",
                    req.method + " is not allowed on " + req.path + " (allowed: " + allow + ")");
  }

  /// One catch-all handler per method (dispatch routes itself; methods
  /// with a body read it through with_body), the screen before any body,
  /// the error handlers, the request log and the payload limit.
  void install() {
    auto handler = [this](Request req, Response res) { dispatch(req, res, req.body); };
    auto reader = [this](Request req, Response res, const httplib::ContentReader& r) {
      with_body(req, res, r);
    };
    http.Get(".*", handler);
    http.Options(".*", handler);
    http.Post(".*", reader);
    http.Put(".*", reader);
    http.Patch(".*", reader);
    http.Delete(".*", reader);
    http.set_pre_routing_handler([this](Request req, Response res) { return screen(req, res); });
    // A client that asks first (Expect: 100-continue, as curl does for
    // large bodies) is screened before it sends its body.
    http.set_expect_100_continue_handler([this](Request req, Response res) {
      return screen(req, res) == httplib::Server::HandlerResponse::Handled ? res.status : 100;
    });
    http.set_exception_handler(send_exception);
    http.set_error_handler(httplib::Server::HandlerWithResponse(fill_empty_error));
    http.set_logger([](Request req, const httplib::Response& res) {
      spdlog::debug("{} {} -> {}", req.method, req.path, res.status);
    });
    // The largest body any route takes; each route's own limit is applied
    // by screen() and with_body().
    http.set_payload_max_length(std::max({opt.max_body_bytes, result_limit, blob_limit()}));
  }
};

Server::Server(Coordinator& c, ServerOptions opt)
    : c_(c), opt_(std::move(opt)), impl_(std::make_unique<Impl>(c_, opt_)) {
  impl_->add_routes(static_cast<std::size_t>(c_.options().limits.max_tile));
  impl_->install();
}

Server::~Server() { stop(); }

void Server::start() {
  httplib::Server& h = impl_->http;
  if (opt_.port == 0) {
    port_ = h.bind_to_any_port(opt_.host);
    if (port_ <= 0) throw std::runtime_error("cannot bind " + opt_.host + " (any port)");
  } else {
    if (!h.bind_to_port(opt_.host, opt_.port))
      throw std::runtime_error("cannot bind " + opt_.host + ":" + std::to_string(opt_.port));
    port_ = opt_.port;
  }
  impl_->listener = std::thread([this] {
    impl_->http.listen_after_bind();
    impl_->listen_returned = true;
  });
  // stop() before the listener runs would be lost (httplib ignores it), so
  // start() returns once it runs.
  while (!h.is_running() && !impl_->listen_returned)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (!h.is_running()) {
    impl_->listener.join();
    throw std::runtime_error("the HTTP server on " + opt_.host + ":" + std::to_string(port_) +
                             " stopped at once");
  }
  const auto every = std::chrono::milliseconds(
      std::clamp(c_.options().lease_timeout_ms / kSweepsPerLeaseTimeout, kMinSweepMs, kMaxSweepMs));
  // Finished jobs are purged a few times per retention period, at most
  // every kSweepsPerPurge sweeps.
  const double retain_ms = c_.options().retain_days * kMsPerDay;
  const int purge_every = static_cast<int>(
      std::clamp(retain_ms / kPurgesPerRetention / static_cast<double>(every.count()), 1.0,
                 static_cast<double>(kSweepsPerPurge)));
  impl_->sweeper = std::thread([this, every, purge_every] {
    std::unique_lock lock(impl_->mu);
    int sweeps = 0;
    while (!impl_->cv.wait_for(lock, every, [this] { return impl_->stopping; })) {
      lock.unlock();
      try {
        c_.expire_leases();
        if (++sweeps % purge_every == 0) c_.purge_finished_jobs();
      } catch (const std::exception& e) {
        spdlog::error("lease sweep: {}", e.what());
      }
      lock.lock();
    }
  });
  spdlog::info("listening on {}:{}", opt_.host, port_);
}

void Server::stop() {
  {
    std::lock_guard lock(impl_->mu);
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  if (impl_->sweeper.joinable()) impl_->sweeper.join();
  impl_->http.stop();
  if (impl_->listener.joinable()) impl_->listener.join();
  impl_->http.stop_front();
}

}  // namespace relief::coordinator
