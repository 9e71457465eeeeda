# The relief user CLI: relief_cli holds the commands, main.cpp only parses.
add_library(relief_cli shader_cmd.cpp render_cmd.cpp farm_cmd.cpp)
add_library(relief::cli ALIAS relief_cli)
target_include_directories(relief_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_cli PUBLIC relief::shaders relief::render
                      PRIVATE relief::http nlohmann_json::nlohmann_json relief::warnings)

add_executable(relief main.cpp)
target_link_libraries(relief PRIVATE relief::cli CLI11::CLI11 relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(cli_test SOURCES shader_cmd_test.cpp farm_cmd_test.cpp
    LIBS relief::cli nlohmann_json::nlohmann_json LABELS cli)
  target_compile_definitions(cli_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
