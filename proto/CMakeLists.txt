# relief_proto: the scene format (and, with the farm issue, the wire schema
# and job codecs).
add_library(relief_proto scene.cpp)
add_library(relief::proto ALIAS relief_proto)
target_include_directories(relief_proto PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_proto PRIVATE nlohmann_json::nlohmann_json relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(scene_test SOURCES scene_test.cpp LIBS relief::proto LABELS scene)
  target_compile_definitions(scene_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
if(RELIEF_BUILD_TESTS)
  target_link_libraries(scene_test PRIVATE nlohmann_json::nlohmann_json)
endif()
