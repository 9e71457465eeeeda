# End-to-end and golden tests (real processes on loopback), and the stress
# cases. Unit tests live beside their code as *_test.cpp.
add_subdirectory(e2e)
add_subdirectory(deploy)
add_subdirectory(stress)
add_subdirectory(rsl-corpus)

# Formatting: fails when a source file differs from clang-format's output.
find_program(RELIEF_CLANG_FORMAT NAMES clang-format clang-format-14)
if(RELIEF_BUILD_TESTS AND RELIEF_CLANG_FORMAT)
  add_test(NAME format_check
           COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${RELIEF_CLANG_FORMAT}
                   -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/FormatCheck.cmake)
  set_tests_properties(format_check PROPERTIES LABELS "style" TIMEOUT 300)
endif()
