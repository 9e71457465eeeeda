// The relief-coordinator binary killed with SIGKILL while a worker streams
// results into it, then restarted on the same --data: the job finishes, no
// accepted tile is lost, and no tile is leased again except one whose lease
// was in flight at the kill. Then SIGTERM stops it with status 0. Also the
// binary's own rules: no tokens off loopback, tokens from the environment.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "proto/job.h"
#include "proto/relief.pb.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace relief;

namespace {

int free_port() {
  int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
  close(s);
  return ntohs(a.sin_port);
}

/// The binary with these arguments and only this environment (built before
/// fork: the child of a threaded process may only exec).
pid_t spawn_env(const std::vector<std::string>& args, const std::vector<std::string>& env) {
  std::vector<std::string> a = {RELIEF_COORDINATOR_BIN};
  a.insert(a.end(), args.begin(), args.end());
  std::vector<char*> argv, envp;
  for (std::string& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::vector<std::string> e = env;
  for (std::string& s : e) envp.push_back(s.data());
  envp.push_back(nullptr);
  pid_t pid = fork();
  if (pid == 0) {
    execve(RELIEF_COORDINATOR_BIN, argv.data(), envp.data());
    _exit(127);
  }
  return pid;
}

pid_t spawn(const fs::path& data, int port) {
  return spawn_env({"--listen", "127.0.0.1:" + std::to_string(port), "--data", data.string(),
                    "--log-level", "warn"},
                   {});
}

bool wait_healthy(int port) {
  httplib::Client c("127.0.0.1", port);
  for (int i = 0; i < 500; ++i) {  // up to 10 s for a loaded machine
    auto r = c.Get("/healthz");
    if (r && r->status == 200) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json wave_job(int w, int h, int tile) {
  const fs::path src(RELIEF_SOURCE_DIR);
  json j = json::parse(slurp(src / "scenes/wave.json"));
  j["camera"]["width"] = w;
  j["camera"]["height"] = h;
  j["render"]["tile"] = tile;
  j["shaders"]["wave"] = {{"source", slurp(src / "shaders/lib/wave.sl")}};
  j["shaders"]["matte"] = {{"source", slurp(src / "shaders/lib/matte.sl")}};
  return j;
}

}  // namespace

TEST(CoordinatorProcess, SigkillMidStreamLosesNoTileAndRendersNoneTwice) {
  char tmpl[] = "/tmp/relief-coord-crash-XXXXXX";
  const fs::path data = mkdtemp(tmpl);
  const int port = free_port();
  pid_t pid = spawn(data, port);
  ASSERT_TRUE(wait_healthy(port));
  httplib::Client c("127.0.0.1", port);
  auto r = c.Post("/v1/jobs", wave_job(256, 128, 16).dump(), "application/json");  // 128 tiles
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];

  wire::WorkerRegistration reg;
  reg.set_protocol_version(wire::PROTOCOL_VERSION);
  reg.set_name("crash-test");
  r = c.Post("/v1/workers/register", reg.SerializeAsString(), "application/x-protobuf");
  ASSERT_TRUE(r && r->status == 200);
  wire::RegistrationReply rr;
  ASSERT_TRUE(rr.ParseFromString(r->body));
  std::string worker = rr.worker_id();

  // The worker: lease, post, repeat; calls that hit the dead process are
  // retried until the restarted one answers.
  std::atomic<int> posted{0};
  std::atomic<bool> stop{false};
  std::thread w([&] {
    httplib::Client wc("127.0.0.1", port);
    wc.set_connection_timeout(1, 0);
    auto post = [&](const std::string& path,
                    const std::string& body) -> std::optional<httplib::Response> {
      for (int i = 0; i < 1000 && !stop; ++i) {
        auto res = wc.Post(path, body, "application/x-protobuf");
        if (res) return *res;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      return std::nullopt;
    };
    wire::LeaseRequest lr;
    lr.set_worker_id(worker);
    for (int rounds = 0; !stop && rounds < 100000; ++rounds) {
      auto res = post("/v1/leases", lr.SerializeAsString());
      ASSERT_TRUE(res);
      if (res->status == 204) {
        auto st = wc.Get("/v1/jobs/" + id);
        ASSERT_TRUE(st && st->status == 200);
        if (json::parse(st->body)["state"] == "done") break;
        // A lease granted just before the kill whose reply never came holds
        // its tile until it expires; deregistering gives it back now, as a
        // worker that restarts does.
        ASSERT_TRUE(post("/v1/workers/" + worker + "/deregister", ""));
        auto again = post("/v1/workers/register", reg.SerializeAsString());
        ASSERT_TRUE(again && again->status == 200);
        wire::RegistrationReply rr2;
        ASSERT_TRUE(rr2.ParseFromString(again->body));
        worker = rr2.worker_id();
        lr.set_worker_id(worker);
        continue;
      }
      ASSERT_EQ(res->status, 200) << res->body;
      wire::Lease l;
      ASSERT_TRUE(l.ParseFromString(res->body));
      const wire::TileTask& t = l.task();
      std::vector<float> px;
      for (int y = t.y0(); y < t.y1(); ++y)
        for (int x = t.x0(); x < t.x1(); ++x)
          for (int ch = 0; ch < 9; ++ch) px.push_back(static_cast<float>(x * 1000 + y + ch));
      wire::TileResult tr;
      tr.set_worker_id(worker);
      tr.set_width(t.x1() - t.x0());
      tr.set_height(t.y1() - t.y0());
      tr.set_channels(9);
      tr.set_pixels(job::encode_floats(px.data(), px.size()));
      tr.set_checksum(job::checksum(tr.pixels()));
      res = post("/v1/leases/" + l.lease_id() + "/result", tr.SerializeAsString());
      ASSERT_TRUE(res);
      ASSERT_EQ(res->status, 200) << res->body;
      ++posted;
    }
  });
  while (posted < 40) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  pid = spawn(data, port);
  ASSERT_TRUE(wait_healthy(port));
  w.join();

  r = c.Get("/v1/jobs/" + id + "?tiles=1");
  ASSERT_TRUE(r && r->status == 200);
  json st = json::parse(r->body);
  EXPECT_EQ(st["state"], "done");
  EXPECT_EQ(st["tiles_done"], 128);
  int twice = 0;
  for (const json& t : st["tiles"]) {
    EXPECT_EQ(t["results_accepted"], 1);
    EXPECT_GE(t["leases_granted"].get<int>(), 1);
    twice += t["leases_granted"].get<int>() - 1;
  }
  EXPECT_LE(twice, 1) << "more than the one tile in flight was leased again";
  r = c.Get("/v1/jobs/" + id + "/image.exr");
  ASSERT_TRUE(r && r->status == 200);
  EXPECT_EQ(r->get_header_value("X-Relief-Complete"), "true");

  kill(pid, SIGTERM);
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  fs::remove_all(data);
}

TEST(CoordinatorProcess, RefusesToListenOffLoopbackWithoutTokens) {
  char tmpl[] = "/tmp/relief-coord-auth-XXXXXX";
  const fs::path data = mkdtemp(tmpl);
  const std::string listen = "0.0.0.0:" + std::to_string(free_port());
  // One token alone is not enough.
  pid_t pid = spawn_env({"--listen", listen, "--data", data.string()}, {"RELIEF_WORKER_TOKEN=w"});
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << status;
  fs::remove_all(data);
}

TEST(CoordinatorProcess, TokensComeFromTheEnvironment) {
  char tmpl[] = "/tmp/relief-coord-env-XXXXXX";
  const fs::path data = mkdtemp(tmpl);
  const int port = free_port();
  pid_t pid = spawn_env({"--listen", "127.0.0.1:" + std::to_string(port), "--data", data.string(),
                         "--log-level", "warn"},
                        {"RELIEF_CLIENT_TOKEN=c-env", "RELIEF_WORKER_TOKEN=w-env"});
  ASSERT_TRUE(wait_healthy(port));
  httplib::Client c("127.0.0.1", port);
  auto r = c.Get("/v1/jobs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  c.set_bearer_token_auth("c-env");
  r = c.Get("/v1/jobs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  fs::remove_all(data);
}
