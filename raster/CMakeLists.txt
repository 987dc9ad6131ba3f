# raster: clip -> fixed-point setup -> binning -> hierarchical z -> visibility -> shading.
file(GLOB RASTER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(raster STATIC ${RASTER_SOURCES})
target_link_libraries(raster PUBLIC core)
