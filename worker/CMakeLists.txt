# relief_render: shapes, the direct intersector, and (with the renderer
# issue) the cache, Embree adapter, shading, film and the relief-worker
# daemon.
find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)

add_library(relief_render intersect.cpp cache.cpp analytic.cpp embree_scene.cpp render.cpp
            camera.cpp lights.cpp tessellate.cpp cell_surface.cpp texture.cpp mesh.cpp)
add_library(relief::render ALIAS relief_render)
target_include_directories(relief_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_render PUBLIC relief::shaders relief::proto relief::image
                      PRIVATE TBB::tbb embree OpenImageIO::OpenImageIO assimp::assimp relief::warnings)

if(RELIEF_BUILD_TESTS)
  relief_add_test(render_test SOURCES intersect_test.cpp cell_surface_test.cpp cache_test.cpp analytic_test.cpp scene_shaders_test.cpp render_test.cpp
    render_input_test.cpp render_err_test.cpp
    camera_test.cpp
    LIBS relief::render relief::proto OpenImageIO::OpenImageIO LABELS render)
  target_compile_definitions(render_test PRIVATE RELIEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  relief_add_test(mesh_test SOURCES mesh_test.cpp
    LIBS relief::render relief::proto LABELS render)
  relief_add_test(texture_file_test SOURCES texture_test.cpp
    LIBS relief::render relief::proto OpenImageIO::OpenImageIO LABELS render)
endif()
add_subdirectory(daemon)
