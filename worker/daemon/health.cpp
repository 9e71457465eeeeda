// The worker's optional /healthz and /readyz endpoints (--health-listen), so
// that Kubernetes probes test the real process.
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "worker/daemon/worker.h"

namespace relief::worker_daemon {

struct HealthServer::Impl {
  httplib::Server svr;
  std::thread th;
  int port = -1;
  std::atomic<bool> exited{false};
};

HealthServer::HealthServer(const Worker& w, const std::string& host_port)
    : impl_(std::make_unique<Impl>()) {
  auto colon = host_port.rfind(':');
  std::string host = colon == std::string::npos ? "0.0.0.0" : host_port.substr(0, colon);
  int port = std::atoi(host_port.substr(colon == std::string::npos ? 0 : colon + 1).c_str());
  if (host.empty()) host = "0.0.0.0";
  auto body = [&w](bool ok) {
    return std::string("{\"status\":\"") + (ok ? "ok" : "unavailable") + "\",\"state\":\"" +
           to_string(w.state()) + "\",\"registered\":" + (w.registered() ? "true" : "false") + "}";
  };
  impl_->svr.Get("/healthz", [&w, body](const httplib::Request&, httplib::Response& res) {
    bool ok = w.state() != State::kStopped;
    res.status = ok ? 200 : 503;
    res.set_content(body(ok), "application/json");
  });
  impl_->svr.Get("/readyz", [&w, body](const httplib::Request&, httplib::Response& res) {
    bool ok = w.registered() && (w.state() == State::kIdle || w.state() == State::kRendering);
    res.status = ok ? 200 : 503;
    res.set_content(body(ok), "application/json");
  });
  if (port == 0)
    impl_->port = impl_->svr.bind_to_any_port(host);
  else
    impl_->port = impl_->svr.bind_to_port(host, port) ? port : -1;
  if (impl_->port <= 0) {
    spdlog::error("health endpoint: cannot listen on {}", host_port);
    impl_->port = -1;
    return;
  }
  impl_->th = std::thread([this] {
    impl_->svr.listen_after_bind();
    impl_->exited = true;
  });
  spdlog::info("health endpoint on http://{}:{}/healthz", host, impl_->port);
}

HealthServer::~HealthServer() {
  if (impl_->th.joinable()) {
    // stop() before the accept loop runs is lost (httplib 0.11): wait for it.
    for (int i = 0; i < 2000 && !impl_->svr.is_running() && !impl_->exited; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    impl_->svr.stop();
    impl_->th.join();
  }
}

bool HealthServer::listening() const { return impl_->port > 0; }
int HealthServer::port() const { return impl_->port; }

}  // namespace relief::worker_daemon
