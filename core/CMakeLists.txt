# core: math, camera, scene + loader, effects, framebuffer + image IO, scheduler,
# SIMD lighting kernels, image metrics, stats. Knows no backend.
# Sources are globbed so that parallel work on separate files needs no edits here.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(core STATIC ${CORE_SOURCES})
target_include_directories(core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(core PUBLIC tegel_flags glm::glm nlohmann_json::nlohmann_json TBB::tbb hwy::hwy
                           PRIVATE assimp::assimp PkgConfig::OIIO)
