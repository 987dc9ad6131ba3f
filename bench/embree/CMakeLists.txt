# Optional peer comparison against Embree 3 (Debian's libembree-dev): built only when the
# package is installed; the project's setup does not need it.
find_package(embree 3 CONFIG QUIET)
if(embree_FOUND)
  add_executable(bench_embree bench_embree.cpp)
  target_link_libraries(bench_embree PRIVATE app embree)
  target_compile_definitions(bench_embree PRIVATE TEGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  message(STATUS "Embree ${embree_VERSION} found: building bench_embree")
endif()
