# One GoogleTest executable per tests/test_*.cpp (and tests/hard_cases/test_*.cpp).
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/hard_cases/test_*.cpp)

# ctest labels (README "Tests"). Every test gets exactly one:
#   unit   in-process checks of one component or of the Renderer; `ctest -L unit` is the
#          quick loop (well under a minute on 2 cores)
#   image  end to end: runs the `tegel` program (or its subcommands) and checks what it
#          writes: images, stats, traces, exit codes, nothing left behind
#   hard   the numerical hard-case suite (tests/hard_cases/, docs/hard-cases.md)
#   slow   long runs: the accuracy sweep, FLIP on the 640x960 reference pair
#   fuzz, mpi  reserved for fuzz targets and MPI runs
# An executable is `unit` unless listed below; TEGEL_TESTS_<label>_<exe> moves the tests of
# one executable that match a gtest filter to another label.
set(TEGEL_IMAGE_TESTS test_bad_input test_batch test_bench_cmd test_cli_render test_docs
    test_heatmap test_trace)
set(TEGEL_SLOW_TESTS test_sweep)
set(TEGEL_TESTS_slow_test_image_metrics "TreePair.*")
set(TEGEL_TESTS_image_test_scene_loader "SceneLoaderCli.*")
set(TEGEL_TESTS_image_test_import "ImportCli.*:ImportNff.CommandLine*:ImportFraming.SponzaFromInside:ImportDifferential.*")

foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE app GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    TEGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TEGEL_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(${name} tegel)
  get_filename_component(dir ${src} DIRECTORY)
  get_filename_component(dir ${dir} NAME)
  if(dir STREQUAL "hard_cases")
    set(label hard)
  elseif(name IN_LIST TEGEL_IMAGE_TESTS)
    set(label image)
  elseif(name IN_LIST TEGEL_SLOW_TESTS)
    set(label slow)
  else()
    set(label unit)
  endif()
  set(moved "")
  foreach(other image slow)
    if(DEFINED TEGEL_TESTS_${other}_${name})
      gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${TEGEL_TESTS_${other}_${name}}"
                           PROPERTIES TIMEOUT 600 LABELS ${other})
      list(APPEND moved "${TEGEL_TESTS_${other}_${name}}")
    endif()
  endforeach()
  if(moved)
    list(JOIN moved ":" moved)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${moved}"
                         PROPERTIES TIMEOUT 600 LABELS ${label})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${label})
  endif()
endforeach()

# Every test carries one of the labels above: lists the tests without one (none may exist).
if(TEGEL_MPI)
  add_subdirectory(mpi)
endif()

add_test(NAME ctest_labels_complete
         COMMAND ${CMAKE_CTEST_COMMAND} --test-dir ${CMAKE_BINARY_DIR} -N -LE "^(unit|image|hard|slow|fuzz|mpi)$")
set_tests_properties(ctest_labels_complete PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "Total Tests: 0\n")
