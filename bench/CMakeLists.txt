# Benchmarks: each reports throughput and memory beside a simple baseline in the same run.
# Run them all with ./facemo bench (bench/run); results land in out/bench/. The executables are
# built into build/bench/, not beside the user's tools in build/bin/.
function(facemo_add_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(facemo-bench-${name} ${B_SOURCES})
  target_compile_options(facemo-bench-${name} PRIVATE ${FACEMO_WARNINGS})
  target_link_libraries(facemo-bench-${name} PRIVATE ${B_DEPS})
  set_target_properties(facemo-bench-${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                        ${CMAKE_BINARY_DIR}/bench)
endfunction()
facemo_add_bench(c3d SOURCES c3d_read_bench.cc DEPS facemo::core)
facemo_add_bench(sync SOURCES sync_bench.cc DEPS facemo::preprocess facemo::fixtures)
facemo_add_bench(align SOURCES align_bench.cc DEPS facemo::preprocess)
facemo_add_bench(learn SOURCES learn_bench.cc DEPS facemo::learn)
facemo_add_bench(synth SOURCES synth_bench.cc DEPS facemo::synth)
facemo_add_bench(capture SOURCES capture_bench.cc DEPS facemo::capture)
facemo_add_bench(clean SOURCES clean_bench.cc DEPS facemo::preprocess)
facemo_add_bench(retarget SOURCES retarget_bench.cc DEPS facemo::synth facemo::fixtures)
facemo_add_bench(render SOURCES render_bench.cc DEPS facemo::synth)
