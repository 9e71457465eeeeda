# relief_http: the blocking libcurl client the relief-worker daemon and the
# relief CLI's farm commands talk to the coordinator with.
find_package(CURL REQUIRED)

add_library(relief_http client.cpp)
add_library(relief::http ALIAS relief_http)
target_include_directories(relief_http PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_http PRIVATE CURL::libcurl nlohmann_json::nlohmann_json
                      relief::warnings)

if(RELIEF_BUILD_TESTS)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  relief_add_test(http_test SOURCES client_test.cpp
    LIBS relief::http PkgConfig::HTTPLIB LABELS farm)
endif()
