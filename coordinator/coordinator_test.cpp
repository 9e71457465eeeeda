// The coordinator in-process on 127.0.0.1 (an ephemeral port), driven over
// real HTTP with httplib::Client as a worker and a client would. The clock is
// the test's own, so lease expiry needs no sleeping and no timing threshold.
#include <gtest/gtest.h>
#include <httplib.h>
#include <stdlib.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "coordinator/coordinator.h"
#include "coordinator/server.h"
#include "coordinator/states.h"
#include "coordinator/store.h"
#include "proto/job.h"
#include "proto/relief.pb.h"
#include "worker/render.h"
// After protobuf: OpenImageIO's headers break protobuf's byte-swap detection.
#include <OpenImageIO/imageio.h>

namespace fs = std::filesystem;
using nlohmann::json;
using namespace relief;
using namespace relief::coordinator;

namespace {

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// scenes/wave.json with its shaders inline, at a small size.
json wave_scene(int width = 64, int height = 48, int tile = 32) {
  json j = json::parse(read_file(fs::path(RELIEF_SOURCE_DIR) / "scenes/wave.json"));
  j["camera"]["width"] = width;
  j["camera"]["height"] = height;
  j["render"]["tile"] = tile;
  j["shaders"]["wave"] = {
      {"source", read_file(fs::path(RELIEF_SOURCE_DIR) / "shaders/lib/wave.sl")}};
  j["shaders"]["matte"] = {
      {"source", read_file(fs::path(RELIEF_SOURCE_DIR) / "shaders/lib/matte.sl")}};
  return j;
}

struct Farm {
  fs::path dir;
  std::atomic<std::int64_t> now{1'700'000'000'000};
  std::unique_ptr<Coordinator> coord;
  std::unique_ptr<Server> server;
  ServerOptions sopt;

  Farm() {
    char tmpl[] = "/tmp/relief-coord-test-XXXXXX";
    dir = mkdtemp(tmpl);
    sopt.client_token = "client-secret";
    sopt.worker_token = "worker-secret";
    sopt.max_body_bytes = 1 << 20;
    open();
  }
  ~Farm() {
    close();
    fs::remove_all(dir);
  }
  void open() {
    Options o;
    o.data_dir = dir.string();
    o.lease_timeout_ms = 30000;
    o.clock = [this] { return now.load(); };
    coord = std::make_unique<Coordinator>(o);
    server = std::make_unique<Server>(*coord, sopt);
    server->start();
  }
  void close() {
    server.reset();
    coord.reset();
  }
  httplib::Client http(const std::string& token) {
    httplib::Client c("127.0.0.1", server->port());
    if (!token.empty()) c.set_bearer_token_auth(token);
    c.set_read_timeout(30, 0);
    return c;
  }
  httplib::Client client() { return http(sopt.client_token); }
  httplib::Client worker() { return http(sopt.worker_token); }

  json submit(const json& scene, int expect = 201) {
    auto r = client().Post("/v1/jobs", scene.dump(), "application/json");
    EXPECT_TRUE(r);
    if (!r) return {};
    EXPECT_EQ(r->status, expect) << r->body;
    return json::parse(r->body);
  }
  json status(const std::string& id, bool tiles = false) {
    auto r = client().Get("/v1/jobs/" + id + (tiles ? "?tiles=1" : ""));
    EXPECT_TRUE(r && r->status == 200);
    return r ? json::parse(r->body) : json();
  }

  /// POSTs a protobuf message; returns the status, and parses the reply.
  template <class Reply>
  int call(const std::string& path, const google::protobuf::Message& m, Reply* reply,
           std::string* body = nullptr) {
    auto r = worker().Post(path, m.SerializeAsString(), "application/x-protobuf");
    if (!r) return -1;
    if (body) *body = r->body;
    if (r->status == 200 && reply) {
      EXPECT_TRUE(reply->ParseFromString(r->body));
    }
    return r->status;
  }

