// The coordinator's HTTP front: cpp-httplib's request parsing and routing
// behind connection handling of our own, so that slow or idle clients cannot
// hold the threads that serve everyone else. httplib 0.11 gives each
// connection a thread from accept() on, with a per-read timeout only: one
// header line a second holds a thread forever, and 17 such sockets stopped
// every route. Here one reader thread polls every connection until its
// request head (line and headers) is complete, under a deadline, and only
// then hands the connection to a thread of its lane (health, worker, client),
// each lane with its own threads and a bounded queue, so neither slow sockets
// nor a flood of client requests can take the threads of /healthz or of the
// workers. Idle kept-alive connections go back to the reader and hold no
// thread. Bodies and replies run under a per-read/write timeout and a
// per-request deadline. Numbers: docs/operations.md, "Limits and hardening".
#pragma once

#include <httplib.h>

#include <cstddef>
#include <cstdint>
#include <memory>

namespace relief::coordinator {

/// The front's limits; each has a relief-coordinator flag.
struct FrontLimits {
  int head_timeout_ms = 10000;         ///< a request's line and headers must arrive within it
  int idle_timeout_ms = 5000;          ///< a kept-alive connection's wait for its next request
  int io_timeout_ms = 10000;           ///< one read or write waits this long for progress
  int request_timeout_ms = 300000;     ///< a request's body and its reply, in all
  std::size_t max_connections = 512;   ///< open connections; beyond: 503 at once
  std::size_t max_head_bytes = 32768;  ///< request line and headers; beyond: 431
  int client_threads = 16;             ///< threads of the client routes
  int worker_threads = 16;             ///< threads of the worker routes
  int health_threads = 2;              ///< threads of /healthz and /metrics
  std::size_t max_queued = 64;         ///< requests of one lane waiting for a thread; beyond: 503
};

/// What the front has refused since it started (/metrics reports them).
struct FrontCounters {
  std::uint64_t head_timeouts = 0;      ///< closed with 408: the head came too slowly
  std::uint64_t refused_busy = 0;       ///< 503: too many connections, or a lane's queue full
  std::uint64_t refused_head_size = 0;  ///< 431: the head was too large
  int open_connections = 0;
};

/// An httplib::Server whose connections are served by the front above.
/// Use it as httplib::Server (routes, handlers, bind, listen_after_bind,
/// stop); call stop_front() after stop() once listen_after_bind returned.
class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(const FrontLimits& limits);
  ~GuardedServer() override;
  GuardedServer(const GuardedServer&) = delete;
  GuardedServer& operator=(const GuardedServer&) = delete;

  /// Closes every connection and joins the front's threads; requests being
  /// handled finish first.
  void stop_front();

  FrontCounters counters() const;

  /// Called from a handler: the connection of the request being handled on
  /// this thread closes after its reply (for a refusal that left the body
  /// unread, which must not be parsed as the next request).
  static void close_after_reply();

 private:
  bool process_and_close_socket(socket_t sock) override;

  struct Front;
  std::unique_ptr<Front> front_;
};

}  // namespace relief::coordinator
