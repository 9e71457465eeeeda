# relief_shaders: range arithmetic (range/), the shading-language front end
# (lang/), the tape and its evaluators (tape/), and the stock shader library
# (lib/*.sl, lib/*.h).

# The stock library is embedded as a generated source (no filesystem access at
# run time).
file(GLOB RELIEF_STOCK_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/*.h)
file(GLOB RELIEF_STOCK_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/*.sl)
set(RELIEF_STOCK_CPP ${CMAKE_CURRENT_BINARY_DIR}/stock_library.cpp)
add_custom_command(
  OUTPUT ${RELIEF_STOCK_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${RELIEF_STOCK_CPP} "-DHEADERS=${RELIEF_STOCK_HEADERS}"
          "-DSHADERS=${RELIEF_STOCK_SHADERS}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedShaderLibrary.cmake
  DEPENDS ${RELIEF_STOCK_HEADERS} ${RELIEF_STOCK_SHADERS}
          ${PROJECT_SOURCE_DIR}/cmake/EmbedShaderLibrary.cmake
  COMMENT "Embedding the stock shader library"
  VERBATIM)

set(RELIEF_LANG_SOURCES
  lang/ast.cpp
  lang/builtins.cpp
  lang/checker.cpp
  lang/const_eval.cpp
  lang/diagnostics.cpp
  lang/frontend.cpp
  lang/globals.cpp
  lang/lexer.cpp
  lang/parser.cpp
  lang/preprocessor.cpp
  lang/source.cpp
  lang/types.cpp
  lang/verifier.cpp
)

add_library(relief_shaders
  range/interval.cpp
  range/linear_approx.cpp
  range/noise_core.cpp
  range/transform.cpp
  range/texture_bounds.cpp
  tape/tape.cpp
  tape/eval.cpp
  compile/compile.cpp
  compile/lower_builtins.cpp
  compile/lower_derivative.cpp
  compile/lower_lighting.cpp
  compile/lower_noise.cpp
  compile/lower_texture.cpp
  ${RELIEF_LANG_SOURCES}
  ${RELIEF_STOCK_CPP}
)
add_library(relief::shaders ALIAS relief_shaders)
target_include_directories(relief_shaders PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(relief_shaders PRIVATE relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(range_test
    SOURCES range/interval_test.cpp range/affine_test.cpp range/containment_test.cpp
            range/noise_test.cpp range/dual_test.cpp range/fp_test.cpp
    LIBS relief::shaders LABELS range)
  # Replaces the global operator new, so it is a binary of its own.
  relief_add_test(range_alloc_test SOURCES range/alloc_test.cpp LIBS relief::shaders
    LABELS range)
  relief_add_test(tape_test SOURCES tape/tape_test.cpp LIBS relief::shaders LABELS tape)
  relief_add_test(texture_test SOURCES range/texture_bounds_test.cpp compile/lower_texture_test.cpp
    LIBS relief::shaders relief::render LABELS range)
  relief_add_test(noise_core_test SOURCES range/noise_core_test.cpp LIBS relief::shaders
    LABELS range)
  relief_add_test(compile_test SOURCES compile/compile_test.cpp compile/tape_golden_test.cpp
    compile/arrays_test.cpp
    LIBS relief::shaders relief::render LABELS compile)
  target_compile_definitions(compile_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  relief_add_test(rsl_corpus_test SOURCES compile/corpus_test.cpp
    LIBS relief::shaders relief::render LABELS compile)
  target_compile_definitions(rsl_corpus_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  relief_add_test(lang_test
    SOURCES lang/lexer_test.cpp lang/preprocessor_test.cpp lang/parser_test.cpp
            lang/checker_test.cpp lang/diagnostics_test.cpp lang/builtins_test.cpp
            lang/stock_shaders_test.cpp lang/limits_test.cpp lang/fuzz_corpus_test.cpp
    LIBS relief::shaders LABELS lang)
  target_compile_definitions(lang_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# libFuzzer target for the whole front end: clang only, -DRELIEF_FUZZ=ON.
if(RELIEF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RELIEF_FUZZ needs clang (CXX=clang++)")
  endif()
  set(RELIEF_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer
                        -fno-sanitize-recover=undefined)
  # The fuzzer links its own copy of the front end, instrumented for coverage.
  add_executable(lang_fuzz lang/lang_fuzz.cpp ${RELIEF_LANG_SOURCES} ${RELIEF_STOCK_CPP})
  target_include_directories(lang_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_compile_options(lang_fuzz PRIVATE ${RELIEF_FUZZ_FLAGS})
  target_link_options(lang_fuzz PRIVATE ${RELIEF_FUZZ_FLAGS})
  target_link_libraries(lang_fuzz PRIVATE relief::warnings)
  # The whole compiler and evaluator, with a soundness oracle.
  add_executable(compile_fuzz compile/compile_fuzz.cpp range/interval.cpp range/linear_approx.cpp
                 range/noise_core.cpp range/transform.cpp range/texture_bounds.cpp tape/tape.cpp tape/eval.cpp
                 compile/compile.cpp compile/lower_builtins.cpp compile/lower_derivative.cpp
                 compile/lower_lighting.cpp
                 compile/lower_noise.cpp compile/lower_texture.cpp
                 ${RELIEF_LANG_SOURCES} ${RELIEF_STOCK_CPP})
  target_include_directories(compile_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_compile_options(compile_fuzz PRIVATE ${RELIEF_FUZZ_FLAGS})
  target_link_options(compile_fuzz PRIVATE ${RELIEF_FUZZ_FLAGS})
  # Replays the seed corpus once (no mutation) as a quick regression check.
  add_test(NAME lang_fuzz_corpus
           COMMAND lang_fuzz -runs=0 ${PROJECT_SOURCE_DIR}/tests/fuzz/lang)
  set_tests_properties(lang_fuzz_corpus PROPERTIES LABELS "fuzz;lang" TIMEOUT 300)
endif()
