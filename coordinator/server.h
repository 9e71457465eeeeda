// The coordinator's HTTP layer (docs/http-api.md): routes, bearer-token
// auth, the JSON error body, /metrics and /healthz, over a Coordinator. One
// catch-all handler per method does the routing itself, so an unknown path
// is a 404 and a known path with the wrong method a 405, both as JSON.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "coordinator/coordinator.h"

namespace relief::coordinator {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 0;  ///< 0: an ephemeral port (see Server::port())
  /// Empty: that side's auth is off (main() allows it on loopback only).
  std::string client_token, worker_token;
  std::size_t max_body_bytes = 8u << 20;  ///< POST /v1/jobs; larger: 413
  int threads = 16;                       ///< HTTP worker threads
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
