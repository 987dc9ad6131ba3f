# raster: clip -> fixed-point setup -> binning -> hierarchical z -> visibility -> shading.
file(GLOB RASTER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(raster STATIC ${RASTER_SOURCES})
target_link_libraries(raster PUBLIC core)
# No fused multiply-add contraction: the SIMD kernels must give the same bits on every
# target (AVX-512, AVX2, SSE4) as the scalar reference they are tested against.
target_compile_options(raster PRIVATE -ffp-contract=off)
