// relief-coordinator: parses flags and runs the coordinator library
// (coordinator.h, server.h) until SIGTERM or SIGINT.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdlib>
#include <iostream>

#include "coordinator/coordinator.h"
#include "coordinator/server.h"

int main(int argc, char** argv) {
  using namespace relief::coordinator;
  CLI::App app{"relief-coordinator: the relief render farm's job server"};
  std::string listen = "127.0.0.1:8740", data, level = "info";
  std::string client_token, worker_token;
  bool insecure = false;
  Options opt;
  ServerOptions sopt;
  app.add_option("--listen", listen, "HOST:PORT to listen on")->capture_default_str();
  app.add_option("--data", data, "data directory (holds relief.db)")->required();
  app.add_option("--client-token", client_token,
                 "bearer token for client routes (default: $RELIEF_CLIENT_TOKEN)");
  app.add_option("--worker-token", worker_token,
                 "bearer token for worker routes (default: $RELIEF_WORKER_TOKEN)");
  app.add_option("--lease-timeout-ms", opt.lease_timeout_ms, "lease deadline after each heartbeat")
      ->capture_default_str()
      ->check(CLI::Range(100, 24 * 3600 * 1000));
  app.add_option("--heartbeat-interval-ms", opt.heartbeat_interval_ms,
                 "heartbeat interval told to workers")
      ->capture_default_str()
      ->check(CLI::Range(10, 3600 * 1000));
  app.add_option("--max-body-bytes", sopt.max_body_bytes, "largest job submission")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{1024}, std::size_t{1} << 32));
  app.add_option("--http-threads", sopt.threads, "HTTP worker threads (above the worker count)")
      ->capture_default_str()
      ->check(CLI::Range(2, 1024));
  app.add_option("--log-level", level, "log level")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_flag("--insecure", insecure, "allow running without tokens off loopback");
  CLI11_PARSE(app, argc, argv);

  spdlog::set_level(spdlog::level::from_str(level));
  if (client_token.empty()) {
    if (const char* e = std::getenv("RELIEF_CLIENT_TOKEN")) client_token = e;
  }
  if (worker_token.empty()) {
    if (const char* e = std::getenv("RELIEF_WORKER_TOKEN")) worker_token = e;
  }
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos) {
    std::cerr << "relief-coordinator: --listen wants HOST:PORT, got '" << listen << "'\n";
    return 2;
  }
  sopt.host = listen.substr(0, colon);
  if (sopt.host.size() > 2 && sopt.host.front() == '[' && sopt.host.back() == ']')
    sopt.host = sopt.host.substr(1, sopt.host.size() - 2);
  try {
    sopt.port = std::stoi(listen.substr(colon + 1));
  } catch (const std::exception&) {
    sopt.port = -1;
  }
  if (sopt.port < 0 || sopt.port > 65535) {
    std::cerr << "relief-coordinator: bad port in --listen '" << listen << "'\n";
    return 2;
  }
  if ((client_token.empty() || worker_token.empty()) && !is_loopback(sopt.host) && !insecure) {
    std::cerr << "relief-coordinator: refusing to listen on " << sopt.host << " without "
              << (client_token.empty() ? "a client token" : "a worker token")
              << " (set RELIEF_CLIENT_TOKEN and RELIEF_WORKER_TOKEN, or pass --insecure)\n";
    return 2;
  }
  if (client_token.empty() || worker_token.empty()) {
    spdlog::warn("auth is off for {} routes", client_token.empty() && worker_token.empty() ? "all"
                                              : client_token.empty() ? "client"
                                                                     : "worker");
  }
  sopt.client_token = client_token;
  sopt.worker_token = worker_token;
  opt.data_dir = data;

  // The signals are waited for on this thread; block them before any
  // thread starts so none of those takes them.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  try {
    Coordinator c(opt);
    Server server(c, sopt);
    server.start();
    int sig = 0;
    sigwait(&sigs, &sig);
    spdlog::info("signal {}: stopping", sig);
    server.stop();
  } catch (const std::exception& e) {
    std::cerr << "relief-coordinator: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
