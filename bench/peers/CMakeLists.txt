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

# Optional peer comparison: POV-Ray 3.7 (Debian: povray), run as a separate program.
find_program(POVRAY_EXECUTABLE povray)
if(POVRAY_EXECUTABLE)
  add_executable(bench_povray_compare povray_compare.cpp)
  target_link_libraries(bench_povray_compare PRIVATE app)
  target_compile_definitions(bench_povray_compare PRIVATE TEGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                             TEGEL_POVRAY="${POVRAY_EXECUTABLE}")
  message(STATUS "POV-Ray comparison (bench_povray_compare): enabled (${POVRAY_EXECUTABLE})")
else()
  message(STATUS "POV-Ray comparison: povray not found, skipped")
endif()
