// The worker's state machine against an in-memory coordinator (a fake
// Transport): registration, leases, one spec fetch per job, pixels equal to
// a local render of the same crop, the corruption hook, re-registration,
// backoff through transport failures, the protocol-version exit.
#include "worker/daemon/worker.h"

#include <gtest/gtest.h>

#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "proto/job.h"
#include "proto/relief.pb.h"
#include "worker/render.h"

namespace relief::worker_daemon {
namespace {

std::string small_wave(int size, int tile) {
  std::vector<scene::Error> errors;
  auto text = job::inline_scene_file(std::string(RELIEF_SOURCE_DIR) + "/scenes/wave.json", errors);
  EXPECT_TRUE(text) << (errors.empty() ? "" : errors[0].to_string());
  auto j = nlohmann::json::parse(*text);
  j["camera"]["width"] = size;
  j["camera"]["height"] = size;
  j["render"]["tile"] = tile;
  return j.dump();
}

http::Response reply(long status, const std::string& body = "") {
  http::Response r;
  r.status = status;
  r.body = body;
  return r;
}

// A coordinator in memory: one job, its tiles handed out in order.
struct FakeCoordinator : Transport {
  std::mutex mu;
  std::string scene_text, hash = "abc123";
  std::deque<job::TileRect> queue;
  std::deque<std::string> queue_hash;  // per queued tile; empty: `hash`
  std::map<std::string, int> fetches_by_hash;
  std::map<int, std::string> results;  // tile index -> pixels
  std::map<int, bool> checksum_ok;
  std::vector<std::string> failures;  // TileFailure messages, in order
  int releases = 0, spec_fetches = 0, registrations = 0, empty_polls = 0, heartbeats = 0;
  int fail_next_transport = 0;  // the next N calls fail as if refused
  bool forget_worker_once = false;
  bool refuse_protocol = false;
  bool cancel_on_heartbeat = false;
  Worker* worker = nullptr;
  int next_lease = 0;

  http::Response call(const std::string& method, const std::string& path, const std::string& body,
                      long) override {
    std::lock_guard<std::mutex> lock(mu);
    if (fail_next_transport > 0) {
      --fail_next_transport;
      http::Response r;
      r.error = "connection refused";
      return r;
    }
    if (path == "/v1/workers/register") return register_worker(body);
    if (path == "/v1/leases") return grant_lease(body);
    if (path.starts_with("/v1/workers/specs/")) return job_spec(path);
    if (path.ends_with("/heartbeat")) return heartbeat();
    if (path.ends_with("/result")) return result(path, body);
    if (path.ends_with("/deregister")) return reply(200, "{}");
    if (path.ends_with("/fail")) {
      wire::TileFailure f;
      EXPECT_TRUE(f.ParseFromString(body));
      failures.push_back(f.message());
      return reply(200, "{}");
    }
    if (path.ends_with("/release")) {
      ++releases;
      return reply(200, "");
    }
    ADD_FAILURE() << "unexpected " << method << " " << path;
    return reply(404, R"({"error":{"code":"not_found","message":"no route"}})");
  }

  http::Response register_worker(const std::string& body) {
    if (refuse_protocol)
      return reply(409, R"({"error":{"code":"protocol_version","message":"want v2"}})");
    wire::WorkerRegistration reg;
    EXPECT_TRUE(reg.ParseFromString(body));
    EXPECT_EQ(reg.protocol_version(), wire::PROTOCOL_VERSION);
    ++registrations;
    wire::RegistrationReply rr;
    rr.set_worker_id("w" + std::to_string(registrations));
    rr.set_protocol_version(wire::PROTOCOL_VERSION);
    rr.set_heartbeat_interval_ms(50);
    rr.set_lease_timeout_ms(1000);
    return reply(200, rr.SerializeAsString());
  }

