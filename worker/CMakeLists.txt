# relief_render: shapes, intersector, cache, Embree adapter, shading, film, and
# the relief-worker daemon. So far only the generic base surfaces exist
# (shape.h, header-only); the renderer issue turns this into the library.
add_library(relief_render INTERFACE)
add_library(relief::render ALIAS relief_render)
target_include_directories(relief_render INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_render INTERFACE relief::shaders)