  std::string register_worker(const std::string& name = "test-worker") {
    wire::WorkerRegistration reg;
    reg.set_protocol_version(wire::PROTOCOL_VERSION);
    reg.set_name(name);
    reg.set_threads(2);
    wire::RegistrationReply reply;
    EXPECT_EQ(call("/v1/workers/register", reg, &reply), 200);
    EXPECT_EQ(reply.protocol_version(), wire::PROTOCOL_VERSION);
    EXPECT_EQ(reply.lease_timeout_ms(), 30000);
    return reply.worker_id();
  }
  /// 200 with a lease, or 204 (no lease).
  int lease(const std::string& worker, wire::Lease* l) {
    wire::LeaseRequest req;
    req.set_worker_id(worker);
    return call("/v1/leases", req, l);
  }
  int heartbeat(const std::string& worker, const std::string& lease_id, wire::HeartbeatReply* r) {
    wire::Heartbeat hb;
    hb.set_worker_id(worker);
    return call("/v1/leases/" + lease_id + "/heartbeat", hb, r);
  }
  int post_result(const std::string& worker, const wire::Lease& l, const wire::TileResult& res,
                  wire::TileResultReply* reply, std::string* body = nullptr) {
    wire::TileResult r = res;
    r.set_worker_id(worker);
    return call("/v1/leases/" + l.lease_id() + "/result", r, reply, body);
  }
};

/// A tile's pixels made from its coordinates, so assembly errors show.
wire::TileResult synthetic_tile(const wire::TileTask& t) {
  const int w = t.x1() - t.x0(), h = t.y1() - t.y0();
  std::vector<float> px;
  for (int y = t.y0(); y < t.y1(); ++y)
    for (int x = t.x0(); x < t.x1(); ++x)
      for (int c = 0; c < 9; ++c) px.push_back(static_cast<float>(x * 1000 + y + c * 0.125));
  wire::TileResult r;
  r.set_width(w);
  r.set_height(h);
  r.set_channels(9);
  r.set_pixels(job::encode_floats(px.data(), px.size()));
  r.set_checksum(job::checksum(r.pixels()));
  return r;
}

image::Image read_exr_bytes(const std::string& bytes, const fs::path& dir) {
  fs::path p = dir / "read.exr";
  {
    std::ofstream out(p, std::ios::binary);
    out << bytes;
  }
  auto in = OIIO::ImageInput::open(p.string());
  EXPECT_TRUE(in);
  image::Image img;
  if (!in) return img;
  const OIIO::ImageSpec& spec = in->spec();
  img.width = spec.width;
  img.height = spec.height;
  EXPECT_EQ(spec.nchannels, 9);
  if (spec.nchannels != 9) return img;
  std::vector<float> raw(static_cast<std::size_t>(img.width) * img.height * 9);
  EXPECT_TRUE(in->read_image(0, 0, 0, 9, OIIO::TypeDesc::FLOAT, raw.data()));
  // OpenEXR stores channels by name; put them back in the contract order.
  const std::vector<std::string> order = {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "cost"};
  std::vector<int> from(9, -1);
  for (int c = 0; c < 9; ++c)
    for (int k = 0; k < 9; ++k)
      if (spec.channelnames[k] == order[c]) from[c] = k;
  for (int c = 0; c < 9; ++c) EXPECT_GE(from[c], 0) << order[c];
  img.pixels.resize(raw.size());
  for (std::size_t i = 0; i < raw.size(); i += 9)
    for (int c = 0; c < 9; ++c) img.pixels[i + c] = raw[i + std::max(0, from[c])];
  return img;
}

json error_of(const httplib::Result& r) {
  json j = json::parse(r->body, nullptr, false);
  EXPECT_TRUE(j.is_object() && j.contains("error")) << r->body;
  return j.is_object() && j.contains("error") ? j["error"] : json::object();
}

}  // namespace

TEST(Coordinator, FarmRenderOfRealTilesIsBitIdenticalToTheDirectRender) {
  Farm f;
  const json scene = wave_scene(64, 48, 32);
  json st = f.submit(scene);
  const std::string id = st["id"];
  EXPECT_EQ(st["state"], "queued");
  EXPECT_EQ(st["tiles_total"], 4);
  EXPECT_EQ(st["width"], 64);
  EXPECT_GT(st["spec_bytes"].get<long long>(), 0);

  const std::string w = f.register_worker();
  // The spec a worker fetches is the canonical scene, named by its hash.
  auto sr = f.worker().Get("/v1/workers/specs/" + st["content_hash"].get<std::string>());
  ASSERT_TRUE(sr);
  ASSERT_EQ(sr->status, 200);
  wire::JobSpec spec;
  ASSERT_TRUE(spec.ParseFromString(sr->body));
  EXPECT_EQ(job::sha256_hex(spec.scene()), st["content_hash"]);
  EXPECT_EQ(static_cast<long long>(spec.ByteSizeLong()), st["spec_bytes"].get<long long>());
  std::vector<scene::Error> errors;
  auto sc = scene::parse_scene(spec.scene(), "", errors);
  ASSERT_TRUE(sc) << errors.front().to_string();

  render::RenderOptions ro;
  ro.threads = 2;
  render::Renderer renderer(*sc, ro);
  int leases = 0;
  wire::Lease l;
  while (f.lease(w, &l) == 200) {
    ++leases;
    const wire::TileTask& t = l.task();
    EXPECT_EQ(t.job_id(), id);
    EXPECT_EQ(l.attempt(), 1);
    render::RenderStats stats;
    image::Image img = renderer.render(std::array<int, 4>{t.x0(), t.y0(), t.x1(), t.y1()}, stats);
    wire::TileResult r;
    r.set_width(img.width);
    r.set_height(img.height);
    r.set_channels(9);
    r.set_pixels(job::encode_floats(img.pixels.data(), img.pixels.size()));
    r.set_checksum(job::checksum(r.pixels()));
    wire::TileResultReply reply;
    ASSERT_EQ(f.post_result(w, l, r, &reply), 200);
    EXPECT_TRUE(reply.accepted());
    ASSERT_LE(leases, 4);
  }
  EXPECT_EQ(leases, 4);
  st = f.status(id, true);
  EXPECT_EQ(st["state"], "done");
  EXPECT_EQ(st["tiles_done"], 4);
  EXPECT_DOUBLE_EQ(st["progress"].get<double>(), 1.0);
  EXPECT_EQ(st["eta_s"], 0.0);
  EXPECT_GT(st["finished_unix_ms"].get<long long>(), 0);
  for (const json& t : st["tiles"]) {
    EXPECT_EQ(t["state"], "done");
    EXPECT_EQ(t["leases_granted"], 1);
    EXPECT_EQ(t["results_received"], 1);
  }

  auto exr = f.client().Get("/v1/jobs/" + id + "/image.exr");
  ASSERT_TRUE(exr);
  ASSERT_EQ(exr->status, 200);
  EXPECT_EQ(exr->get_header_value("X-Relief-Complete"), "true");
  render::RenderStats stats;
  image::Image full = renderer.render(std::nullopt, stats);
  // The pixels are bit-identical; the files differ only by the DateTime
  // attribute OpenImageIO stamps at write time.
  image::Image back = read_exr_bytes(exr->body, f.dir);
  ASSERT_EQ(back.pixels.size(), full.pixels.size());
  EXPECT_EQ(std::memcmp(back.pixels.data(), full.pixels.data(), full.pixels.size() * sizeof(float)),
            0);
  std::size_t hits = 0;
  for (std::size_t i = 3; i < full.pixels.size(); i += 9) hits += full.pixels[i] > 0;
  EXPECT_GT(hits, 0u) << "the scene shows nothing: the comparison would prove little";

  auto png = f.client().Get("/v1/jobs/" + id + "/image.png");
  ASSERT_TRUE(png);
  EXPECT_EQ(png->status, 200);
  EXPECT_EQ(png->body.substr(1, 3), "PNG");
}

