# raytrace: BVH build -> wide BVH -> packet/single traversal -> Whitted integrator,
# and the scalar double-precision reference renderer.
file(GLOB RAYTRACE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(raytrace STATIC ${RAYTRACE_SOURCES})
target_link_libraries(raytrace PUBLIC core)
# The packet and single-ray paths must compute bit-identical hit distances (images may not
# depend on tile size or packet composition): no fused multiply-add contraction, which GCC
# applies in C++ by default inside FMA-capable Highway targets but not in baseline code.
file(GLOB RAY_FAST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bvh*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/traverse*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/ray_*.cpp)
set_source_files_properties(${RAY_FAST_SOURCES} PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
