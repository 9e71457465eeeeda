// relief-coordinator: parses flags and runs the coordinator library
// (coordinator.h, server.h, process.h) until SIGTERM or SIGINT.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "coordinator/blob_store.h"
#include "coordinator/coordinator.h"
#include "coordinator/process.h"
#include "coordinator/server.h"

namespace {

using namespace relief::coordinator;

// The accepted ranges of the numeric flags.
constexpr int kMinLeaseTimeoutMs = 100, kMaxLeaseTimeoutMs = 24 * 3600 * 1000;
constexpr int kMinHeartbeatIntervalMs = 10, kMaxHeartbeatIntervalMs = 3600 * 1000;
constexpr std::size_t kMinBodyBytes = 1024, kMaxBodyBytes = std::size_t{1} << 32;
constexpr int kMinHttpThreads = 2, kMaxHttpThreads = 1024;
constexpr int kMaxHttpTimeoutMs = 24 * 3600 * 1000;
constexpr int kMaxQueued = 100000;
/// httplib answers 500 on a socket past FD_SETSIZE (1024, select()): the
/// open connections stay below it, with room for the store's files.
constexpr int kMaxConnections = 900;
constexpr double kMaxRetainDays = 36500;
constexpr int kMaxPriority = 1000000;

/// Exit statuses: a flag mistake, and a failure while serving.
constexpr int kExitUsage = 2, kExitFailure = 1;

struct Flags {
  std::string listen = "127.0.0.1:8740", data, level = "info";
  std::vector<std::string> client_tokens;
  std::string worker_token, operator_token;
  bool insecure = false;
  Options opt;
  BlobLimits blob;
  ServerOptions sopt;
};

void add_flags(CLI::App& app, Flags& f) {
  app.add_option("--listen", f.listen, "HOST:PORT to listen on")->capture_default_str();
  app.add_option("--data", f.data, "data directory (holds relief.db)")->required();
  app.add_option("--client-token", f.client_tokens,
                 "bearer token for client routes (default: $RELIEF_CLIENT_TOKEN); repeat it for "
                 "several clients, each with its own fair share");
  app.add_option("--operator-token", f.operator_token,
                 "bearer token of an operator: client routes, any priority (default: "
                 "$RELIEF_OPERATOR_TOKEN)");
  app.add_option("--worker-token", f.worker_token,
                 "bearer token for worker routes (default: $RELIEF_WORKER_TOKEN)");
  app.add_option("--lease-timeout-ms", f.opt.lease_timeout_ms,
                 "lease deadline after each heartbeat")
      ->capture_default_str()
      ->check(CLI::Range(kMinLeaseTimeoutMs, kMaxLeaseTimeoutMs));
  app.add_option("--heartbeat-interval-ms", f.opt.heartbeat_interval_ms,
                 "heartbeat interval told to workers")
      ->capture_default_str()
      ->check(CLI::Range(kMinHeartbeatIntervalMs, kMaxHeartbeatIntervalMs));
  app.add_option("--max-body-bytes", f.sopt.max_body_bytes, "largest job submission")
      ->capture_default_str()
      ->check(CLI::Range(kMinBodyBytes, kMaxBodyBytes));
  app.add_option("--http-threads", f.sopt.threads,
                 "HTTP threads of the client routes, and as many of the worker routes")
      ->capture_default_str()
      ->check(CLI::Range(kMinHttpThreads, kMaxHttpThreads));
  FrontLimits& fl = f.sopt.front;
  app.add_option("--http-head-timeout-ms", fl.head_timeout_ms,
                 "a request's line and headers must arrive within this")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxHttpTimeoutMs));
  app.add_option("--http-idle-timeout-ms", fl.idle_timeout_ms,
                 "an idle kept-alive connection is closed after this")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxHttpTimeoutMs));
  app.add_option("--http-io-timeout-ms", fl.io_timeout_ms,
                 "one read or write of a body or reply waits this long for progress")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxHttpTimeoutMs));
  app.add_option("--http-request-timeout-ms", fl.request_timeout_ms,
                 "a request's body and reply, in all")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxHttpTimeoutMs));
  app.add_option("--http-max-connections", fl.max_connections,
                 "open connections; more are answered 503 at once")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxConnections));
  app.add_option("--http-max-queued", fl.max_queued,
                 "requests of one lane (health, worker, client) waiting for a thread; more: 503")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxQueued));
  app.add_option("--max-image-assemblies", f.sopt.max_image_assemblies,
                 "GET image requests assembled at once; more: 503")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxHttpThreads));
  app.add_option("--max-client-priority", f.sopt.max_client_priority,
                 "the highest job priority a client token may set")
      ->capture_default_str()
      ->check(CLI::Range(-kMaxPriority, kMaxPriority));
  app.add_option("--max-job-samples", f.opt.max_job_samples,
                 "a job's width x height x spp at most (0: no limit)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-lease-ms", f.opt.max_lease_ms,
                 "a lease's lifetime from its grant, heartbeats included (0: no limit)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-leases-per-worker", f.opt.max_leases_per_worker,
                 "live leases one worker may hold (0: no limit)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-tiles-per-job", f.opt.max_tiles_per_job,
                 "a job's tiles at most, over all its frames")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000000));
  app.add_option("--retain-days", f.opt.retain_days,
                 "finished jobs are deleted with their pixels this long after they end (0: kept)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, kMaxRetainDays));
  app.add_option("--poison-workers", f.opt.poison_workers,
                 "a job fails once its tiles failed for the same reason on this many workers (0: "
                 "off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-db-bytes", f.opt.max_db_bytes,
                 "the store's size cap; past it writes fail as on a full disk (0: none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-blob-bytes", f.blob.max_blob_bytes,
                 "one blob (PUT /v1/blobs/...) at most this many bytes")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-blob-store-bytes", f.blob.max_total_bytes,
                 "all blobs together at most this many bytes; beyond, uploads get 507")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--log-level", f.level, "log level")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_flag("--insecure", f.insecure, "allow running without tokens off loopback");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"relief-coordinator: the relief render farm's job server"};
  Flags f;
  add_flags(app, f);
  CLI11_PARSE(app, argc, argv);

  spdlog::set_level(spdlog::level::from_str(f.level));
  try {
    f.sopt.client_token =
        token_or_env(f.client_tokens.empty() ? "" : f.client_tokens.front(), "RELIEF_CLIENT_TOKEN");
    if (f.client_tokens.size() > 1)
      f.sopt.more_client_tokens.assign(f.client_tokens.begin() + 1, f.client_tokens.end());
    f.sopt.worker_token = token_or_env(f.worker_token, "RELIEF_WORKER_TOKEN");
    f.sopt.operator_token = token_or_env(f.operator_token, "RELIEF_OPERATOR_TOKEN");
    parse_listen(f.listen, f.sopt);
    check_auth(f.sopt, f.insecure);
  } catch (const UsageError& e) {
    std::cerr << "relief-coordinator: " << e.what() << "\n";
    return kExitUsage;
  }
  f.opt.data_dir = f.data;
  try {
    f.opt.blobs = std::make_shared<BlobStore>(f.data, f.blob, f.opt.clock);
    serve_until_signal(f.opt, f.sopt);
  } catch (const std::exception& e) {
    std::cerr << "relief-coordinator: " << e.what() << "\n";
    return kExitFailure;
  }
  return 0;
}
