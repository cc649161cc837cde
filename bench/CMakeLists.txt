# Benchmarks: each reports throughput and memory beside a simple baseline in the same run.
# Run them all with ./facemo bench (bench/run); results land in out/bench/.
add_executable(facemo-bench-c3d c3d_read_bench.cc)
target_compile_options(facemo-bench-c3d PRIVATE ${FACEMO_WARNINGS})
target_link_libraries(facemo-bench-c3d PRIVATE facemo::core)
add_executable(facemo-bench-sync sync_bench.cc)
target_compile_options(facemo-bench-sync PRIVATE ${FACEMO_WARNINGS})
target_link_libraries(facemo-bench-sync PRIVATE facemo::preprocess facemo::fixtures)
add_executable(facemo-bench-align align_bench.cc)
target_compile_options(facemo-bench-align PRIVATE ${FACEMO_WARNINGS})
target_link_libraries(facemo-bench-align PRIVATE facemo::preprocess)
add_executable(facemo-bench-learn learn_bench.cc)
target_compile_options(facemo-bench-learn PRIVATE ${FACEMO_WARNINGS})
target_link_libraries(facemo-bench-learn PRIVATE facemo::learn)
