// The relief-worker daemon as a library: an explicit state machine
// (starting -> idle <-> rendering -> draining -> stopped, after Flamenco's
// worker) that registers with the coordinator, pulls leases, fetches each
// job's spec once by content hash, keeps one compiled render::Renderer per
// job (LRU), renders the leased tile with exactly the code of
// `relief render --crop`, heartbeats from a second thread, and uploads the
// pixels with their checksum. All coordinator traffic goes through a
// Transport, so tests can drive the state machine without a network.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "http/client.h"

namespace relief::worker_daemon {

enum class State { kStarting, kIdle, kRendering, kDraining, kStopped };
const char* to_string(State s);

/// One call to the coordinator's worker API: method, path (e.g.
/// "/v1/leases"), a binary protobuf body.
class Transport {
 public:
  virtual ~Transport() = default;
  virtual http::Response call(const std::string& method, const std::string& path,
                              const std::string& body, long timeout_ms) = 0;
};

/// libcurl against a coordinator URL with a worker token.
std::unique_ptr<Transport> make_curl_transport(const std::string& base_url,
                                               const std::string& token,
                                               long connect_timeout_ms = 3000);

struct Options {
  std::string name;            ///< empty: host:pid
  int threads = 0;             ///< 0: all cores
  long long cache_bytes = -2;  ///< -2: the scene's render.cache_bytes; -1: unlimited
  int max_jobs = 2;            ///< compiled renderers kept (LRU)
  /// Testing hook (env RELIEF_WORKER_CORRUPT_TILES): flip one byte of the
  /// pixels, after the checksum is computed, in the first N results.
  int corrupt_tiles = 0;
  // Backoff when the coordinator is away: initial, cap (ms); +-25% jitter.
  int backoff_initial_ms = 250;
  int backoff_max_ms = 10000;
  // Backoff when there is no work (204): initial, cap (ms).
  int idle_poll_initial_ms = 100;
  int idle_poll_max_ms = 1000;
  /// The wall-clock limit of one lease's work, the job's set-up (the
  /// Renderer's construction, on a job's first tile) and the tile's render
  /// together (--tile-time-limit). Past it the render is cancelled and the
  /// tile reported failed with a reason that names the limit. 0: none.
  double tile_time_limit_s = 300;
  long request_timeout_ms = 30000;
  long upload_timeout_ms = 120000;
  /// Jobs' blobs (textures), kept across jobs (blob_cache.h): the folder
  /// (empty: $TMPDIR/relief-worker-blobs-UID), the budget of the folder and
  /// the largest blob taken.
  std::string blob_dir;
  std::uint64_t blob_cache_bytes = std::uint64_t{4} << 30;
  std::uint64_t max_blob_bytes = std::uint64_t{1} << 30;
};

/// Exit codes of run().
enum ExitCode {
  kExitOk = 0,
  kExitProtocol = 3,      ///< the coordinator speaks another protocol version
  kExitUnauthorized = 4,  ///< the worker token was refused
  kExitFatal = 5,         ///< anything else that makes retrying pointless
};

class Worker {
 public:
  Worker(Options opt, std::unique_ptr<Transport> transport);
  ~Worker();
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  /// Runs until stopped; returns an ExitCode.
  int run();

  /// Async-signal-safe. The first call drains (finish the current tile,
  /// deregister, exit 0); the second hurries (cancel the render, release
  /// the lease, deregister, exit 0).
  void request_stop() noexcept;
  void request_hurry() noexcept;

  State state() const { return state_.load(); }
  bool registered() const { return registered_.load(); }
  std::string worker_id() const;

  /// Counters, for tests and logs.
  struct Counters {
    std::atomic<int> tiles_rendered{0}, results_accepted{0}, results_rejected{0},
        tiles_cancelled{0}, tiles_failed{0}, tiles_released{0}, spec_fetches{0}, renderers_built{0},
        registrations{0};
  };
  const Counters& counters() const { return counters_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<State> state_{State::kStarting};
  std::atomic<bool> registered_{false};
  std::atomic<int> stop_level_{0};
  Counters counters_;
  friend struct Impl;
};

/// Serves GET /healthz (200 while the worker is not stopped) and
/// GET /readyz (200 when registered and not draining) on HOST:PORT, for
/// Kubernetes probes. Runs on its own thread until the object is destroyed.
class HealthServer {
 public:
  HealthServer(const Worker& w, const std::string& host_port);
  ~HealthServer();
  bool listening() const;
  int port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relief::worker_daemon
