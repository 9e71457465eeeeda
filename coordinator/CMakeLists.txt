# relief_coordinator: HTTP API, scheduler, SQLite store, tile assembly
# (docs/http-api.md); relief-coordinator is a thin main.cpp over it. It links
# the image target and the scene's shader check, never the renderer (the test
# renders reference tiles with it).
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
# Debian's cpp-httplib is a compiled library: its pkg-config target carries
# the CPPHTTPLIB_*_SUPPORT macros it was built with (without them: crashes).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# The dashboard's static files, embedded at build time (no network, no tool
# beyond CMake): coordinator/ui/* becomes ui_files.cpp in the build tree.
set(RELIEF_UI_FILES ${CMAKE_CURRENT_SOURCE_DIR}/ui/index.html ${CMAKE_CURRENT_SOURCE_DIR}/ui/app.js
                    ${CMAKE_CURRENT_SOURCE_DIR}/ui/style.css)
string(REPLACE ";" "|" RELIEF_UI_FILES_ARG "${RELIEF_UI_FILES}")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/ui_files.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/ui_files.cpp
          -DFILES=${RELIEF_UI_FILES_ARG} -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${RELIEF_UI_FILES} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding the dashboard's files"
  VERBATIM)

add_library(relief_coordinator db.cpp store.cpp coordinator.cpp http_front.cpp server.cpp process.cpp
            blob_store.cpp ${CMAKE_CURRENT_BINARY_DIR}/ui_files.cpp)
add_library(relief::coordinator ALIAS relief_coordinator)
target_include_directories(relief_coordinator PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_coordinator PUBLIC relief::proto relief::image
                      PRIVATE SQLite::SQLite3 PkgConfig::HTTPLIB spdlog::spdlog
                              nlohmann_json::nlohmann_json Threads::Threads relief::warnings)

add_executable(relief-coordinator main.cpp)
target_link_libraries(relief-coordinator PRIVATE relief::coordinator CLI11::CLI11 spdlog::spdlog
                      relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(coordinator_test SOURCES coordinator_test.cpp crash_test.cpp blob_store_test.cpp
    LIBS relief::coordinator relief::render PkgConfig::HTTPLIB nlohmann_json::nlohmann_json OpenImageIO::OpenImageIO
    LABELS coordinator TIMEOUT 120)
  target_compile_definitions(coordinator_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             RELIEF_COORDINATOR_BIN="$<TARGET_FILE:relief-coordinator>")
  add_dependencies(coordinator_test relief-coordinator)
endif()
