// Size and safety limits of the front end. Shader source comes from users over
// the network, so every resource the compiler spends is bounded: a hostile
// input gets an error, never a crash, a hang or unbounded memory.
#pragma once

#include <cstddef>

namespace relief::lang {

struct Limits {
  std::size_t max_source_bytes = 1u << 20;  ///< per file
  std::size_t max_total_bytes = 4u << 20;   ///< the main file and all includes together
  std::size_t max_tokens = 1u << 18;        ///< after preprocessing and macro expansion
  int max_nesting = 200;                    ///< parser recursion depth (parens, blocks, operators)
  int max_expr_depth = 1000;  ///< depth of any expression tree (long a+b+c+... chains)
  int max_include_depth = 16;
  int max_include_files = 256;     ///< #include directives followed, in total
  int max_macro_depth = 64;        ///< nested macro expansion
  int max_conditional_depth = 64;  ///< nested #ifdef
};

}  // namespace relief::lang
