# relief-worker: the farm daemon (relief_worker_daemon, a thin main.cpp). It
# talks to the coordinator through relief::http (http/).
find_package(PkgConfig REQUIRED)
find_package(spdlog REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_library(relief_worker_daemon worker.cpp health.cpp blob_cache.cpp)
add_library(relief::worker_daemon ALIAS relief_worker_daemon)
target_include_directories(relief_worker_daemon PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(relief_worker_daemon PRIVATE RELIEF_VERSION="${PROJECT_VERSION}")
target_link_libraries(relief_worker_daemon PUBLIC relief::http relief::render relief::proto
                      PRIVATE spdlog::spdlog PkgConfig::HTTPLIB relief::warnings)

add_executable(relief-worker main.cpp)
target_link_libraries(relief-worker PRIVATE relief::worker_daemon CLI11::CLI11 spdlog::spdlog
                      relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(worker_daemon_test SOURCES worker_test.cpp blob_cache_test.cpp
    LIBS relief::worker_daemon relief::http relief::proto PkgConfig::HTTPLIB
         nlohmann_json::nlohmann_json LABELS farm)
  target_compile_definitions(worker_daemon_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
