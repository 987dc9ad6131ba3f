# app: backend factory and the subcommands (render, bench, sweep, compare), shared by the
# tegel program, the tests and the benchmarks. main.cpp stays thin.
file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(app STATIC ${APP_SOURCES})
target_link_libraries(app PUBLIC core raster raytrace CLI11::CLI11)
if(TEGEL_MPI)
  target_link_libraries(app PUBLIC MPI::MPI_CXX)
  target_compile_definitions(app PUBLIC TEGEL_HAVE_MPI=1)
endif()
add_executable(tegel main.cpp)
target_link_libraries(tegel PRIVATE app)
set_target_properties(tegel PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
