// relief-coordinator: parses flags and runs the coordinator library
// (coordinator.h, server.h, process.h) until SIGTERM or SIGINT.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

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

/// Exit statuses: a flag mistake, and a failure while serving.
constexpr int kExitUsage = 2, kExitFailure = 1;

struct Flags {
  std::string listen = "127.0.0.1:8740", data, level = "info";
  std::string client_token, worker_token;
  bool insecure = false;
  Options opt;
  ServerOptions sopt;
};

void add_flags(CLI::App& app, Flags& f) {
  app.add_option("--listen", f.listen, "HOST:PORT to listen on")->capture_default_str();
  app.add_option("--data", f.data, "data directory (holds relief.db)")->required();
  app.add_option("--client-token", f.client_token,
                 "bearer token for client routes (default: $RELIEF_CLIENT_TOKEN)");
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
  app.add_option("--http-threads", f.sopt.threads, "HTTP worker threads (above the worker count)")
      ->capture_default_str()
      ->check(CLI::Range(kMinHttpThreads, kMaxHttpThreads));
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
    f.sopt.client_token = token_or_env(f.client_token, "RELIEF_CLIENT_TOKEN");
    f.sopt.worker_token = token_or_env(f.worker_token, "RELIEF_WORKER_TOKEN");
    parse_listen(f.listen, f.sopt);
    check_auth(f.sopt, f.insecure);
  } catch (const UsageError& e) {
    std::cerr << "relief-coordinator: " << e.what() << "\n";
    return kExitUsage;
  }
  f.opt.data_dir = f.data;
  try {
    serve_until_signal(f.opt, f.sopt);
  } catch (const std::exception& e) {
    std::cerr << "relief-coordinator: " << e.what() << "\n";
    return kExitFailure;
  }
  return 0;
}
