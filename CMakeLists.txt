cmake_minimum_required(VERSION 3.20)
project(tegel VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TEGEL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TEGEL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TEGEL_BUILD_BENCH "Build the Google Benchmark suites" ON)
option(TEGEL_TSAN "Build with ThreadSanitizer" OFF)
# libFuzzer targets (fuzz/, clang only): every library built with ASan, UBSan and the
# fuzzer's coverage instrumentation; a separate build folder (scripts/fuzz.sh, docs/reliability.md).
option(TEGEL_FUZZ "Build the libFuzzer targets in fuzz/ (clang; implies TEGEL_SANITIZE)" OFF)
if(TEGEL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TEGEL_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-15)")
  endif()
  set(TEGEL_SANITIZE ON)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(TBB CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(assimp CONFIG REQUIRED)
find_package(hwy CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
# OpenImageIO 2.4's CMake config references OpenCV headers; pkg-config works as is.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

# Warnings and flags shared by every target (an INTERFACE target, as pbrt-v4 does).
add_library(tegel_flags INTERFACE)
target_compile_options(tegel_flags INTERFACE -Wall -Wextra)
# GCC 12 reports false -Wrestrict positives inside libstdc++'s std::string operator+
# (GCC bug 105329, fixed in GCC 13); silence that one diagnostic there only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(tegel_flags INTERFACE -Wno-restrict)
endif()
target_compile_definitions(tegel_flags INTERFACE GLM_FORCE_CXX17 GLM_ENABLE_EXPERIMENTAL)
if(TEGEL_SANITIZE)
  target_compile_options(tegel_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(tegel_flags INTERFACE -fsanitize=address,undefined)
endif()
if(TEGEL_TSAN)
  target_compile_options(tegel_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(tegel_flags INTERFACE -fsanitize=thread)
endif()
if(TEGEL_SANITIZE OR TEGEL_TSAN)
  # Sanitizer builds (scripts/ci_sanitizers.sh, part of .ci/run) test the logic of the code
  # this machine runs: -O1 and Highway's static target only (-march=native: AVX3 here), which
  # cut the compile time of a SIMD file under ASan+UBSan about fourfold
  # (ray_surface_simd.cpp: 24.7 s CPU at -O3 with every dispatched target, 4.0 s).
  target_compile_options(tegel_flags INTERFACE -O1 -march=native)
  target_compile_definitions(tegel_flags INTERFACE HWY_COMPILE_ONLY_STATIC=1)
endif()
if(TEGEL_FUZZ)
  # a UBSan report ends the input (libFuzzer then saves it as a crash)
  target_compile_options(tegel_flags INTERFACE -fsanitize=fuzzer-no-link -fno-sanitize-recover=all)
  # Highway's baseline target only: clang with ASan and coverage took over 25 minutes for one
  # file of several dispatched SIMD targets; the fuzzers test the logic, not each ISA
  target_compile_definitions(tegel_flags INTERFACE TEGEL_FUZZING=1 HWY_COMPILE_ONLY_STATIC=1)
endif()

add_subdirectory(core)
add_subdirectory(raster)
add_subdirectory(raytrace)
add_subdirectory(cli)
if(TEGEL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TEGEL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(TEGEL_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()
