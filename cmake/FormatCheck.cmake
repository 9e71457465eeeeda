# Runs clang-format --dry-run --Werror over the project's C++ sources.
file(GLOB_RECURSE sources
  ${ROOT}/shaders/*.h ${ROOT}/shaders/*.cpp ${ROOT}/bench/*.cpp ${ROOT}/worker/*.cpp
  ${ROOT}/worker/*.h ${ROOT}/coordinator/*.cpp ${ROOT}/coordinator/*.h ${ROOT}/cli/*.cpp
  ${ROOT}/cli/*.h ${ROOT}/proto/*.cpp ${ROOT}/proto/*.h ${ROOT}/tests/*.cpp ${ROOT}/image/*.cpp
  ${ROOT}/image/*.h ${ROOT}/http/*.cpp ${ROOT}/http/*.h)
# shaders/lib holds shading-language sources, not C++.
list(FILTER sources EXCLUDE REGEX "/shaders/lib/")
execute_process(COMMAND ${CLANG_FORMAT} --dry-run --Werror ${sources}
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "clang-format differences (run clang-format -i on these):\n${err}")
endif()
list(LENGTH sources n)
message(STATUS "format_check: ${n} files match clang-format")
