// The process-level steps of relief-coordinator (process.h).
#include "coordinator/process.h"

#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdlib>

namespace relief::coordinator {

namespace {

constexpr int kMaxPort = 65535;

}  // namespace

void parse_listen(const std::string& listen, ServerOptions& sopt) {
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos)
    throw UsageError("--listen wants HOST:PORT, got '" + listen + "'");
  sopt.host = listen.substr(0, colon);
  if (sopt.host.size() > 2 && sopt.host.front() == '[' && sopt.host.back() == ']')
    sopt.host = sopt.host.substr(1, sopt.host.size() - 2);
  try {
    sopt.port = std::stoi(listen.substr(colon + 1));
  } catch (const std::exception&) {
    sopt.port = -1;
  }
  if (sopt.port < 0 || sopt.port > kMaxPort)
    throw UsageError("bad port in --listen '" + listen + "'");
}

std::string token_or_env(const std::string& flag_value, const char* env_var) {
  if (!flag_value.empty()) return flag_value;
  if (const char* e = std::getenv(env_var)) return e;
  return {};
}

void check_auth(const ServerOptions& sopt, bool insecure) {
  const bool no_client = sopt.client_token.empty(), no_worker = sopt.worker_token.empty();
  if ((no_client || no_worker) && !is_loopback(sopt.host) && !insecure) {
    throw UsageError("refusing to listen on " + sopt.host + " without " +
                     (no_client ? "a client token" : "a worker token") +
                     " (set RELIEF_CLIENT_TOKEN and RELIEF_WORKER_TOKEN, or pass --insecure)");
  }
  if (!no_client && sopt.client_token == sopt.worker_token) {
    spdlog::warn(
        "the client and worker tokens are the same: every client can act as a worker "
        "(post tiles, take leases); give each side its own token");
  }
  for (const std::string& t : sopt.more_client_tokens) {
    if (!t.empty() && t == sopt.worker_token)
      spdlog::warn("a client token is the worker token; give each side its own token");
  }
  if (!sopt.operator_token.empty() &&
      (sopt.operator_token == sopt.client_token || sopt.operator_token == sopt.worker_token)) {
    spdlog::warn("the operator token is also a client or worker token; give it its own");
  }
  if (no_client || no_worker) {
    spdlog::warn("auth is off for {} routes", no_client && no_worker ? "all"
                                              : no_client            ? "client"
                                                                     : "worker");
  }
}

void serve_until_signal(const Options& opt, const ServerOptions& sopt) {
  // The signals are waited for on this thread; block them before any
  // thread starts so none of those takes them.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  Coordinator c(opt);
  Server server(c, sopt);
  server.start();
  int sig = 0;
  sigwait(&sigs, &sig);
  spdlog::info("signal {}: stopping", sig);
  server.stop();
}

}  // namespace relief::coordinator
