// libFuzzer target for the shading-language front end: preprocessor, parser,
// checker, diagnostics and constant folding on arbitrary bytes. Built only
// with -DRELIEF_FUZZ=ON and clang; see docs/shading-language.md for the run
// command and tests/fuzz/lang/ for the seed corpus.
#include <cstddef>
#include <cstdint>

#include "shaders/lang/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  relief::lang::run_fuzz_input(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
