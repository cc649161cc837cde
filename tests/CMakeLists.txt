# Test support shared by every module's tests, then one test binary per module.
add_library(facemo_testing STATIC support/testing.cc)
add_library(facemo::testing ALIAS facemo_testing)
target_include_directories(facemo_testing PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(facemo_testing PUBLIC GTest::gtest)
target_compile_definitions(facemo_testing PRIVATE
  FACEMO_DEFAULT_SHARED_DATA="${FACEMO_SHARED_DATA_DIR}"
  FACEMO_DEFAULT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")

facemo_add_test(core
  SOURCES
    core/c3d_test.cc core/trc_test.cc core/wav_test.cc core/take_test.cc core/timecode_test.cc
    core/cli_test.cc core/atomic_file_test.cc

  DEPS facemo::core)
add_dependencies(test_core facemo-info)
