# raytrace: BVH build -> wide BVH -> packet/single traversal -> Whitted integrator,
# and the scalar double-precision reference renderer.
file(GLOB RAYTRACE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(raytrace STATIC ${RAYTRACE_SOURCES})
target_link_libraries(raytrace PUBLIC core)
