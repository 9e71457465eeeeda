# Benchmarks (not tests). Each writes its table under docs/results/.

# The terrain scene's textures (scenes/terrain.json): the e2e tests build
# them too, so this tool is built with the tests as well.
if(RELIEF_BUILD_TESTS OR RELIEF_BUILD_BENCH)
  add_executable(terrain_gen terrain_gen.cpp)
  target_link_libraries(terrain_gen PRIVATE OpenImageIO::OpenImageIO relief::warnings)
endif()

if(NOT RELIEF_BUILD_BENCH)
  return()
endif()

add_executable(range_bench range_bench.cpp)
target_link_libraries(range_bench PRIVATE relief::shaders benchmark::benchmark relief::warnings)
target_include_directories(range_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(range_bench PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(shading_bench shading_bench.cpp)
target_link_libraries(shading_bench PRIVATE relief::shaders relief::render benchmark::benchmark
                      relief::warnings)
target_compile_definitions(shading_bench PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(exr_compare exr_compare.cpp)
target_link_libraries(exr_compare PRIVATE OpenImageIO::OpenImageIO relief::render relief::warnings)

add_executable(dce_bench dce_bench.cpp)
target_link_libraries(dce_bench PRIVATE relief::shaders relief::render relief::warnings)
target_compile_definitions(dce_bench PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
