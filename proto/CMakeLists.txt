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
