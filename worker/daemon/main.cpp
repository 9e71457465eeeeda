// relief-worker: the farm's render daemon. Thin: parses flags, installs the
// signal handlers and runs relief::worker_daemon::Worker.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdlib>
#include <memory>

#include "worker/daemon/worker.h"

namespace {

relief::worker_daemon::Worker* g_worker = nullptr;
volatile std::sig_atomic_t g_signals = 0;

// SIGTERM: drain (finish the tile); a second SIGTERM, or SIGINT: hurry.
extern "C" void on_signal(int sig) {
  g_signals = g_signals + 1;
  if (!g_worker) return;
  if (sig == SIGINT || g_signals >= 2)
    g_worker->request_hurry();
  else
    g_worker->request_stop();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"relief-worker: renders tiles leased from a relief coordinator"};
  std::string coordinator, token, name, health, cache;
  relief::worker_daemon::Options o;
  if (const char* t = std::getenv("RELIEF_WORKER_TOKEN")) token = t;
  app.add_option("--coordinator", coordinator, "coordinator URL, e.g. http://127.0.0.1:7878")
      ->required()
      ->envname("RELIEF_COORDINATOR");
  app.add_option("--threads", o.threads, "render threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--cache", cache,
                 "box-cache budget in bytes, or unlimited (default: the scene's)");
  app.add_option("--token", token, "worker token (default: env RELIEF_WORKER_TOKEN)");
  app.add_option("--name", name, "worker name for logs and metrics (default: host:pid)");
  app.add_option("--max-jobs", o.max_jobs, "compiled jobs kept in memory (LRU, default 2)")
      ->check(CLI::PositiveNumber);
  app.add_option("--health-listen", health, "serve /healthz and /readyz on HOST:PORT");
  app.add_option("--tile-time-limit", o.tile_time_limit_s,
                 "wall-clock limit in seconds of one tile, the job's set-up included; past it "
                 "the tile fails (default 300, 0: none)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--blob-cache-dir", o.blob_dir,
                 "folder of the jobs' blobs (textures), kept across jobs (default: "
                 "$TMPDIR/relief-worker-blobs-UID)");
  app.add_option("--blob-cache-bytes", o.blob_cache_bytes,
                 "the blob folder's budget; least recently used blobs go first (default 4 GiB)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-blob-bytes", o.max_blob_bytes,
                 "the largest blob this worker fetches (default 1 GiB)")
      ->check(CLI::PositiveNumber);
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "debug logging");
  app.footer(
      "Signals: SIGTERM finishes the current tile, deregisters and exits 0; a second SIGTERM or\n"
      "SIGINT cancels the render and releases the lease first.\n"
      "Environment: RELIEF_WORKER_TOKEN (token), RELIEF_COORDINATOR (URL),\n"
      "RELIEF_WORKER_CORRUPT_TILES=N (testing hook: corrupt the pixels of the first N results).");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  spdlog::set_default_logger(spdlog::stderr_color_mt("relief-worker"));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [%n] %v");
  if (verbose) spdlog::set_level(spdlog::level::debug);

  if (!cache.empty()) {
    if (cache == "unlimited") {
      o.cache_bytes = -1;
    } else {
      char* end = nullptr;
      long long b = std::strtoll(cache.c_str(), &end, 10);
      if (end == cache.c_str() || *end || b < 0) {
        spdlog::error("--cache wants a byte count or unlimited");
        return 2;
      }
      o.cache_bytes = b;
    }
  }
  if (coordinator.rfind("http://", 0) != 0 && coordinator.rfind("https://", 0) != 0) {
    spdlog::error("--coordinator wants an http:// or https:// URL, got '{}'", coordinator);
    return 2;
  }
  o.name = name;
  if (const char* c = std::getenv("RELIEF_WORKER_CORRUPT_TILES")) o.corrupt_tiles = std::atoi(c);

  relief::worker_daemon::Worker worker(
      o, relief::worker_daemon::make_curl_transport(coordinator, token));
  g_worker = &worker;
  struct sigaction sa = {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  std::unique_ptr<relief::worker_daemon::HealthServer> hs;
  if (!health.empty()) {
    hs = std::make_unique<relief::worker_daemon::HealthServer>(worker, health);
    if (!hs->listening()) return 2;
  }
  spdlog::info("relief-worker {} for {}{}", o.name.empty() ? "(host:pid)" : o.name, coordinator,
               o.corrupt_tiles > 0 ? " (RELIEF_WORKER_CORRUPT_TILES testing hook on)" : "");
  int rc = worker.run();
  g_worker = nullptr;
  return rc;
}
