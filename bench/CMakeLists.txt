# Google Benchmark suites: one executable per bench/bench_*.cpp. Peer comparisons
# (llvmpipe via OSMesa, Embree) are built only when their Debian packages are installed.
find_package(benchmark CONFIG REQUIRED)
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE app benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE TEGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/peers/CMakeLists.txt)
  add_subdirectory(peers)
endif()