  // The next queued tile as a lease; 204 (and a stop after a few) when none.
  http::Response grant_lease(const std::string& body) {
    wire::LeaseRequest lr;
    EXPECT_TRUE(lr.ParseFromString(body));
    if (forget_worker_once) {
      forget_worker_once = false;
      return reply(404, R"({"error":{"code":"unknown_worker","message":"who?"}})");
    }
    if (queue.empty()) {
      if (++empty_polls >= 3 && worker) worker->request_stop();
      return reply(204);
    }
    auto t = queue.front();
    queue.pop_front();
    std::string h = hash;
    if (!queue_hash.empty()) {
      h = queue_hash.front();
      queue_hash.pop_front();
    }
    wire::Lease l;
    l.set_lease_id("L" + std::to_string(next_lease++));
    l.set_attempt(1);
    auto* task = l.mutable_task();
    task->set_job_id("J1");
    task->set_tile_index(t.index);
    task->set_x0(t.x0);
    task->set_y0(t.y0);
    task->set_x1(t.x1);
    task->set_y1(t.y1);
    task->set_content_hash(h);
    return reply(200, l.SerializeAsString());
  }

  http::Response job_spec(const std::string& path) {
    ++spec_fetches;
    ++fetches_by_hash[path.substr(std::string("/v1/workers/specs/").size())];
    wire::JobSpec spec;
    spec.set_scene(scene_text);
    return reply(200, spec.SerializeAsString());
  }

  http::Response heartbeat() {
    ++heartbeats;
    wire::HeartbeatReply hr;
    hr.set_cancel(cancel_on_heartbeat);
    return reply(200, hr.SerializeAsString());
  }

  // Keeps the pixels of a result whose checksum matches; 422 otherwise.
  http::Response result(const std::string& path, const std::string& body) {
    wire::TileResult tr;
    EXPECT_TRUE(tr.ParseFromString(body));
    EXPECT_EQ(tr.channels(), 9);
    int lease = std::atoi(path.substr(std::string("/v1/leases/L").size()).c_str());
    bool ok = job::checksum(tr.pixels()) == tr.checksum();
    checksum_ok[lease] = ok;
    if (!ok) return reply(422, R"({"error":{"code":"bad_tile","message":"checksum"}})");
    results[lease] = tr.pixels();
    wire::TileResultReply rep;
    rep.set_accepted(true);
    return reply(200, rep.SerializeAsString());
  }
};

Options fast_options() {
  Options o;
  o.threads = 1;
  o.backoff_initial_ms = 5;
  o.backoff_max_ms = 20;
  o.idle_poll_initial_ms = 1;
  o.idle_poll_max_ms = 5;
  return o;
}

struct Harness {
  FakeCoordinator* fake;
  std::unique_ptr<Worker> w;
  explicit Harness(Options o = fast_options(), int size = 32, int tile = 16) {
    auto f = std::make_unique<FakeCoordinator>();
    fake = f.get();
    fake->scene_text = small_wave(size, tile);
    for (const auto& t : job::tile_grid(size, size, tile)) fake->queue.push_back(t);
    w = std::make_unique<Worker>(o, std::move(f));
    fake->worker = w.get();
  }
};

TEST(WorkerDaemon, RendersEveryTileLikeALocalCropRender) {
  Harness h;
  auto tiles = job::tile_grid(32, 32, 16);
  EXPECT_EQ(h.w->run(), kExitOk);
  EXPECT_EQ(h.w->state(), State::kStopped);
  EXPECT_EQ(h.fake->spec_fetches, 1);
  EXPECT_EQ(h.w->counters().renderers_built.load(), 1);
  ASSERT_EQ(h.fake->results.size(), tiles.size());

  std::vector<scene::Error> errors;
  auto s = scene::parse_scene(h.fake->scene_text, "", errors);
  ASSERT_TRUE(s);
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    render::RenderOptions ro;
    ro.threads = 1;
    render::Region tile{tiles[i].x0, tiles[i].y0, tiles[i].x1, tiles[i].y1};
    render::RenderStats st;
    auto img = render::render(*s, ro, st, tile);
    EXPECT_EQ(h.fake->results[static_cast<int>(i)],
              job::encode_floats(img.pixels.data(), img.pixels.size()))
        << "tile " << i;
  }
}

TEST(WorkerDaemon, CorruptionHookBreaksTheChecksumOfTheFirstNResults) {
  Options o = fast_options();
  o.corrupt_tiles = 1;
  Harness h(o);
  EXPECT_EQ(h.w->run(), kExitOk);
  EXPECT_FALSE(h.fake->checksum_ok[0]);
  for (int i = 1; i < 4; ++i) EXPECT_TRUE(h.fake->checksum_ok[i]) << i;
  EXPECT_EQ(h.w->counters().results_rejected.load(), 1);
  EXPECT_EQ(h.w->counters().results_accepted.load(), 3);
}

TEST(WorkerDaemon, BacksOffThroughTransportFailuresAndReRegistersWhenForgotten) {
  Harness h;
  h.fake->fail_next_transport = 4;
  h.fake->forget_worker_once = true;
  EXPECT_EQ(h.w->run(), kExitOk);
  EXPECT_EQ(h.fake->registrations, 2);
  EXPECT_EQ(h.fake->results.size(), 4u);
}

// Tiles of two jobs, alternating: with --max-jobs 1 every switch rebuilds
// the renderer, with 2 both stay compiled; either way each spec is fetched
// once.
int renderers_for_alternating_jobs(int max_jobs) {
  Options o = fast_options();
  o.max_jobs = max_jobs;
  Harness h(o, 16, 16);
  h.fake->queue.clear();
  for (int i = 0; i < 6; ++i) {
    h.fake->queue.push_back(job::tile_grid(16, 16, 16)[0]);
    h.fake->queue_hash.push_back(i % 2 ? "hashB" : "hashA");
  }
  EXPECT_EQ(h.w->run(), kExitOk);
  EXPECT_EQ(h.fake->fetches_by_hash["hashA"], 1);
  EXPECT_EQ(h.fake->fetches_by_hash["hashB"], 1);
  EXPECT_EQ(h.w->counters().results_accepted.load(), 6);
  return h.w->counters().renderers_built.load();
}

TEST(WorkerDaemon, KeepsOneRendererPerJobAndEvictsLeastRecentlyUsed) {
  EXPECT_EQ(renderers_for_alternating_jobs(2), 2);
  EXPECT_EQ(renderers_for_alternating_jobs(1), 6);
}

TEST(WorkerDaemon, ProtocolMismatchExitsNonZero) {
  Harness h;
  h.fake->refuse_protocol = true;
  EXPECT_EQ(h.w->run(), kExitProtocol);
  EXPECT_EQ(h.w->state(), State::kStopped);
}

TEST(WorkerDaemon, StopBeforeRegistrationExitsCleanly) {
  Harness h;
  h.fake->fail_next_transport = 1000000;
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    h.w->request_stop();
  });
  EXPECT_EQ(h.w->run(), kExitOk);
  stopper.join();
  EXPECT_TRUE(h.fake->results.empty());
}

