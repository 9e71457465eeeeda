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

enum class Auth { none, client, worker };

struct Route {
  std::string method;
  std::regex pattern;
  Auth auth;
  std::function<void(const httplib::Request&, httplib::Response&, const std::smatch&)> handle;
};

}  // namespace

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host == "[::1]" || host.rfind("127.", 0) == 0;
}

struct Server::Impl {
  httplib::Server http;
  std::vector<Route> routes;
  std::thread listener, sweeper;
  std::mutex mu;
  std::condition_variable cv;
  bool stopping = false;
  std::atomic<bool> listen_returned{false};
  std::mt19937_64 rng{std::random_device{}()};
};

Server::Server(Coordinator& c, ServerOptions opt)
    : c_(c), opt_(std::move(opt)), impl_(std::make_unique<Impl>()) {
  std::vector<Route>& r = impl_->routes;
  const std::string id = "([A-Za-z0-9_-]{1,64})";
  auto add = [&](const char* method, const std::string& pattern, Auth auth, auto fn) {
    r.push_back({method, std::regex(pattern), auth, fn});
  };
  using Req = const httplib::Request&;
  using Res = httplib::Response&;
  using M = const std::smatch&;

  add("GET", "/healthz", Auth::none,
      [](Req, Res res, M) { res.set_content(R"({"status":"ok"})", kJson); });
  add("GET", "/metrics", Auth::none, [this](Req, Res res, M) {
    res.set_content(metrics_text(c_.metrics()), "text/plain; version=0.0.4");
  });

  // ----- client routes
  add("POST", "/v1/jobs", Auth::client, [this](Req req, Res res, M) {
    if (req.body.size() > opt_.max_body_bytes) {
      throw ApiError(413, "too_large",
                     "the job is " + std::to_string(req.body.size()) + " bytes; the limit is " +
                         std::to_string(opt_.max_body_bytes));
    }
    wire::JobStatus s = c_.submit(req.body);
    res.status = 201;
    res.set_header("Location", "/v1/jobs/" + s.id());
    res.set_content(dump(status_json(s)), kJson);
  });
  add("GET", "/v1/jobs", Auth::client, [this](Req, Res res, M) {
    json jobs = json::array();
    for (const wire::JobStatus& s : c_.list_jobs()) jobs.push_back(status_json(s));
    res.set_content(dump(json{{"jobs", jobs}}), kJson);
  });
  add("GET", "/v1/jobs/" + id, Auth::client, [this](Req req, Res res, M m) {
    json j = status_json(c_.job(m[1]));
    if (req.has_param("tiles") && req.get_param_value("tiles") != "0") {
      json tiles = json::array();
      for (const TileInfo& t : c_.tiles(m[1])) {
        tiles.push_back({{"index", t.index},
                         {"state", std::string(to_string(t.state))},
                         {"attempts", t.attempts},
                         {"leases_granted", t.attempts},
                         {"failures", t.failures},
                         {"results_received", t.results_received},
                         {"results_accepted", t.results_accepted}});
      }
      j["tiles"] = tiles;
    }
    res.set_content(dump(j), kJson);
  });
  add("DELETE", "/v1/jobs/" + id, Auth::client,
      [this](Req, Res res, M m) { res.set_content(dump(status_json(c_.cancel(m[1]))), kJson); });
  add("GET", "/v1/jobs/" + id + "/image\\.(exr|png)", Auth::client, [this](Req, Res res, M m) {
    Assembled a = c_.assemble(m[1]);
    const std::string ext = m[2];
    std::string tmp;
    {
      std::lock_guard lock(impl_->mu);
      tmp = c_.options().data_dir + "/tmp-" + std::to_string(impl_->rng()) + "." + ext;
    }
    struct Remove {
      std::string p;
      ~Remove() {
        std::error_code ec;
        std::filesystem::remove(p, ec);
      }
    } remove{tmp};
    if (ext == "exr") {
      render::write_exr(a.image, tmp);
    } else {
      render::write_png(a.image, tmp);
    }
    std::ifstream in(tmp, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    if (!in) throw std::runtime_error("cannot read back " + tmp);
    res.set_header("X-Relief-Complete", a.complete ? "true" : "false");
    res.set_content(ss.str(), ext == "exr" ? "image/x-exr" : "image/png");
  });

  // ----- worker routes
  add("POST", "/v1/workers/register", Auth::worker, [this](Req req, Res res, M) {
    send_proto(res, c_.register_worker(parse_body<wire::WorkerRegistration>(req)));
  });
  add("POST", "/v1/workers/" + id + "/deregister", Auth::worker, [this](Req, Res res, M m) {
    c_.deregister_worker(m[1]);
    res.set_content("", kProtobuf);
  });
  add("GET", "/v1/workers/specs/([0-9a-f]{64})", Auth::worker,
      [this](Req, Res res, M m) { send_proto(res, c_.spec(m[1])); });
  add("POST", "/v1/leases", Auth::worker, [this](Req req, Res res, M) {
    auto l = c_.lease(parse_body<wire::LeaseRequest>(req));
    if (!l) {
      res.status = 204;
      return;
    }
    send_proto(res, *l);
  });
  add("POST", "/v1/leases/" + id + "/heartbeat", Auth::worker, [this](Req req, Res res, M m) {
    send_proto(res, c_.heartbeat(m[1], parse_body<wire::Heartbeat>(req)));
  });
  add("POST", "/v1/leases/" + id + "/result", Auth::worker, [this](Req req, Res res, M m) {
    send_proto(res, c_.result(m[1], parse_body<wire::TileResult>(req)));
  });
  add("POST", "/v1/leases/" + id + "/fail", Auth::worker, [this](Req req, Res res, M m) {
    c_.fail(m[1], parse_body<wire::TileFailure>(req));
    res.set_content("", kProtobuf);
  });
  add("POST", "/v1/leases/" + id + "/release", Auth::worker, [this](Req req, Res res, M m) {
    c_.release(m[1], parse_body<wire::LeaseRelease>(req));
    res.set_content("", kProtobuf);
  });

  auto dispatch = [this](const httplib::Request& req, httplib::Response& res) {
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    try {
      std::set<std::string> allowed;
      for (const Route& rt : impl_->routes) {
        std::smatch m;
        if (!std::regex_match(req.path, m, rt.pattern)) continue;
        if (rt.method != method) {
          allowed.insert(rt.method);
          continue;
        }
        const std::string& token = rt.auth == Auth::client   ? opt_.client_token
                                   : rt.auth == Auth::worker ? opt_.worker_token
                                                             : std::string();
        if (!token.empty()) {
          const std::string h = req.get_header_value("Authorization");
          const std::string prefix = "Bearer ";
          if (h.rfind(prefix, 0) != 0 || !same_token(h.substr(prefix.size()), token)) {
            res.set_header("WWW-Authenticate", "Bearer");
            throw ApiError(
                401, "unauthorized",
                std::string("missing or wrong bearer token (") +
                    (rt.auth == Auth::client ? "RELIEF_CLIENT_TOKEN" : "RELIEF_WORKER_TOKEN") +
                    ")");
          }
        }
        rt.handle(req, res, m);
        return;
      }
      if (!allowed.empty()) {
        std::string allow;
        for (const std::string& a : allowed) allow += (allow.empty() ? "" : ", ") + a;
        res.set_header("Allow", allow);
        throw ApiError(405, "method_not_allowed",
                       req.method + " is not allowed on " + req.path + " (allowed: " + allow + ")");
      }
      throw ApiError(404, "not_found", "no route " + req.method + " " + req.path);
    } catch (const ApiError& e) {
      if (e.status >= 500) spdlog::error("{} {}: {}", req.method, req.path, e.what());
      send_error(res, e);
    } catch (const std::exception& e) {
      spdlog::error("{} {}: {}", req.method, req.path, e.what());
      send_error(res, ApiError(500, "internal", e.what()));
    }
  };
  httplib::Server& h = impl_->http;
  h.Get(".*", dispatch);
  h.Post(".*", dispatch);
  h.Put(".*", dispatch);
  h.Patch(".*", dispatch);
  h.Delete(".*", dispatch);
  h.Options(".*", dispatch);
  h.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
        std::string what = "unknown error";
        try {
          std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        send_error(res, ApiError(500, "internal", what));
      });
  // httplib's own refusals (body over the limit, malformed requests) reach
  // here with no body; ours already carry their JSON.
  h.set_error_handler(
      httplib::Server::HandlerWithResponse([this](const httplib::Request&, httplib::Response& res) {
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
      }));
  h.set_logger([](const httplib::Request& req, const httplib::Response& res) {
    spdlog::debug("{} {} -> {}", req.method, req.path, res.status);
  });
  const int threads = std::max(2, opt_.threads);
  h.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  // Tile results can be far larger than a job (a 1024x1024 tile is 36 MiB);
  // POST /v1/jobs applies max_body_bytes itself.
  const std::size_t max_tile = static_cast<std::size_t>(c_.options().limits.max_tile);
  h.set_payload_max_length(std::max(opt_.max_body_bytes, max_tile * max_tile * 36 + (1u << 20)));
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
  const auto every =
      std::chrono::milliseconds(std::clamp(c_.options().lease_timeout_ms / 4, 50, 1000));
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
