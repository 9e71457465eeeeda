// The coordinator's HTTP layer (docs/http-api.md): routes, bearer-token
// auth, the JSON error body, /metrics and /healthz, over a Coordinator. One
// catch-all handler per method does the routing itself, so an unknown path
// is a 404 and a known path with the wrong method a 405, both as JSON.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "coordinator/coordinator.h"
#include "coordinator/http_front.h"

namespace relief::coordinator {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 0;  ///< 0: an ephemeral port (see Server::port())
  /// Empty: that side's auth is off (main() allows it on loopback only).
  std::string client_token, worker_token;
  /// More client tokens: each is a client of its own for the fair share
  /// (docs/http-api.md, "Scheduling").
  std::vector<std::string> more_client_tokens;
  /// Opens the client routes too, and may set any priority; empty: none.
  std::string operator_token;
  /// The highest priority a client token may set (an operator's may be up
  /// to 1000000); with client auth off every caller is an operator.
  int max_client_priority = 10;
  std::size_t max_body_bytes = 8u << 20;  ///< POST /v1/jobs; larger: 413
  int threads = 16;                       ///< HTTP threads of the client and of the worker routes
  /// Images assembled at once; more GET image requests get 503.
  int max_image_assemblies = 2;
  /// Encoded images kept for GET image while their job does not change.
  std::size_t image_cache_bytes = std::size_t{256} << 20;
  /// The front's timeouts and caps; its thread counts come from `threads`.
  FrontLimits front;
};

/// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback(const std::string& host);

class Server {
 public:
  Server(Coordinator& c, ServerOptions opt);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Binds and starts serving on a thread, with the lease sweeper; throws
  /// std::runtime_error when the address cannot be bound.
  void start();
  int port() const { return port_; }
  /// Stops accepting, finishes requests in flight, joins the threads.
  void stop();

 private:
  struct Impl;
  Coordinator& c_;
  ServerOptions opt_;
  int port_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relief::coordinator