TEST(WorkerDaemon, HurryCancelsTheRenderAndReleasesTheLease) {
  // A larger tile so the render is still running when the hurry arrives;
  Harness h(fast_options(), 128, 128);
  std::thread stopper([&] {
    while (h.w->state() != State::kRendering)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    h.w->request_hurry();
  });
  EXPECT_EQ(h.w->run(), kExitOk);
  stopper.join();
  // Either the hurry caught the render (released) or the render had already
  // finished (uploaded); never both, never neither.
  EXPECT_EQ(h.w->counters().tiles_released.load() + h.w->counters().results_accepted.load(), 1);
  EXPECT_EQ(h.fake->releases, h.w->counters().tiles_released.load());
}

TEST(WorkerDaemon, AHeartbeatCancelDropsTheTile) {
  Harness h(fast_options(), 128, 128);
  h.fake->cancel_on_heartbeat = true;
  EXPECT_EQ(h.w->run(), kExitOk);
  // The 50 ms heartbeat normally lands mid-render; if the render won the
  // race the tile was uploaded instead. Never both.
  EXPECT_EQ(h.w->counters().tiles_cancelled.load() + h.w->counters().results_accepted.load(), 1);
  if (h.w->counters().tiles_cancelled.load() == 1) {
    EXPECT_TRUE(h.fake->results.empty());
    EXPECT_EQ(h.fake->releases, 0);  // dropped, not released: the lease is already gone
  }
}

