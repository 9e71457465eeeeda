// relief::http against a real cpp-httplib server on loopback: methods,
// bearer tokens, bodies, error codes, downloads, and timeouts on a dead port.
#include "http/client.h"

#include <gtest/gtest.h>
#include <httplib.h>

#include <filesystem>
#include <fstream>
#include <thread>

namespace relief::http {
namespace {

struct Server {
  httplib::Server svr;
  std::thread th;
  int port = 0;
  Server() {
    svr.Post("/echo", [](const httplib::Request& q, httplib::Response& r) {
      r.set_header("X-Auth", q.get_header_value("Authorization"));
      r.set_content(q.body, q.get_header_value("Content-Type").c_str());
    });
    svr.Delete("/thing", [](const httplib::Request&, httplib::Response& r) { r.status = 204; });
    svr.Get("/err", [](const httplib::Request&, httplib::Response& r) {
      r.status = 409;
      r.set_content(R"({"error":{"code":"protocol_version","message":"v2 only"}})",
                    "application/json");
    });
    svr.Get("/file", [](const httplib::Request&, httplib::Response& r) {
      r.set_content(std::string(100000, 'x'), "application/octet-stream");
    });
    port = svr.bind_to_any_port("127.0.0.1");
    th = std::thread([this] { svr.listen_after_bind(); });
    // stop() before the accept loop runs is lost (httplib 0.11): wait for it.
    while (!svr.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~Server() {
    svr.stop();
    th.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port); }
};

TEST(HttpClient, PostsBodiesWithTokenAndContentType) {
  Server s;
  Client c(s.url() + "/", "sekrit");
  std::string bin("a\0b\xff", 4);
  auto r = c.post("/echo", bin, "application/x-protobuf");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, bin);
  EXPECT_EQ(r.header("x-auth"), "Bearer sekrit");
  EXPECT_EQ(r.header("content-type"), "application/x-protobuf");
  EXPECT_EQ(c.del("/thing").status, 204);
}

TEST(HttpClient, ErrorBodiesGiveCodeAndMessage) {
  Server s;
  Client c(s.url(), "");
  auto r = c.get("/err");
  EXPECT_EQ(r.status, 409);
  EXPECT_EQ(r.error_code(), "protocol_version");
  EXPECT_NE(r.error_message().find("v2 only"), std::string::npos);
  auto nf = c.get("/nope");
  EXPECT_EQ(nf.status, 404);
  EXPECT_EQ(nf.error_code(), "");
}

TEST(HttpClient, DownloadsWriteTheFileOnlyOnSuccess) {
  Server s;
  Client c(s.url(), "");
  auto dir = std::filesystem::temp_directory_path() / ("relief_http_" + std::to_string(s.port));
  std::filesystem::create_directories(dir);
  auto f = (dir / "f.bin").string();
  EXPECT_EQ(c.download("/file", f).status, 200);
  EXPECT_EQ(std::filesystem::file_size(f), 100000u);
  auto g = (dir / "g.bin").string();
  EXPECT_EQ(c.download("/err", g).status, 409);
  EXPECT_FALSE(std::filesystem::exists(g));
  EXPECT_FALSE(std::filesystem::exists(g + ".part"));
  std::filesystem::remove_all(dir);
}

TEST(HttpClient, ADeadPortIsATransportFailureNotAnException) {
  int port;
  {
    Server s;
    port = s.port;
  }
  Client c("http://127.0.0.1:" + std::to_string(port), "");
  auto r = c.get("/healthz", 2000);
  EXPECT_TRUE(r.transport_failed());
  EXPECT_FALSE(r.error.empty());
}

}  // namespace
}  // namespace relief::http
