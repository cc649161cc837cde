# Test support shared by every module's tests, then one test binary per module.
add_library(facemo_testing STATIC support/testing.cc)
add_library(facemo::testing ALIAS facemo_testing)
target_include_directories(facemo_testing PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(facemo_testing PUBLIC GTest::gtest)

facemo_add_test(core
  SOURCES
    core/c3d_test.cc

  DEPS facemo::core)
add_dependencies(test_core facemo-info)
