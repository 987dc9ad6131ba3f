# Optional peer comparison: Mesa's llvmpipe through OSMesa (Debian: libosmesa6-dev).
# Built only when the package is installed; the project's setup does not need it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA IMPORTED_TARGET osmesa)
if(OSMESA_FOUND)
  add_executable(bench_llvmpipe_compare llvmpipe_compare.cpp)
  target_link_libraries(bench_llvmpipe_compare PRIVATE app PkgConfig::OSMESA)
  target_compile_definitions(bench_llvmpipe_compare PRIVATE TEGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  message(STATUS "llvmpipe comparison (bench_llvmpipe_compare): enabled")
else()
  message(STATUS "llvmpipe comparison: libosmesa6-dev not found, skipped")
endif()