TEST(Coordinator, PartialImageHasTheAcceptedTilesAndMissesElsewhere) {
  Farm f;
  const std::string id = f.submit(wave_scene(64, 48, 32))["id"];
  const std::string w = f.register_worker();
  wire::Lease l;
  ASSERT_EQ(f.lease(w, &l), 200);
  wire::TileResultReply reply;
  ASSERT_EQ(f.post_result(w, l, synthetic_tile(l.task()), &reply), 200);
  auto exr = f.client().Get("/v1/jobs/" + id + "/image.exr");
  ASSERT_TRUE(exr && exr->status == 200);
  EXPECT_EQ(exr->get_header_value("X-Relief-Complete"), "false");
  image::Image img = read_exr_bytes(exr->body, f.dir);
  ASSERT_EQ(img.width, 64);
  ASSERT_EQ(img.height, 48);
  const wire::TileTask& t = l.task();
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const float* p = img.at(x, y);
      const bool inside = x >= t.x0() && x < t.x1() && y >= t.y0() && y < t.y1();
      for (int c = 0; c < 9; ++c) {
        if (inside) {
          ASSERT_EQ(p[c], static_cast<float>(x * 1000 + y + c * 0.125)) << x << "," << y;
        } else if (c == 4) {
          ASSERT_TRUE(std::isinf(p[c]));
        } else {
          ASSERT_EQ(p[c], 0.0f);
        }
      }
    }
}

