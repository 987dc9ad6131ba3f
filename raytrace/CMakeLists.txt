# raytrace: BVH build -> wide BVH -> packet/single traversal -> Whitted integrator,
# and the scalar double-precision reference renderer.
file(GLOB RAYTRACE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(raytrace STATIC ${RAYTRACE_SOURCES})
target_link_libraries(raytrace PUBLIC core)
# The packet and single-ray paths must compute bit-identical hit distances (images may not
# depend on tile size or packet composition): no fused multiply-add contraction, which GCC
# applies in C++ by default inside FMA-capable Highway targets but not in baseline code. Set
# for the whole target, so that a new file cannot silently lose it.
target_compile_options(raytrace PRIVATE -ffp-contract=off)
