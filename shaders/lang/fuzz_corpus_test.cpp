// Replays the fuzz seed corpus (tests/fuzz/lang) through the same driver as
// the libFuzzer target, so inputs that once crashed keep being run in ordinary
// builds. The test reads files; the compiler under test does not.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "shaders/lang/fuzz_input.h"

namespace relief::lang {
namespace {

TEST(FuzzCorpus, ReplaysEverySeed) {
  std::filesystem::path dir = std::filesystem::path(RELIEF_SOURCE_DIR) / "tests/fuzz/lang";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    SCOPED_TRACE(entry.path().filename().string());
    run_fuzz_input(text.str());  // aborts on a broken invariant
    ++count;
  }
  EXPECT_GE(count, 15);
}

TEST(FuzzCorpus, StockSeedsCompile) {
  // The stock copies in the corpus still check (they are seeds, not the
  // library; shaders/lib is the source of truth).
  for (const auto& [name, text] : stock_shaders()) {
    Diagnostics diags;
    EXPECT_TRUE(compile_frontend(name, text, stock_library(), diags)) << diags.to_string();
  }
}

TEST(FuzzCorpus, JobFilesFromTheInput) {
  // "//@file" sections become includable files.
  run_fuzz_input(
      "#include \"x.h\"\ndisplacement d() { P += k() * N; }\n//@file x.h\n"
      "float k() { return 1; }\n");
  Diagnostics diags;
  VirtualFiles files = {{"x.h", "float k() { return 1; }\n"}};
  EXPECT_TRUE(compile_frontend("t.sl", "#include \"x.h\"\ndisplacement d() { P += k() * N; }",
                               files, diags));
}

}  // namespace
}  // namespace relief::lang
