# libFuzzer targets, one per reader family (docs/robustness.md); built with -DFACEMO_FUZZ=ON
# under clang and run by ./facemo fuzz SECONDS.
set(FACEMO_FUZZ_TARGETS c3d trc wav manifest labels models streams gltf sync pairs)
foreach(name ${FACEMO_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_c3d PRIVATE facemo::core)
target_link_libraries(fuzz_trc PRIVATE facemo::core)
target_link_libraries(fuzz_wav PRIVATE facemo::core)
target_link_libraries(fuzz_manifest PRIVATE facemo::core)
target_link_libraries(fuzz_labels PRIVATE facemo::core)
target_link_libraries(fuzz_models PRIVATE facemo::synth)
target_link_libraries(fuzz_streams PRIVATE facemo::drivers)
target_link_libraries(fuzz_gltf PRIVATE facemo::core)
# fuzz_sync fuzzes the preprocess stage's small readers, so it compiles those files alone rather
# than linking the whole stage: clang's ASan build of clean, normalize, pairs and the aligner is
# about 130 s of CPU that no other fuzz target and no sanitize-labelled test needs.
target_sources(fuzz_sync PRIVATE
  ${CMAKE_SOURCE_DIR}/preprocess/sync.cc ${CMAKE_SOURCE_DIR}/preprocess/boundary_corrections.cc
  ${CMAKE_SOURCE_DIR}/preprocess/lexicon.cc ${CMAKE_SOURCE_DIR}/preprocess/align_eval.cc)
target_compile_definitions(fuzz_sync PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
find_package(OpenCV 4.6 REQUIRED COMPONENTS core)  # sync.cc's FFT
target_link_libraries(fuzz_sync PRIVATE facemo::core opencv_core)
target_link_libraries(fuzz_pairs PRIVATE facemo::learn)
# Seeds written with facemo's own encoders and writers (an ordinary program).
add_executable(fuzz_seeds fuzz_seeds.cc)
target_include_directories(fuzz_seeds PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(fuzz_seeds PRIVATE facemo::drivers facemo::learn)