// ---- issue 14: specs the coordinator would refuse, fed to the worker ----

/// The wave scene at 16 x 16 in one tile, edited by `edit`.
std::string edited_wave(const std::function<void(nlohmann::json&)>& edit) {
  auto j = nlohmann::json::parse(small_wave(16, 16));
  edit(j);
  return j.dump();
}

/// Runs a worker over one tile of `scene_text`; the failures it reported.
std::vector<std::string> failures_for(const std::string& scene_text, Options o = fast_options()) {
  Harness h(o, 16, 16);
  h.fake->scene_text = scene_text;
  EXPECT_EQ(h.w->run(), kExitOk);
  EXPECT_TRUE(h.fake->results.empty());
  return h.fake->failures;
}

TEST(WorkerDaemon, BadSpecsFailTheirTilesWithAReasonAndNeverCrash) {
  struct Case {
    const char* name;
    std::function<void(nlohmann::json&)> edit;
    const char* reason;
  };
  const std::string runaway =
      "displacement wave(float Km = 0.1; float freq = 30) {\n"
      "  float x = 0;\n"
      "  while (1 > 0) { x += 1; }\n  P += Km * x * N;\n}";
  const std::vector<Case> cases = {
      {"a string for a float parameter",
       [](nlohmann::json& j) { j["objects"][0]["displacement"]["params"]["Km"] = "x"; },
       "objects[0].displacement.params.Km"},
      {"a 3-vector for a float parameter",
       [](nlohmann::json& j) {
         j["objects"][0]["displacement"]["params"]["Km"] = {1, 2, 3};
       },
       "not 3 numbers"},
      {"an unknown parameter",
       [](nlohmann::json& j) { j["objects"][0]["displacement"]["params"]["Kx"] = 1; },
       "has no parameter 'Kx'"},
      {"a surface shader as displacement",
       [](nlohmann::json& j) {
         j["objects"][0]["displacement"]["shader"] = j["objects"][0]["surface"]["shader"];
         j["objects"][0]["displacement"].erase("params");
       },
       "the displacement slot takes a displacement shader"},
      {"an eye at 3e18",
       [](nlohmann::json& j) {
         j["camera"]["eye"] = {3e18, 0, 1};
       },
       "camera.eye[0]: must be in [-1e+09, 1e+09]"},
      {"a runaway loop",
       [&](nlohmann::json& j) {
         j["shaders"]["wave"] = {{"source", runaway}};
       },
       "runs past the instruction budget"},
  };
  for (const Case& c : cases) {
    auto f = failures_for(edited_wave(c.edit));
    ASSERT_EQ(f.size(), 1u) << c.name;
    EXPECT_NE(f[0].find(c.reason), std::string::npos) << c.name << ": " << f[0];
  }
  // Nesting 70,000 deep and an overflowing number, as raw text.
  const std::string deep = "{\"x\": " + std::string(70000, '[') + std::string(70000, ']') + "}";
  auto f = failures_for(deep);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_NE(f[0].find("nested deeper than the limit of 64"), std::string::npos) << f[0];
  std::string overflow = small_wave(16, 16);
  overflow.replace(overflow.find("\"fov_deg\":"), 10, "\"fov_deg\":1e999,\"x\":");
  f = failures_for(overflow);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_NE(f[0].find("number out of range: 1e999"), std::string::npos) << f[0];
}

TEST(WorkerDaemon, ATileOverTheTimeLimitFailsWithAReasonNamingTheLimit) {
  // 512 x 512 in one tile on one thread takes seconds; the limit is 0.2 s.
  Options o = fast_options();
  o.tile_time_limit_s = 0.2;
  Harness h(o, 512, 512);
  EXPECT_EQ(h.w->run(), kExitOk);
  ASSERT_EQ(h.fake->failures.size(), 1u);
  EXPECT_NE(h.fake->failures[0].find("ran past the worker's wall-clock limit of 0.2 s per tile"),
            std::string::npos)
      << h.fake->failures[0];
  EXPECT_TRUE(h.fake->results.empty());
}

}  // namespace
}  // namespace relief::worker_daemon
