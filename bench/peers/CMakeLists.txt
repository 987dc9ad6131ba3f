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

# Optional peer comparison: Tachyon 0.99 (Debian: tachyon-bin-nox), run as a separate program
# on Tachyon's own .dat scenes (converted to tegel scenes). A ctest check renders a small
# .dat scene of the subset with both and requires the images to agree.
find_program(TACHYON_EXECUTABLE NAMES tachyon-nox tachyon)
if(TACHYON_EXECUTABLE)
  add_executable(bench_tachyon_compare tachyon_compare.cpp)
  target_link_libraries(bench_tachyon_compare PRIVATE app)
  target_compile_definitions(bench_tachyon_compare PRIVATE TEGEL_TACHYON="${TACHYON_EXECUTABLE}")
  message(STATUS "Tachyon comparison (bench_tachyon_compare): enabled (${TACHYON_EXECUTABLE})")
else()
  message(STATUS "Tachyon comparison: tachyon not found, skipped")
endif()
if(TACHYON_EXECUTABLE AND TEGEL_BUILD_TESTS)
  # the images agree (PSNR at least 40 dB on a small scene of the subset), and a file
  # outside the subset is refused with its place named (exit 2)
  add_test(NAME tachyon_compare_images_agree
           COMMAND bench_tachyon_compare --reps 1 --size 192 --min-psnr 40
                   ${CMAKE_SOURCE_DIR}/tests/data/tachyon/mini.dat)
  add_test(NAME tachyon_compare_refuses_outside_subset
           COMMAND sh -c "out=$($1 --reps 1 --size 16 \"$2\" 2>&1); rc=$?; echo \"$out\"; test $rc -eq 2 && echo \"$out\" | grep -q \"bad_keyword.dat:10: 'CONE' is outside the subset\""
                   sh $<TARGET_FILE:bench_tachyon_compare> ${CMAKE_SOURCE_DIR}/tests/data/tachyon/bad_keyword.dat)
  set_tests_properties(tachyon_compare_images_agree PROPERTIES LABELS image TIMEOUT 300)
  set_tests_properties(tachyon_compare_refuses_outside_subset PROPERTIES LABELS image TIMEOUT 60)
endif()
