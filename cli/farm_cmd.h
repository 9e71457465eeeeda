// `relief submit|status|fetch|cancel`: the farm's client commands, over the
// coordinator's JSON API (docs/http-api.md) with relief::http (libcurl).
#pragma once

#include <iosfwd>
#include <optional>
#include <string>

namespace relief::cli {

struct FarmOptions {
  std::string coordinator;  ///< empty: env RELIEF_COORDINATOR or http://127.0.0.1:7878
  std::string token;        ///< empty: env RELIEF_CLIENT_TOKEN
  bool quiet = false;
  bool json = false;    ///< status: print the coordinator's JSON
  double poll_s = 0.5;  ///< --wait: seconds between status polls
};

struct SubmitOptions {
  std::string scene, out, png, name;
  std::optional<int> priority;
  bool wait = false;
};

/// A frame's file of a sequence: "out/image.exr", 7 -> "out/image.0007.exr"
/// (at least 4 digits; no extension: the number is appended).
std::string frame_path(const std::string& path, int frame);

/// The coordinator URL and token after defaults from the environment.
FarmOptions resolve(FarmOptions o);

int submit_command(const FarmOptions& f, const SubmitOptions& o, std::ostream& out,
                   std::ostream& err);
/// One job's status, or a table of every job when `job` is empty.
int status_command(const FarmOptions& f, const std::string& job, std::ostream& out,
                   std::ostream& err);
int fetch_command(const FarmOptions& f, const std::string& job, const std::string& exr,
                  const std::string& png, std::ostream& out, std::ostream& err);
int cancel_command(const FarmOptions& f, const std::string& job, std::ostream& out,
                   std::ostream& err);

/// An error reply as a user reads it: shader errors as file:line:column with
/// the source line and a caret (from `scene_json`'s inline sources when the
/// coordinator sends no rendered text), scene errors with their JSON path.
std::string describe_error(long status, const std::string& body, const std::string& scene_json);

}  // namespace relief::cli
