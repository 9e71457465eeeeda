# relief_proto: the scene format, the wire schema (relief.proto, generated C++
# in the build tree as proto/relief.pb.h), the job codecs, and a scene's
# shaders compiled as the renderer compiles them (scene_shaders.h).
find_package(Protobuf REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 of job specs (libssl-dev)

add_library(relief_proto scene.cpp scene_shaders.cpp job.cpp relief.proto)
add_library(relief::proto ALIAS relief_proto)
protobuf_generate(TARGET relief_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${PROJECT_BINARY_DIR}/proto)
target_include_directories(relief_proto PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
target_link_libraries(relief_proto PUBLIC protobuf::libprotobuf relief::shaders
                      PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto relief::warnings)
# Generated code is not ours to warn about.
set_source_files_properties(${PROJECT_BINARY_DIR}/proto/relief.pb.cc PROPERTIES COMPILE_OPTIONS "-w")

if(RELIEF_BUILD_TESTS)
  relief_add_test(scene_test SOURCES scene_test.cpp scene_shaders_test.cpp job_test.cpp
    LIBS relief::proto nlohmann_json::nlohmann_json LABELS scene)
  target_compile_definitions(scene_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# libFuzzer target for the scene and job parsers: clang only, -DRELIEF_FUZZ=ON
# (with -DRELIEF_SANITIZE=address,undefined for the libraries it links). The
# proto sources are instrumented for coverage; docs/scene-format.md has the
# run command.
if(RELIEF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RELIEF_FUZZ needs clang (CXX=clang++)")
  endif()
  set(RELIEF_SCENE_FUZZ_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                              -fno-sanitize-recover=undefined)
  target_compile_options(relief_proto PRIVATE -fsanitize=fuzzer-no-link ${RELIEF_SCENE_FUZZ_FLAGS})
  add_executable(scene_fuzz scene_fuzz.cpp)
  target_compile_options(scene_fuzz PRIVATE -fsanitize=fuzzer ${RELIEF_SCENE_FUZZ_FLAGS})
  target_link_options(scene_fuzz PRIVATE -fsanitize=fuzzer ${RELIEF_SCENE_FUZZ_FLAGS})
  target_link_libraries(scene_fuzz PRIVATE relief::proto relief::warnings)
  # Replays the seed corpus once (no mutation) as a quick regression check.
  add_test(NAME scene_fuzz_corpus COMMAND scene_fuzz -runs=0 ${PROJECT_SOURCE_DIR}/tests/fuzz/scene)
  set_tests_properties(scene_fuzz_corpus PROPERTIES LABELS "fuzz;scene" TIMEOUT 300)
endif()
