# One GoogleTest executable per tests/test_*.cpp (and tests/hard_cases/test_*.cpp).
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/hard_cases/test_*.cpp)
foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE app GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    TEGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TEGEL_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(${name} tegel)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
