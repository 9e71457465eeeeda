# The RSL corpus's render check: every shader that compiles renders on a plane
# and on a sphere with no NaN, and its coverage matches a fine tessellation's.
add_executable(coverage_diff coverage_diff.cpp)
target_link_libraries(coverage_diff PRIVATE OpenImageIO::OpenImageIO relief::warnings)

if(RELIEF_BUILD_TESTS)
  find_program(RELIEF_CORPUS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT RELIEF_CORPUS_PYTHON)
    find_program(RELIEF_CORPUS_PYTHON NAMES python3)
  endif()
  add_test(NAME rsl_corpus_render
           COMMAND ${RELIEF_CORPUS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/render_check.py
                   --bin ${CMAKE_BINARY_DIR}/bin --work ${CMAKE_CURRENT_BINARY_DIR}/work)
  set_tests_properties(rsl_corpus_render PROPERTIES LABELS "corpus" TIMEOUT 900)
endif()