TEST(Coordinator, BadRequestsAreJsonErrorsAndTheServerKeepsServing) {
  Farm f;
  auto c = f.client();
  // Malformed JSON.
  auto r = c.Post("/v1/jobs", "{\"camera\": [", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_of(r)["code"], "invalid_scene");
  // A scene error names its JSON path.
  json bad = wave_scene();
  bad["camera"]["width"] = -3;
  r = c.Post("/v1/jobs", bad.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_of(r)["path"], "camera.width");
  // Shader paths are refused: a farm job carries its sources.
  bad = wave_scene();
  bad["shaders"]["wave"] = {{"path", "/etc/passwd"}};
  r = c.Post("/v1/jobs", bad.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_of(r)["code"], "invalid_scene");
  // A shader syntax error: line and column, and the diagnostic with its caret.
  bad = wave_scene();
  bad["shaders"]["wave"]["source"] = "displacement wave(float Km = 1)\n{\n    P += Km * ;\n}\n";
  r = c.Post("/v1/jobs", bad.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  json e = error_of(r);
  EXPECT_EQ(e["code"], "shader_syntax");
  EXPECT_EQ(e["line"], 3);
  EXPECT_GT(e["column"].get<int>(), 0);
  EXPECT_NE(e["message"].get<std::string>().find('^'), std::string::npos) << e["message"];
  // Too many tiles.
  bad = wave_scene(16384, 4096, 4);
  r = c.Post("/v1/jobs", bad.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_of(r)["path"], "render.tile");
  // An unknown field of "job".
  bad = wave_scene();
  bad["job"] = {{"name", "x"}, {"colour", 1}};
  r = c.Post("/v1/jobs", bad.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_of(r)["path"], "job.colour");
  // A priority that would wrap into range.
  bad = wave_scene();
  bad["job"] = {{"priority", 18446744073709551615ull}};
  r = c.Post("/v1/jobs", bad.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_of(r)["path"], "job.priority");
  // Over the body limit (1 MiB here).
  r = c.Post("/v1/jobs", std::string((1 << 20) + 10, ' '), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
  EXPECT_EQ(error_of(r)["code"], "too_large");
  // Auth: none, and wrong, on both sides.
  r = f.http("").Get("/v1/jobs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  EXPECT_EQ(error_of(r)["code"], "unauthorized");
  r = f.http("worker-secret").Get("/v1/jobs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = f.http("client-secret").Post("/v1/leases", "", "application/x-protobuf");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  // Unknown route, wrong method.
  r = c.Get("/v1/nothing");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_EQ(error_of(r)["code"], "not_found");
  r = c.Put("/v1/jobs", "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(error_of(r)["code"], "method_not_allowed");
  r = c.Get("/v1/jobs/nosuchjob");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  // Garbage protobuf.
  r = f.worker().Post("/v1/workers/register", std::string("\xff\xff\xff\xff", 4),
                      "application/x-protobuf");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_of(r)["code"], "bad_request");
  // Nothing half-created, and still serving.
  r = c.Get("/v1/jobs");
  ASSERT_TRUE(r && r->status == 200);
  EXPECT_EQ(json::parse(r->body)["jobs"].size(), 0u);
  r = f.http("").Get("/healthz");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(json::parse(r->body)["status"], "ok");
  json ok = wave_scene();
  ok["job"] = {{"name", "after errors"}, {"priority", 3}};
  json st = f.submit(ok);
  EXPECT_EQ(st["name"], "after errors");
  EXPECT_EQ(st["priority"], 3);
}

TEST(Coordinator, CorruptTileIs422AndRequeued) {
  Farm f;
  const std::string id = f.submit(wave_scene(32, 32, 32))["id"];  // one tile
  const std::string w = f.register_worker();
  wire::Lease l;
  ASSERT_EQ(f.lease(w, &l), 200);
  wire::TileResult r = synthetic_tile(l.task());
  r.set_checksum(r.checksum() ^ 1);
  wire::TileResultReply reply;
  std::string body;
  EXPECT_EQ(f.post_result(w, l, r, &reply, &body), 422);
  EXPECT_EQ(json::parse(body)["error"]["code"], "bad_tile");
  json st = f.status(id, true);
  EXPECT_EQ(st["tiles"][0]["state"], "queued");
  EXPECT_EQ(st["tiles"][0]["failures"], 1);
  EXPECT_EQ(st["tiles_done"], 0);
  // Wrong size, on the next lease of the same tile.
  wire::Lease l2;
  ASSERT_EQ(f.lease(w, &l2), 200);
  EXPECT_EQ(l2.task().tile_index(), 0);
  EXPECT_EQ(l2.attempt(), 2);
  r = synthetic_tile(l2.task());
  r.set_width(r.width() - 1);
  EXPECT_EQ(f.post_result(w, l2, r, &reply), 422);
  // The third lease delivers.
  wire::Lease l3;
  ASSERT_EQ(f.lease(w, &l3), 200);
  ASSERT_EQ(f.post_result(w, l3, synthetic_tile(l3.task()), &reply), 200);
  EXPECT_TRUE(reply.accepted());
  EXPECT_EQ(f.status(id)["state"], "done");
}

TEST(Coordinator, DuplicateResultIsIgnored) {
  Farm f;
  const std::string id = f.submit(wave_scene(32, 32, 32))["id"];
  const std::string w = f.register_worker();
  wire::Lease l;
  ASSERT_EQ(f.lease(w, &l), 200);
  wire::TileResultReply reply;
  ASSERT_EQ(f.post_result(w, l, synthetic_tile(l.task()), &reply), 200);
  EXPECT_TRUE(reply.accepted());
  wire::TileResult other = synthetic_tile(l.task());
  std::string px = other.pixels();
  px[0] ^= 0x40;
  other.set_pixels(px);
  other.set_checksum(job::checksum(px));
  ASSERT_EQ(f.post_result(w, l, other, &reply), 200);
  EXPECT_FALSE(reply.accepted());
  json st = f.status(id, true);
  EXPECT_EQ(st["tiles"][0]["results_received"], 2);
  EXPECT_EQ(st["tiles"][0]["results_accepted"], 1);
  // The first result stands.
  auto exr = f.client().Get("/v1/jobs/" + id + "/image.exr");
  ASSERT_TRUE(exr && exr->status == 200);
  EXPECT_EQ(read_exr_bytes(exr->body, f.dir).pixels[0], 0.0f);
}

TEST(Coordinator, ExpiredLeaseIsRequeuedAndItsLateResultStillCounts) {
  Farm f;
  const std::string id = f.submit(wave_scene(32, 32, 32))["id"];
  const std::string a = f.register_worker("a"), b = f.register_worker("b");
  wire::Lease la;
  ASSERT_EQ(f.lease(a, &la), 200);
  wire::HeartbeatReply hb;
  f.now += 20000;
  ASSERT_EQ(f.heartbeat(a, la.lease_id(), &hb), 200);
  EXPECT_FALSE(hb.cancel());
  EXPECT_EQ(hb.deadline_unix_ms(), f.now + 30000);
  f.now += 30001;
  EXPECT_EQ(f.coord->expire_leases(), 1);
  json st = f.status(id, true);
  EXPECT_EQ(st["tiles"][0]["state"], "queued");
  ASSERT_EQ(f.heartbeat(a, la.lease_id(), &hb), 200);
  EXPECT_TRUE(hb.cancel());
  wire::Lease lb;
  ASSERT_EQ(f.lease(b, &lb), 200);
  EXPECT_EQ(lb.task().tile_index(), 0);
  EXPECT_EQ(lb.attempt(), 2);
  // A's late result is valid work: accepted, and B's lease is told to stop.
  wire::TileResultReply reply;
  ASSERT_EQ(f.post_result(a, la, synthetic_tile(la.task()), &reply), 200);
  EXPECT_TRUE(reply.accepted());
  ASSERT_EQ(f.heartbeat(b, lb.lease_id(), &hb), 200);
  EXPECT_TRUE(hb.cancel());
  ASSERT_EQ(f.post_result(b, lb, synthetic_tile(lb.task()), &reply), 200);
  EXPECT_FALSE(reply.accepted());
  EXPECT_EQ(f.status(id)["state"], "done");
  auto m = f.http("").Get("/metrics");
  ASSERT_TRUE(m && m->status == 200);
  EXPECT_NE(m->body.find("relief_lease_expiries_total 1\n"), std::string::npos) << m->body;
  EXPECT_NE(m->body.find("relief_tiles_accepted_total 1\n"), std::string::npos);
  EXPECT_NE(m->body.find("relief_jobs{state=\"done\"} 1\n"), std::string::npos);
  EXPECT_NE(m->body.find("relief_workers_alive 2\n"), std::string::npos);
  EXPECT_NE(m->body.find("relief_tile_latency_seconds_count 1\n"), std::string::npos);
  EXPECT_NE(m->body.find("relief_coordinator_cpu_seconds_total "), std::string::npos);
}

TEST(Coordinator, WorkerOfAnotherProtocolVersionIsRefused) {
  Farm f;
  wire::WorkerRegistration reg;
  reg.set_protocol_version(wire::PROTOCOL_VERSION + 1);
  std::string body;
  wire::RegistrationReply reply;
  EXPECT_EQ(f.call("/v1/workers/register", reg, &reply, &body), 409);
  json e = json::parse(body)["error"];
  EXPECT_EQ(e["code"], "protocol_version");
  EXPECT_NE(e["message"].get<std::string>().find("version 3"), std::string::npos);
  EXPECT_NE(e["message"].get<std::string>().find("version 2"), std::string::npos);
  // An unknown worker is told so (it registers again).
  wire::Lease l;
  EXPECT_EQ(f.lease("wnobody", &l), 404);
}

TEST(Coordinator, CancelStopsLeases) {
  Farm f;
  const std::string id = f.submit(wave_scene(64, 48, 32))["id"];
  const std::string w = f.register_worker();
  wire::Lease l;
  ASSERT_EQ(f.lease(w, &l), 200);
  auto r = f.client().Delete("/v1/jobs/" + id);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  json st = json::parse(r->body);
  EXPECT_EQ(st["state"], "cancelled");
  EXPECT_EQ(st["tiles_queued"], 0);
  wire::HeartbeatReply hb;
  ASSERT_EQ(f.heartbeat(w, l.lease_id(), &hb), 200);
  EXPECT_TRUE(hb.cancel());
  wire::Lease l2;
  EXPECT_EQ(f.lease(w, &l2), 204);
  r = f.client().Delete("/v1/jobs/" + id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);
  EXPECT_EQ(error_of(r)["code"], "conflict");
}

TEST(Coordinator, StateSurvivesAReopenOnTheSameDataDir) {
  Farm f;
  const std::string id = f.submit(wave_scene(64, 48, 32))["id"];
  const std::string w = f.register_worker();
  wire::Lease done, inflight;
  ASSERT_EQ(f.lease(w, &done), 200);
  ASSERT_EQ(f.lease(w, &inflight), 200);
  wire::TileResultReply reply;
  ASSERT_EQ(f.post_result(w, done, synthetic_tile(done.task()), &reply), 200);

  f.close();
  f.open();
  json st = f.status(id);
  EXPECT_EQ(st["tiles_done"], 1);
  EXPECT_EQ(st["tiles_running"], 1);
  EXPECT_EQ(st["state"], "running");
  // The lease in flight is still valid: the worker may deliver it.
  wire::HeartbeatReply hb;
  ASSERT_EQ(f.heartbeat(w, inflight.lease_id(), &hb), 200);
  EXPECT_FALSE(hb.cancel());
  ASSERT_EQ(f.post_result(w, inflight, synthetic_tile(inflight.task()), &reply), 200);
  EXPECT_TRUE(reply.accepted());
  wire::Lease l;
  while (f.lease(w, &l) == 200) {
    ASSERT_EQ(f.post_result(w, l, synthetic_tile(l.task()), &reply), 200);
  }
  st = f.status(id, true);
  EXPECT_EQ(st["state"], "done");
  for (const json& t : st["tiles"]) {
    EXPECT_EQ(t["leases_granted"], 1) << t.dump();
    EXPECT_EQ(t["results_accepted"], 1);
  }
  // Reopened once more, the image is whole.
  f.close();
  f.open();
  auto exr = f.client().Get("/v1/jobs/" + id + "/image.exr");
  ASSERT_TRUE(exr && exr->status == 200);
  EXPECT_EQ(exr->get_header_value("X-Relief-Complete"), "true");
  image::Image img = read_exr_bytes(exr->body, f.dir);
  EXPECT_EQ(img.at(63, 47)[0], static_cast<float>(63 * 1000 + 47));
}

TEST(Coordinator, ASecondCoordinatorOnTheSameStoreIsRefused) {
  Farm f;
  Options o;
  o.data_dir = f.dir.string();
  EXPECT_THROW(Coordinator second(o), std::runtime_error);
  f.submit(wave_scene());  // the first one is unharmed
}

TEST(Coordinator, ExpiredLeasesAreRequeuedOnRestart) {
  Farm f;
  const std::string id = f.submit(wave_scene(32, 32, 32))["id"];
  const std::string w = f.register_worker();
  wire::Lease l;
  ASSERT_EQ(f.lease(w, &l), 200);
  f.close();
  f.now += 60000;
  f.open();
  json st = f.status(id, true);
  EXPECT_EQ(st["tiles"][0]["state"], "queued");
}

TEST(Coordinator, PriorityFirstThenSpatiallyCoherentRuns) {
  Farm f;
  json low = wave_scene(128, 32, 32);  // 4 x 1 tiles
  low["job"] = {{"priority", 0}};
  json high = wave_scene(256, 32, 32);  // 8 x 1
  high["job"] = {{"priority", 5}};
  const std::string lo = f.submit(low)["id"];
  const std::string hi = f.submit(high)["id"];
  const std::string a = f.register_worker("a"), b = f.register_worker("b");
  wire::Lease l;
  ASSERT_EQ(f.lease(a, &l), 200);
  EXPECT_EQ(l.task().job_id(), hi);
  EXPECT_EQ(l.task().tile_index(), 0);
  ASSERT_EQ(f.lease(a, &l), 200);
  EXPECT_EQ(l.task().tile_index(), 1);  // the neighbour of its last tile
  // B steals from the middle of what is left (tiles 2..7), away from A.
  ASSERT_EQ(f.lease(b, &l), 200);
  EXPECT_EQ(l.task().job_id(), hi);
  EXPECT_EQ(l.task().tile_index(), 5);
  ASSERT_EQ(f.lease(b, &l), 200);
  EXPECT_EQ(l.task().tile_index(), 6);
  ASSERT_EQ(f.lease(a, &l), 200);
  EXPECT_EQ(l.task().tile_index(), 2);
  std::set<int> rest;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(f.lease(b, &l), 200);
    EXPECT_EQ(l.task().job_id(), hi);
    rest.insert(l.task().tile_index());
  }
  EXPECT_EQ(rest, (std::set<int>{3, 4, 7}));
  // The high-priority job is all leased: the low one comes next.
  ASSERT_EQ(f.lease(a, &l), 200);
  EXPECT_EQ(l.task().job_id(), lo);
}

TEST(Coordinator, FailuresRetryBlocklistAndFailTheJob) {
  Farm f;
  const std::string id = f.submit(wave_scene(64, 32, 32))["id"];  // 2 tiles
  const std::string a = f.register_worker("a"), b = f.register_worker("b");
  wire::TileResultReply unused;
  auto fail = [&](const std::string& w, const wire::Lease& l) {
    wire::TileFailure tf;
    tf.set_worker_id(w);
    tf.set_message("out of memory");
    return f.call("/v1/leases/" + l.lease_id() + "/fail", tf, &unused);
  };
  wire::Lease l;
  // A fails tiles 0, 1 and 0 again: it is blocklisted for the job.
  for (int tile : {0, 1, 0}) {
    ASSERT_EQ(f.lease(a, &l), 200);
    ASSERT_EQ(l.task().tile_index(), tile);
    ASSERT_EQ(fail(a, l), 200);
  }
  EXPECT_EQ(f.lease(a, &l), 204);
  json st = f.status(id, true);
  EXPECT_EQ(st["state"], "running");
  EXPECT_EQ(st["tiles"][0]["failures"], 2);
  EXPECT_EQ(st["tiles"][0]["state"], "queued");
  // A release is no failure.
  ASSERT_EQ(f.lease(b, &l), 200);
  ASSERT_EQ(l.task().tile_index(), 0);
  wire::LeaseRelease rel;
  rel.set_worker_id(b);
  ASSERT_EQ(f.call("/v1/leases/" + l.lease_id() + "/release", rel, &unused), 200);
  EXPECT_EQ(f.status(id, true)["tiles"][0]["failures"], 2);
  // B fails tile 0: its third failure fails the job.
  ASSERT_EQ(f.lease(b, &l), 200);
  ASSERT_EQ(l.task().tile_index(), 0);
  ASSERT_EQ(fail(b, l), 200);
  st = f.status(id);
  EXPECT_EQ(st["state"], "failed");
  EXPECT_EQ(st["tiles_failed"], 1);
  EXPECT_NE(st["error"].get<std::string>().find("out of memory"), std::string::npos);
  EXPECT_EQ(f.lease(b, &l), 204);
}

TEST(Coordinator, DeregisterRequeuesTheWorkersLeases) {
  Farm f;
  const std::string id = f.submit(wave_scene(64, 32, 32))["id"];
  const std::string w = f.register_worker();
  wire::Lease l1, l2;
  ASSERT_EQ(f.lease(w, &l1), 200);
  ASSERT_EQ(f.lease(w, &l2), 200);
  EXPECT_EQ(f.status(id)["tiles_running"], 2);
  wire::LeaseRelease empty;
  wire::TileResultReply unused;
  ASSERT_EQ(f.call("/v1/workers/" + w + "/deregister", empty, &unused), 200);
  json st = f.status(id);
  EXPECT_EQ(st["tiles_running"], 0);
  EXPECT_EQ(st["tiles_queued"], 2);
  wire::Lease l;
  EXPECT_EQ(f.lease(w, &l), 404);
  EXPECT_EQ(f.call("/v1/workers/" + w + "/deregister", empty, &unused), 404);
  const std::string w2 = f.register_worker();
  EXPECT_EQ(f.lease(w2, &l), 200);
}

TEST(Coordinator, UnknownLeasesAndSpecs) {
  Farm f;
  const std::string w = f.register_worker();
  wire::HeartbeatReply hb;
  ASSERT_EQ(f.heartbeat(w, "lnothing", &hb), 200);
  EXPECT_TRUE(hb.cancel());
  wire::Lease fake;
  fake.set_lease_id("lnothing");
  wire::TileResultReply reply;
  std::string body;
  EXPECT_EQ(f.post_result(w, fake, wire::TileResult(), &reply, &body), 404);
  EXPECT_EQ(json::parse(body)["error"]["code"], "unknown_lease");
  auto r = f.worker().Get("/v1/workers/specs/" + std::string(64, 'a'));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_EQ(error_of(r)["code"], "not_found");
  wire::Lease l;
  EXPECT_EQ(f.lease(w, &l), 204);  // no jobs
}

// The state names are the store's on-disk format and the API's: pinned here.
TEST(CoordinatorStates, NamesAreTheStoredStringsAndParseBack) {
  EXPECT_EQ(to_string(JobState::kRunning), "running");
  EXPECT_EQ(to_string(TileState::kLeased), "leased");
  EXPECT_EQ(to_string(LeaseState::kLive), "live");
  EXPECT_EQ(to_string(WorkerState::kGone), "gone");
  for (JobState s : all_states<JobState>()) EXPECT_EQ(parse_state<JobState>(to_string(s)), s);
  for (TileState s : all_states<TileState>()) EXPECT_EQ(parse_state<TileState>(to_string(s)), s);
  for (LeaseState s : all_states<LeaseState>()) EXPECT_EQ(parse_state<LeaseState>(to_string(s)), s);
  for (WorkerState s : all_states<WorkerState>())
    EXPECT_EQ(parse_state<WorkerState>(to_string(s)), s);
  EXPECT_EQ(all_states<JobState>().size(), 5u);
  EXPECT_EQ(all_states<LeaseState>().size(), 6u);
  EXPECT_FALSE(parse_state<TileState>("running"));
  EXPECT_FALSE(parse_state<JobState>(""));
}

TEST(CoordinatorStore, RowsSurviveAReopen) {
  char tmpl[] = "/tmp/relief-store-test-XXXXXX";
  const fs::path dir = mkdtemp(tmpl);
  const std::string path = (dir / "relief.db").string();
  {
    Store s(path);
    Txn t = s.transaction();
    NewJob j;
    j.id = "jtest";
    j.name = "n";
    j.scene = "{}";
    j.content_hash = "h";
    j.width = 3;
    j.height = 2;
    j.tile = 2;
    j.created_ms = 7;
    s.insert_job(j);
    s.insert_tiles(j.id, job::tile_grid(3, 2, 2));
    s.mark_tile_leased(j.id, 1);
    t.commit();
  }
  Store s(path);
  const std::optional<JobRow> j = s.job("jtest");
  ASSERT_TRUE(j);
  EXPECT_EQ(j->state, JobState::kQueued);
  EXPECT_EQ(j->created_ms, 7);
  EXPECT_FALSE(j->started_ms);
  EXPECT_EQ(s.tile_states("jtest"),
            (std::vector<TileState>{TileState::kQueued, TileState::kLeased}));
  EXPECT_EQ(s.tile("jtest", 1)->attempts, 1);
  EXPECT_EQ(s.count_active_jobs(), 1);
  EXPECT_EQ(s.scene_by_hash("h"), "{}");
  EXPECT_FALSE(s.job_state("jnone"));
  fs::remove_all(dir);
}

// ----- frames and the dashboard (issue 17)

namespace {
/// wave_scene with 3 frames and a keyframed camera.
json frames_scene() {
  json j = wave_scene(64, 32, 32);  // 2 tiles per frame
  j["frames"] = {{"start", 10}, {"end", 14}, {"step", 2}};
  j["camera"]["eye"] = {{"keys", {{10, {0.5, -1.1, 1.3}}, {14, {0.9, -1.0, 1.2}}}}};
  return j;
}
}  // namespace

TEST(CoordinatorFrames, TilesCarryTheirFrameAndEachFrameAssemblesApart) {
  Farm f;
  json st = f.submit(frames_scene());
  const std::string id = st["id"];
  EXPECT_EQ(st["tiles_total"], 6);
  EXPECT_EQ(st["frames"], 3);
  EXPECT_EQ(st["frame_start"], 10);
  EXPECT_EQ(st["frame_step"], 2);
  EXPECT_EQ(st["owner"].get<std::string>().substr(0, 1), "c");
  const std::string w = f.register_worker();
  wire::Lease l;
  std::vector<int> frames;
  wire::TileResultReply reply;
  while (f.lease(w, &l) == 200) {
    ASSERT_TRUE(l.task().has_frame());
    frames.push_back(l.task().frame());
    wire::TileResult r = synthetic_tile(l.task());
    // Each frame's pixels differ, so a frame assembled from another's tiles shows.
    std::vector<float> px;
    ASSERT_TRUE(job::decode_floats(r.pixels(), px));
    for (float& v : px) v += static_cast<float>(l.task().frame());
    r.set_pixels(job::encode_floats(px.data(), px.size()));
    r.set_checksum(job::checksum(r.pixels()));
    r.mutable_stats()->set_range_evals(1000 + l.task().tile_index());
    r.mutable_stats()->set_time_s(0.5);
    ASSERT_EQ(f.post_result(w, l, r, &reply), 200);
  }
  // One worker walks the frames in order, a frame's tiles together.
  EXPECT_EQ(frames, (std::vector<int>{10, 10, 12, 12, 14, 14}));
  EXPECT_EQ(f.status(id)["state"], "done");
  for (int frame : {10, 12, 14}) {
    auto r = f.client().Get("/v1/jobs/" + id + "/frames/" + std::to_string(frame) + "/image.exr");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    image::Image img = read_exr_bytes(r->body, f.dir);
    ASSERT_EQ(img.width, 64);
    // Pixel (3, 2) channel 0: x * 1000 + y + frame.
    EXPECT_EQ(img.at(3, 2)[0], 3000.0f + 2 + frame) << frame;
  }
  auto missing = f.client().Get("/v1/jobs/" + id + "/frames/11/image.exr");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(error_of(missing)["code"], "not_found");
  // The job's image.exr is its first frame.
  auto first = f.client().Get("/v1/jobs/" + id + "/image.exr");
  ASSERT_TRUE(first && first->status == 200);
  EXPECT_EQ(read_exr_bytes(first->body, f.dir).at(3, 2)[0], 3012.0f);
  // The tile map: frame, rectangle, who rendered it and its statistics.
  auto tr = f.client().Get("/v1/jobs/" + id + "/tiles");
  ASSERT_TRUE(tr && tr->status == 200);
  json tiles = json::parse(tr->body)["tiles"];
  ASSERT_EQ(tiles.size(), 6u);
  EXPECT_EQ(tiles[5]["frame"], 14);
  EXPECT_EQ(tiles[5]["x0"], 32);
  EXPECT_EQ(tiles[5]["done_by"], w);
  EXPECT_EQ(tiles[5]["range_evals"], 1005);
  EXPECT_EQ(tiles[5]["time_s"], 0.5);
  // One frame's tiles alone (the dashboard's job page of a sequence).
  auto one = f.client().Get("/v1/jobs/" + id + "/tiles?frame=12");
  ASSERT_TRUE(one && one->status == 200);
  json twelve = json::parse(one->body)["tiles"];
  ASSERT_EQ(twelve.size(), 2u);
  EXPECT_EQ(twelve[0]["index"], 2);
  EXPECT_EQ(twelve[1]["frame"], 12);
  auto bad = f.client().Get("/v1/jobs/" + id + "/tiles?frame=x");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  // A job without frames has none to serve.
  const std::string plain = f.submit(wave_scene(32, 32, 32))["id"];
  auto none = f.client().Get("/v1/jobs/" + plain + "/frames/1/image.png");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 404);
}

TEST(CoordinatorFrames, AFrameWhoseKeyedValueIsInvalidIsRefusedAtSubmission) {
  Farm f;
  json j = frames_scene();
  // The scale passes through 0 at frame 12.
  j["objects"][0]["transform"] = {{"scale", {{"keys", {{10, {1, 1, 1}}, {14, {-1, 1, 1}}}}}}};
  json e = f.submit(j, 400)["error"];
  EXPECT_EQ(e["code"], "invalid_scene");
  EXPECT_NE(e["message"].get<std::string>().find("objects[0].transform.scale: must not be 0 (at "
                                                 "frame 12)"),
            std::string::npos)
      << e["message"];
}

TEST(CoordinatorDashboard, WorkersTileErrorsAndRetryOfAFailedJob) {
  Farm f;
  const std::string id = f.submit(wave_scene(32, 32, 32))["id"];  // 1 tile
  const std::string a = f.register_worker("alpha");
  wire::Lease l;
  ASSERT_EQ(f.lease(a, &l), 200);
  // The worker list shows the tile it holds.
  auto wr = f.client().Get("/v1/workers");
  ASSERT_TRUE(wr && wr->status == 200) << (wr ? wr->body : "");
  json workers = json::parse(wr->body)["workers"];
  ASSERT_EQ(workers.size(), 1u);
  EXPECT_EQ(workers[0]["name"], "alpha");
  EXPECT_EQ(workers[0]["state"], "alive");
  EXPECT_EQ(workers[0]["current"]["job"], id);
  EXPECT_EQ(workers[0]["current"]["tile"], 0);
  // The worker token does not list workers; no token neither.
  auto wt = f.worker().Get("/v1/workers");
  ASSERT_TRUE(wt);
  EXPECT_EQ(wt->status, 401);
  // Three failures fail the tile and the job; the tile keeps the reason.
  wire::TileResultReply unused;
  for (int i = 0; i < 3; ++i) {
    if (i > 0) {
      ASSERT_EQ(f.lease(a, &l), 200);
    }
    wire::TileFailure tf;
    tf.set_worker_id(a);
    tf.set_message("shader blew up");
    ASSERT_EQ(f.call("/v1/leases/" + l.lease_id() + "/fail", tf, &unused), 200);
  }
  EXPECT_EQ(f.status(id)["state"], "failed");
  json tiles = json::parse(f.client().Get("/v1/jobs/" + id + "/tiles")->body)["tiles"];
  const json& failed = tiles[0];
  EXPECT_EQ(failed["state"], "failed");
  EXPECT_NE(failed["last_error"].get<std::string>().find("shader blew up"), std::string::npos);
  workers = json::parse(f.client().Get("/v1/workers")->body)["workers"];
  EXPECT_EQ(workers[0]["failures"], 3);
  EXPECT_EQ(workers[0]["blocklisted_jobs"], 1);
  // Retry: the failed and cancelled tiles are queued again, the worker may
  // lease them again, and the job finishes.
  auto rr = f.client().Post("/v1/jobs/" + id + "/retry", "", "application/json");
  ASSERT_TRUE(rr);
  ASSERT_EQ(rr->status, 200) << rr->body;
  EXPECT_EQ(json::parse(rr->body)["tiles_queued"], 1);
  while (f.lease(a, &l) == 200)
    ASSERT_EQ(f.post_result(a, l, synthetic_tile(l.task()), &unused), 200);
  EXPECT_EQ(f.status(id)["state"], "done");
  // A done job cannot be retried.
  auto again = f.client().Post("/v1/jobs/" + id + "/retry", "", "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409);
  workers = json::parse(f.client().Get("/v1/workers")->body)["workers"];
  EXPECT_EQ(workers[0]["tiles_done"], 1);
}

TEST(CoordinatorDashboard, StaticFilesAreServedWithSecurityHeadersAndNoToken) {
  Farm f;
  for (const char* path : {"/", "/ui/index.html", "/ui/app.js", "/ui/style.css"}) {
    auto r = f.http("").Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 200) << path;
    EXPECT_FALSE(r->body.empty()) << path;
    EXPECT_EQ(r->get_header_value("X-Content-Type-Options"), "nosniff") << path;
    EXPECT_NE(r->get_header_value("Content-Security-Policy").find("script-src 'self'"),
              std::string::npos)
        << path;
    // The files carry no token.
    EXPECT_EQ(r->body.find(f.sopt.client_token), std::string::npos) << path;
  }
  EXPECT_EQ(f.http("").Get("/")->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(f.http("").Get("/ui/nothere.js")->status, 404);
  EXPECT_EQ(f.http("").Get("/ui/../server.cpp")->status, 404);
  // Data still needs the token.
  EXPECT_EQ(f.http("").Get("/v1/jobs")->status, 401);
}
