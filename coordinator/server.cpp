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
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

namespace relief::coordinator {

using nlohmann::json;

namespace {

constexpr const char* kProtobuf = "application/x-protobuf";
constexpr const char* kJson = "application/json";
constexpr const char* kPrometheusText = "text/plain; version=0.0.4";
constexpr const char* kBearerPrefix = "Bearer ";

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
              {"workers", s.workers()}};
}

/// Constant-time comparison: a token check must not leak how much matched.
bool same_token(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= a[i] ^ b[i % std::max<std::size_t>(1, b.size())];
  return diff == 0;
}

template <class Msg>
Msg parse_body(const httplib::Request& req) {
  Msg m;
  if (!m.ParseFromString(req.body)) {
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

}  // namespace

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host == "[::1]" || host.rfind("127.", 0) == 0;
}

struct Server::Impl {
  using Request = const httplib::Request&;
  using Response = httplib::Response&;
  using Match = const std::smatch&;
  using Handler = void (Impl::*)(Request, Response, Match);

  struct Route {
    std::string method;
    std::regex pattern;
    Auth auth;
    Handler handle;
  };

  Impl(Coordinator& coord, const ServerOptions& o) : c(coord), opt(o) {}

  Coordinator& c;
  const ServerOptions& opt;
  httplib::Server http;
  std::vector<Route> routes;
  std::thread listener, sweeper;
  std::mutex mu;
  std::condition_variable cv;
  bool stopping = false;
  std::atomic<bool> listen_returned{false};
  std::mt19937_64 rng{std::random_device{}()};

  /// The route table (docs/http-api.md), matched in this order.
  void add_routes() {
    const std::string id = kIdPattern;
    const struct {
      const char* method;
      std::string pattern;
      Auth auth;
      Handler handle;
    } table[] = {
        {"GET", "/healthz", Auth::kNone, &Impl::healthz},
        {"GET", "/metrics", Auth::kNone, &Impl::metrics},
        // ----- client routes
        {"POST", "/v1/jobs", Auth::kClient, &Impl::submit_job},
        {"GET", "/v1/jobs", Auth::kClient, &Impl::list_jobs},
        {"GET", "/v1/jobs/" + id, Auth::kClient, &Impl::get_job},
        {"DELETE", "/v1/jobs/" + id, Auth::kClient, &Impl::cancel_job},
        {"GET", "/v1/jobs/" + id + "/image\\.(exr|png)", Auth::kClient, &Impl::job_image},
        // ----- worker routes
        {"POST", "/v1/workers/register", Auth::kWorker, &Impl::register_worker},
        {"POST", "/v1/workers/" + id + "/deregister", Auth::kWorker, &Impl::deregister_worker},
        {"GET", std::string("/v1/workers/specs/") + kContentHashPattern, Auth::kWorker,
         &Impl::job_spec},
        {"POST", "/v1/leases", Auth::kWorker, &Impl::lease},
        {"POST", "/v1/leases/" + id + "/heartbeat", Auth::kWorker, &Impl::heartbeat},
        {"POST", "/v1/leases/" + id + "/result", Auth::kWorker, &Impl::result},
        {"POST", "/v1/leases/" + id + "/fail", Auth::kWorker, &Impl::fail},
        {"POST", "/v1/leases/" + id + "/release", Auth::kWorker, &Impl::release},
    };
    for (const auto& r : table)
      routes.push_back({r.method, std::regex(r.pattern), r.auth, r.handle});
  }

  // ----- public routes

  void healthz(Request, Response res, Match) { res.set_content(R"({"status":"ok"})", kJson); }

  void metrics(Request, Response res, Match) {
    res.set_content(metrics_text(c.metrics()), kPrometheusText);
  }

  // ----- client routes

  void submit_job(Request req, Response res, Match) {
    if (req.body.size() > opt.max_body_bytes) {
      throw ApiError(413, "too_large",
                     "the job is " + std::to_string(req.body.size()) + " bytes; the limit is " +
                         std::to_string(opt.max_body_bytes));
    }
    wire::JobStatus s = c.submit(req.body);
    res.status = 201;
    res.set_header("Location", "/v1/jobs/" + s.id());
    res.set_content(dump(status_json(s)), kJson);
  }

  void list_jobs(Request, Response res, Match) {
    json jobs = json::array();
    for (const wire::JobStatus& s : c.list_jobs()) jobs.push_back(status_json(s));
    res.set_content(dump(json{{"jobs", jobs}}), kJson);
  }

  void get_job(Request req, Response res, Match m) {
    json j = status_json(c.job(m[1]));
    if (req.has_param("tiles") && req.get_param_value("tiles") != "0") {
      json tiles = json::array();
      for (const TileInfo& t : c.tiles(m[1])) tiles.push_back(tile_json(t));
      j["tiles"] = tiles;
    }
    res.set_content(dump(j), kJson);
  }

  void cancel_job(Request, Response res, Match m) {
    res.set_content(dump(status_json(c.cancel(m[1]))), kJson);
  }

