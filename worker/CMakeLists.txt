# relief_render: shapes, the direct intersector, and (with the renderer
# issue) the cache, Embree adapter, shading, film and the relief-worker
# daemon.
add_library(relief_render intersect.cpp)
add_library(relief::render ALIAS relief_render)
target_include_directories(relief_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_render PUBLIC relief::shaders PRIVATE relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(render_test SOURCES intersect_test.cpp scene_shaders_test.cpp
    LIBS relief::render relief::proto LABELS render)
  target_compile_definitions(render_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
