# Stiff and extreme cases (scenes/stress/): the fast subset, label `stress`.
if(RELIEF_BUILD_TESTS)
  relief_add_test(stress_test SOURCES stress_test.cpp LIBS relief::render relief::proto LABELS stress)
  target_compile_definitions(stress_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