  /// The image is written to a temporary file in the data directory (the
  /// writers take a path) and sent from there.
  void job_image(Request, Response res, Match m) {
    Assembled a = c.assemble(m[1]);
    const std::string ext = m[2];
    std::string tmp;
    {
      std::lock_guard lock(mu);
      tmp = c.options().data_dir + "/tmp-" + std::to_string(rng()) + "." + ext;
    }
    RemoveOnExit remove{tmp};
    if (ext == "exr") {
      image::write_exr(a.image, tmp);
    } else {
      image::write_png(a.image, tmp);
    }
    std::ifstream in(tmp, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    if (!in) throw std::runtime_error("cannot read back " + tmp);
    res.set_header("X-Relief-Complete", a.complete ? "true" : "false");
    res.set_content(ss.str(), ext == "exr" ? "image/x-exr" : "image/png");
  }

  // ----- worker routes

  void register_worker(Request req, Response res, Match) {
    send_proto(res, c.register_worker(parse_body<wire::WorkerRegistration>(req)));
  }

  void deregister_worker(Request, Response res, Match m) {
    c.deregister_worker(m[1]);
    send_empty_proto(res);
  }

  void job_spec(Request, Response res, Match m) { send_proto(res, c.spec(m[1])); }

  void lease(Request req, Response res, Match) {
    auto l = c.lease(parse_body<wire::LeaseRequest>(req));
    if (!l) {
      res.status = 204;
      return;
    }
    send_proto(res, *l);
  }

  void heartbeat(Request req, Response res, Match m) {
    send_proto(res, c.heartbeat(m[1], parse_body<wire::Heartbeat>(req)));
  }

  void result(Request req, Response res, Match m) {
    send_proto(res, c.result(m[1], parse_body<wire::TileResult>(req)));
  }

  void fail(Request req, Response res, Match m) {
    c.fail(m[1], parse_body<wire::TileFailure>(req));
    send_empty_proto(res);
  }

  void release(Request req, Response res, Match m) {
    c.release(m[1], parse_body<wire::LeaseRelease>(req));
    send_empty_proto(res);
  }

  // ----- dispatch

  /// Every request: routed, and any error sent as the JSON error body.
  void dispatch(Request req, Response res) {
    try {
      route(req, res);
    } catch (const ApiError& e) {
      if (e.status >= 500) spdlog::error("{} {}: {}", req.method, req.path, e.what());
      send_error(res, e);
    } catch (const std::exception& e) {
      spdlog::error("{} {}: {}", req.method, req.path, e.what());
      send_error(res, ApiError(500, "internal", e.what()));
    }
  }

  /// The first route whose pattern and method match handles the request
  /// (HEAD as GET); a path that matches only other methods is a 405, one
  /// that matches nothing a 404.
  void route(Request req, Response res) {
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    std::set<std::string> allowed;
    for (const Route& rt : routes) {
      std::smatch m;
      if (!std::regex_match(req.path, m, rt.pattern)) continue;
      if (rt.method != method) {
        allowed.insert(rt.method);
        continue;
      }
      authorize(rt.auth, req, res);
      (this->*rt.handle)(req, res, m);
      return;
    }
    if (!allowed.empty()) throw method_not_allowed(allowed, req, res);
    throw ApiError(404, "not_found", "no route " + req.method + " " + req.path);
  }

  /// Throws 401 unless the request carries the route's bearer token (a
  /// side with no token configured is open).
  void authorize(Auth auth, Request req, Response res) const {
    const std::string& token = auth == Auth::kClient   ? opt.client_token
                               : auth == Auth::kWorker ? opt.worker_token
                                                       : std::string();
    if (token.empty()) return;
    const std::string h = req.get_header_value("Authorization");
    const std::string prefix = kBearerPrefix;
    if (h.rfind(prefix, 0) != 0 || !same_token(h.substr(prefix.size()), token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      throw ApiError(401, "unauthorized",
                     std::string("missing or wrong bearer token (") +
                         (auth == Auth::kClient ? "RELIEF_CLIENT_TOKEN" : "RELIEF_WORKER_TOKEN") +
                         ")");
    }
  }

  static ApiError method_not_allowed(const std::set<std::string>& allowed, Request req,
                                     Response res) {
    std::string allow;
    for (const std::string& a : allowed) allow += (allow.empty() ? "" : ", ") + a;
    res.set_header("Allow", allow);
    return ApiError(405, "method_not_allowed",
                    req.method + " is not allowed on " + req.path + " (allowed: " + allow + ")");
  }

  /// One catch-all handler per method (dispatch routes itself), the error
  /// handlers, the request log, the thread pool and the body limit.
  void install(std::size_t max_tile) {
    auto handler = [this](Request req, Response res) { dispatch(req, res); };
    http.Get(".*", handler);
    http.Post(".*", handler);
    http.Put(".*", handler);
    http.Patch(".*", handler);
    http.Delete(".*", handler);
    http.Options(".*", handler);
    http.set_exception_handler(send_exception);
    http.set_error_handler(httplib::Server::HandlerWithResponse(fill_empty_error));
    http.set_logger([](Request req, const httplib::Response& res) {
      spdlog::debug("{} {} -> {}", req.method, req.path, res.status);
    });
    const int threads = std::max(kMinHttpThreads, opt.threads);
    http.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
    // Tile results can be far larger than a job (a 1024x1024 tile is 36 MiB);
    // POST /v1/jobs applies max_body_bytes itself.
    http.set_payload_max_length(std::max(
        opt.max_body_bytes, max_tile * max_tile * kResultBytesPerPixel + kResultOverheadBytes));
  }
};

Server::Server(Coordinator& c, ServerOptions opt)
    : c_(c), opt_(std::move(opt)), impl_(std::make_unique<Impl>(c_, opt_)) {
  impl_->add_routes();
  impl_->install(static_cast<std::size_t>(c_.options().limits.max_tile));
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
  impl_->sweeper = std::thread([this, every] {
    std::unique_lock lock(impl_->mu);
    while (!impl_->cv.wait_for(lock, every, [this] { return impl_->stopping; })) {
      lock.unlock();
      try {
        c_.expire_leases();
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
}

}  // namespace relief::coordinator
