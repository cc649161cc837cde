cmake_minimum_required(VERSION 3.25)
project(facemo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Where the real recordings of others live (read in place, never copied; see docs/testing.md).
get_filename_component(FACEMO_SHARED_DATA_DEFAULT "${CMAKE_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(FACEMO_SHARED_DATA_DIR "${FACEMO_SHARED_DATA_DEFAULT}" CACHE PATH "shared/data of real recordings")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(AVUTIL REQUIRED IMPORTED_TARGET libavutil)
pkg_check_modules(AVFORMAT REQUIRED IMPORTED_TARGET libavformat libavcodec)
pkg_check_modules(SWRESAMPLE REQUIRED IMPORTED_TARGET libswresample)

# Robustness builds (docs/robustness.md, docs/testing.md): one clang build serves both. With
# FACEMO_SANITIZE everything is built with AddressSanitizer and UndefinedBehaviorSanitizer; with
# FACEMO_FUZZ as well, the libraries also get libFuzzer's coverage instrumentation
# (-fsanitize=fuzzer-no-link) and tests/fuzz/ adds the libFuzzer targets beside the tests.
option(FACEMO_SANITIZE "build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FACEMO_FUZZ "also build the libFuzzer targets (clang, implies FACEMO_SANITIZE)" OFF)
if(FACEMO_FUZZ)
  set(FACEMO_SANITIZE ON)
endif()
if(FACEMO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    # Line tables are all a sanitizer report needs; full debug info doubles the build.
    add_compile_options(-gline-tables-only)
  else()
    add_compile_options(-g1)
  endif()
endif()
if(FACEMO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FACEMO_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

include(cmake/FacemoHelpers.cmake)
enable_testing()

# Layers, bottom to top (docs/ARCHITECTURE.md). Stages depend on core only.
add_subdirectory(core)
add_subdirectory(fixtures)
add_subdirectory(drivers)
add_subdirectory(capture)
add_subdirectory(preprocess)
add_subdirectory(learn)
add_subdirectory(synth)
add_subdirectory(eval)
add_subdirectory(tests)
if(FACEMO_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(NOT FACEMO_SANITIZE)
  add_subdirectory(bench)
endif()
