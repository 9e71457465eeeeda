// libFuzzer target for the scene and job parsers: the JSON pre-scan
// (scene::check_json), the scene loader and validator (scene::parse_scene),
// the job codec that inlines and canonicalizes a scene (job::inline_scene),
// and, for scenes that load, the shader check the coordinator runs at
// submission (scene::check_shaders: kinds, parameters, the probe). Built
// only with -DRELIEF_FUZZ=ON and clang; docs/scene-format.md has the run
// command, tests/fuzz/scene/ the seed corpus. Invariants checked beyond "no
// crash": a scene that loads has no errors and its canonical form loads
// again to the same text.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "proto/job.h"
#include "proto/scene.h"
#include "proto/scene_shaders.h"

namespace {

/// Inputs past this many bytes are cut: the parsers are linear, and long
/// inputs only slow the fuzzer down.
constexpr std::size_t kMaxInputBytes = 1 << 16;

void fuzz_one(const std::string& text) {
  using namespace relief;
  std::vector<scene::Error> errors;
  const bool json_ok = scene::check_json(text, errors);
  errors.clear();
  auto s = scene::parse_scene(text, "", errors);
  if (s.has_value() != errors.empty()) std::abort();
  if (s && !json_ok) std::abort();  // what loads passed the pre-scan
  std::vector<scene::Error> job_errors;
  auto canonical = job::inline_scene(text, "", job_errors);
  if (canonical) {
    std::vector<scene::Error> again;
    auto twice = job::inline_scene(*canonical, "", again);
    if (!twice || *twice != *canonical) std::abort();  // canonical form is a fixed point
  }
  if (s) scene::check_shaders(*s);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > kMaxInputBytes) size = kMaxInputBytes;
  fuzz_one(std::string(reinterpret_cast<const char*>(data), size));
  return 0;
}
