# relief_image: the rendered image (RGBA, depth, normal and cost per pixel)
# and its EXR and PNG writers. Small on purpose: the coordinator assembles and
# serves images without linking the renderer.
add_library(relief_image image.cpp)
add_library(relief::image ALIAS relief_image)
target_include_directories(relief_image PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(relief_image PRIVATE OpenImageIO::OpenImageIO relief::warnings)
