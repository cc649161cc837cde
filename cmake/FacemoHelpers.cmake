# One helper each to add a module library, an executable and a test (docs/CONVENTIONS.md).

# GCC 12 reports false positives inside std::string's inlined copies (GCC bugs 105329 and 105651:
# -Wrestrict, -Wstringop-overflow on substr in an error message).
set(FACEMO_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wno-missing-field-initializers
    $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict> $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overflow>)

# facemo_add_library(NAME SOURCES ... [DEPS ...]) -> target facemo_NAME, alias facemo::NAME
function(facemo_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(facemo_${name} STATIC ${ARG_SOURCES})
  add_library(facemo::${name} ALIAS facemo_${name})
  target_include_directories(facemo_${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_compile_options(facemo_${name} PRIVATE ${FACEMO_WARNINGS})
  target_link_libraries(facemo_${name} PUBLIC ${ARG_DEPS})
endfunction()

# facemo_add_executable(VERB SOURCES ... DEPS ...) -> build/bin/facemo-VERB
function(facemo_add_executable verb)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(facemo-${verb} ${ARG_SOURCES})
  target_compile_options(facemo-${verb} PRIVATE ${FACEMO_WARNINGS})
  target_link_libraries(facemo-${verb} PRIVATE ${ARG_DEPS})
endfunction()

# facemo_add_test(NAME SOURCES ... DEPS ...) -> one GoogleTest binary, tests discovered by ctest.
# facemo::testing knows where the real recordings and the executables are (compiled in; the
# environment variables FACEMO_SHARED_DATA and FACEMO_BIN_DIR override them).
# PROPERTIES are ctest properties for every discovered test (e.g. FIXTURES_REQUIRED); LABELS are
# ctest labels (docs/testing.md): `sanitize` marks the tests CI also runs under ASan + UBSan.
function(facemo_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PROPERTIES;LABELS" ${ARGN})
  add_executable(test_${name} ${ARG_SOURCES})
  target_compile_options(test_${name} PRIVATE ${FACEMO_WARNINGS})
  target_link_libraries(test_${name} PRIVATE ${ARG_DEPS} facemo::testing GTest::gtest GTest::gtest_main)
  set_target_properties(test_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # Every test has a time limit (docs/testing.md: none takes over 60 s in the Release build); the
  # sanitizer build runs several times slower.
  if(FACEMO_SANITIZE)
    set(properties TIMEOUT 900 ${ARG_PROPERTIES})
  else()
    set(properties TIMEOUT 180 ${ARG_PROPERTIES})
  endif()
  if(ARG_LABELS)
    list(APPEND properties LABELS "${ARG_LABELS}")
  endif()
  if("sanitize" IN_LIST ARG_LABELS)
    set_property(GLOBAL APPEND PROPERTY FACEMO_SANITIZE_TESTS test_${name})
  endif()
  gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${properties})
endfunction()

include(GoogleTest)
