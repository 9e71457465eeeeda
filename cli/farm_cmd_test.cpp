// relief submit|status|fetch|cancel without a coordinator: error rendering
// (shader errors with a caret), defaults from the environment, and a dead
// coordinator is an error message and exit 1, not a hang or a crash. The
// commands against a real coordinator are in tests/e2e.
#include "cli/farm_cmd.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

namespace relief::cli {
namespace {

TEST(FarmCmd, ShaderErrorsGetFileLineColumnAndACaret) {
  std::string scene = R"({"shaders":{"bad":{"source":"displacement bad() {\n  P += ;\n}\n"}}})";
  std::string body =
      R"({"error":{"code":"shader_syntax","message":"expected an expression","line":2,"column":8,"file":"bad"}})";
  std::string s = describe_error(400, body, scene);
  EXPECT_NE(s.find("bad:2:8: error: expected an expression"), std::string::npos) << s;
  EXPECT_NE(s.find("  P += ;\n         ^"), std::string::npos) << s;
  EXPECT_NE(s.find("shader_syntax"), std::string::npos) << s;
}

TEST(FarmCmd, SceneErrorsNameTheirPathAndOtherBodiesAreQuoted) {
  std::string s = describe_error(
      400, R"({"error":{"code":"invalid_scene","message":"must be > 0","path":"camera.width"}})",
      "");
  EXPECT_NE(s.find("invalid_scene: camera.width: must be > 0"), std::string::npos) << s;
  EXPECT_NE(describe_error(502, "bad gateway", "").find("HTTP 502: bad gateway"),
            std::string::npos);
}

TEST(FarmCmd, DefaultsComeFromTheEnvironment) {
  ::setenv("RELIEF_COORDINATOR", "http://example:1", 1);
  ::setenv("RELIEF_CLIENT_TOKEN", "tok", 1);
  auto f = resolve({});
  EXPECT_EQ(f.coordinator, "http://example:1");
  EXPECT_EQ(f.token, "tok");
  ::unsetenv("RELIEF_COORDINATOR");
  ::unsetenv("RELIEF_CLIENT_TOKEN");
  EXPECT_EQ(resolve({}).coordinator, "http://127.0.0.1:7878");
  FarmOptions explicit_opts;
  explicit_opts.coordinator = "http://h:2";
  EXPECT_EQ(resolve(explicit_opts).coordinator, "http://h:2");
}

TEST(FarmCmd, ADeadCoordinatorIsAnErrorNotAHang) {
  FarmOptions f;
  f.coordinator = "http://127.0.0.1:1";  // nothing listens on port 1
  std::ostringstream out, err;
  EXPECT_EQ(status_command(f, "", out, err), 1);
  EXPECT_NE(err.str().find("cannot reach the coordinator"), std::string::npos) << err.str();
  SubmitOptions s;
  s.scene = std::string(RELIEF_SOURCE_DIR) + "/scenes/wave.json";
  std::ostringstream out2, err2;
  EXPECT_EQ(submit_command(f, s, out2, err2), 1);
  EXPECT_NE(err2.str().find("cannot reach the coordinator"), std::string::npos) << err2.str();
}

}  // namespace
}  // namespace relief::cli
