# relief_shaders: range arithmetic (range/), the shading-language compiler and
# its evaluators, and the stock shader library (lib/*.sl).
add_library(relief_shaders
  range/interval.cpp
  range/linear_approx.cpp
  range/noise_core.cpp
  tape/tape.cpp
  tape/eval.cpp
)
add_library(relief::shaders ALIAS relief_shaders)
target_include_directories(relief_shaders PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(relief_shaders PRIVATE relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(range_test
    SOURCES range/interval_test.cpp range/affine_test.cpp range/containment_test.cpp
            range/noise_test.cpp range/dual_test.cpp
    LIBS relief::shaders LABELS range)
  relief_add_test(tape_test SOURCES tape/tape_test.cpp LIBS relief::shaders LABELS tape)
  relief_add_test(noise_core_test SOURCES range/noise_core_test.cpp LIBS relief::shaders
    LABELS range)
  # Replaces the global operator new, so it is a binary of its own.
  relief_add_test(range_alloc_test SOURCES range/alloc_test.cpp LIBS relief::shaders
    LABELS range)
endif()
