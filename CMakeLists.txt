# relief: direct ray tracing of procedural displacement, as a render farm.
# Top level: options, dependencies shared by every folder, one add_subdirectory
# per folder (docs/architecture.md, "Folders and targets").
cmake_minimum_required(VERSION 3.25)
project(relief VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(RELIEF_BUILD_TESTS "Build the unit and end-to-end tests" ON)
option(RELIEF_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(RELIEF_WERROR "Treat warnings in relief's own code as errors" OFF)
option(RELIEF_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(RELIEF_SANITIZE "" CACHE STRING "Sanitizer build: address, undefined, address,undefined or thread")

# The one INTERFACE target that carries relief's warning flags. Every relief
# target links it PRIVATE; third-party headers are included as SYSTEM.
add_library(relief_warnings INTERFACE)
add_library(relief::warnings ALIAS relief_warnings)
target_compile_options(relief_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                 -Wnon-virtual-dtor -Wno-unused-parameter)
if(RELIEF_WERROR)
  target_compile_options(relief_warnings INTERFACE -Werror)
endif()

# Range arithmetic bounds rounding error per operation. A fused multiply-add
# contracted behind its back, or -ffast-math reassociation, would void that
# analysis, so both are forbidden project-wide (docs/range-arithmetic.md).
add_compile_options(-ffp-contract=off -fno-fast-math)

if(RELIEF_SANITIZE)
  add_compile_options(-fsanitize=${RELIEF_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${RELIEF_SANITIZE})
endif()

find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenImageIO REQUIRED)
# Debian's OpenImageIO target names /usr/include/opencv4, which exists only
# with libopencv-dev: drop include directories that do not exist.
get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
set(_oiio_keep "")
foreach(_d IN LISTS _oiio_inc)
  if(EXISTS "${_d}")
    list(APPEND _oiio_keep "${_d}")
  endif()
endforeach()
set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_keep}")


if(RELIEF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(cmake/ReliefTesting.cmake)
endif()
if(RELIEF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(image)
add_subdirectory(http)
add_subdirectory(proto)
add_subdirectory(shaders)
add_subdirectory(worker)
add_subdirectory(coordinator)
add_subdirectory(cli)
add_subdirectory(tests)
add_subdirectory(bench)
