# Test support shared by every module's tests, then the test binaries of each module. The label
# `sanitize` marks the tests of code that reads untrusted bytes or talks to peers and devices (core
# readers, the glTF reader, the model readers, drivers, capture, USB): CI runs those again under
# ASan + UBSan (docs/testing.md); ./facemo sanitize runs everything so.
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
    core/cli_test.cc core/atomic_file_test.cc core/textgrid_test.cc core/labels_test.cc
    core/phonesets_test.cc core/memory_readers_test.cc core/nnls_test.cc core/numbers_test.cc
  DEPS facemo::core
  LABELS sanitize)
add_dependencies(test_core facemo-info)
target_compile_definitions(test_core PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(NOT FACEMO_SANITIZE)  # the benchmarks are not built with the sanitizers
  add_dependencies(test_core facemo-bench-c3d facemo-bench-sync facemo-bench-clean
    facemo-bench-align facemo-bench-learn facemo-bench-synth facemo-bench-capture
    facemo-bench-retarget facemo-bench-render)
  target_compile_definitions(test_core PRIVATE FACEMO_BENCH_DIR="${CMAKE_BINARY_DIR}/bench")
endif()

# One synthetic session shared by the performer tests, made once per ctest run.
set(FACEMO_TEST_SESSION ${CMAKE_BINARY_DIR}/test-data/performer-session)
add_test(NAME performer_session_setup
         COMMAND sh -c "rm -rf '${FACEMO_TEST_SESSION}' && '$<TARGET_FILE:facemo-fixture>' --quiet --out '${FACEMO_TEST_SESSION}' --sentences 2 --seed 11")
set_tests_properties(performer_session_setup PROPERTIES FIXTURES_SETUP performer_session TIMEOUT 300)
facemo_add_test(fixtures
  SOURCES fixtures/performer_test.cc
  DEPS facemo::fixtures
  PROPERTIES FIXTURES_REQUIRED performer_session)
target_compile_definitions(test_fixtures PRIVATE FACEMO_TEST_SESSION="${FACEMO_TEST_SESSION}"
  FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_fixtures facemo-info facemo-fixture)

facemo_add_test(ingest
  SOURCES ingest/import_test.cc
  DEPS facemo::ingest)
target_compile_definitions(test_ingest PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_ingest facemo-info facemo-import)

# Held-out sentences for the aligner (51-58: the shipped Festival corrections learned on 1-20).
set(FACEMO_ALIGN_HELDOUT ${CMAKE_BINARY_DIR}/test-data/align-heldout)
add_test(NAME align_heldout_setup
         COMMAND sh -c "rm -rf '${FACEMO_ALIGN_HELDOUT}' && '$<TARGET_FILE:facemo-fixture>' --quiet --out '${FACEMO_ALIGN_HELDOUT}' --sentences 8 --first-sentence 50 --seed 13 --no-video")
# A second setup test of the same fixture (gtest_discover_tests takes one fixture name per test).
set_tests_properties(align_heldout_setup PROPERTIES FIXTURES_SETUP performer_session TIMEOUT 300)

facemo_add_test(preprocess
  SOURCES preprocess/sync_test.cc preprocess/normalize_test.cc preprocess/clean_test.cc
    preprocess/pairs_test.cc preprocess/align_test.cc
  DEPS facemo::preprocess facemo::fixtures opencv_imgcodecs
  PROPERTIES FIXTURES_REQUIRED performer_session)
target_compile_definitions(test_preprocess PRIVATE FACEMO_TEST_SESSION="${FACEMO_TEST_SESSION}"
  FACEMO_ALIGN_HELDOUT="${FACEMO_ALIGN_HELDOUT}")
add_dependencies(test_preprocess facemo-sync facemo-normalize facemo-clean facemo-pairs
  facemo-align)

# 30 neutral performer sentences through clean, normalize and align, for the learn tests.
set(FACEMO_LEARN_SESSION ${CMAKE_BINARY_DIR}/test-data/learn-session)
add_test(NAME learn_session_setup
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/learn/make_session.sh ${CMAKE_BINARY_DIR}/bin ${FACEMO_LEARN_SESSION})
set_tests_properties(learn_session_setup PROPERTIES FIXTURES_SETUP learn_session TIMEOUT 600)
facemo_add_test(learn
  SOURCES learn/learn_test.cc
  DEPS facemo::learn facemo::ingest
  LABELS sanitize)
add_dependencies(test_learn facemo-learn)
facemo_add_test(learn_session
  SOURCES learn/learn_session_test.cc
  DEPS facemo::learn facemo::fixtures
  PROPERTIES FIXTURES_REQUIRED learn_session)
target_compile_definitions(test_learn_session PRIVATE FACEMO_LEARN_SESSION="${FACEMO_LEARN_SESSION}")
add_dependencies(test_learn_session facemo-learn facemo-fixture facemo-clean facemo-normalize
  facemo-align facemo-import)

# The face: the glTF reader and writer, the morph-target fit, the preview (no session needed).
facemo_add_test(face
  SOURCES synth/face_test.cc synth/render_test.cc
  DEPS facemo::synth facemo::fixtures
  LABELS sanitize)
target_compile_definitions(test_face PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_face facemo-face facemo-info)

# Retargeting across identities (real heads of ../shared/data/face/; no session needed).
facemo_add_test(retarget
  SOURCES synth/retarget_test.cc
  DEPS facemo::synth facemo::fixtures)
target_compile_definitions(test_retarget PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_retarget facemo-fixture facemo-clean facemo-normalize facemo-learn facemo-retarget)

facemo_add_test(synth
  SOURCES synth/synth_test.cc synth/viewer_test.cc
  DEPS facemo::synth facemo::fixtures
  PROPERTIES FIXTURES_REQUIRED learn_session)
target_compile_definitions(test_synth PRIVATE FACEMO_LEARN_SESSION="${FACEMO_LEARN_SESSION}"
  FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_synth facemo-synth facemo-learn facemo-align)

facemo_add_test(drivers
  SOURCES drivers/mks1_test.cc drivers/qtm_test.cc drivers/vicon_test.cc
  DEPS facemo::drivers
  LABELS sanitize)
target_compile_definitions(test_drivers PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FACEMO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(test_drivers facemo-rig facemo-capture)

facemo_add_test(capture
  SOURCES capture/capture_test.cc capture/device_events_test.cc
  DEPS facemo::capture
  LABELS sanitize)
target_compile_definitions(test_capture PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FACEMO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(test_capture facemo-rig facemo-capture)

facemo_add_test(capture_faults
  SOURCES capture/capture_faults_test.cc
  DEPS facemo::capture
  LABELS sanitize)
target_compile_definitions(test_capture_faults PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FACEMO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(test_capture_faults facemo-rig facemo-capture)

# USB: real libusb against devices umockdev emulates in user space; the binary runs under
# umockdev-wrapper (it preloads the library that redirects /sys, /dev and the usbfs ioctls).
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper)
if(UMOCKDEV_FOUND AND UMOCKDEV_WRAPPER)
  add_executable(test_usb drivers/usb_test.cc)
  target_compile_options(test_usb PRIVATE ${FACEMO_WARNINGS})
  target_link_libraries(test_usb PRIVATE facemo::capture facemo::testing GTest::gtest GTest::gtest_main PkgConfig::UMOCKDEV)
  target_compile_definitions(test_usb PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    FACEMO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  add_dependencies(test_usb facemo-capture)
  add_test(NAME usb_devices_under_umockdev COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:test_usb>)
  set_tests_properties(usb_devices_under_umockdev PROPERTIES TIMEOUT 120 LABELS sanitize)
  set_property(GLOBAL APPEND PROPERTY FACEMO_SANITIZE_TESTS test_usb)
  if(FACEMO_SANITIZE)
    # umockdev's preload library comes before the ASan runtime: allow that order.
    set_tests_properties(usb_devices_under_umockdev PROPERTIES
      ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=0:abort_on_error=1")
  endif()
else()
  message(WARNING "umockdev (libumockdev-dev, umockdev) is missing: the USB tests are not built")
endif()

facemo_add_test(eval
  SOURCES eval/eval_test.cc
  DEPS facemo::eval)
add_dependencies(test_eval facemo-import)

# The bad-input matrix of every executable (docs/robustness.md).
facemo_add_test(robustness
  SOURCES robustness/bad_input_test.cc
  DEPS facemo::core)
target_compile_definitions(test_robustness PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  FACEMO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(test_robustness facemo-info facemo-clean facemo-normalize facemo-import facemo-sync
  facemo-align facemo-synth facemo-learn facemo-capture facemo-eval facemo-pairs facemo-rig
  facemo-fixture)

# The README's and docs/walkthrough.md's command blocks, run as written from the repository root
# (they write out/walkthrough/; blocks needing ../shared/data or out/demo skip without them).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Docs.CommandBlocksRunAsWritten
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs/command_blocks.py
                 --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_BINARY_DIR}/bin README.md docs/walkthrough.md)
set_tests_properties(Docs.CommandBlocksRunAsWritten PROPERTIES TIMEOUT 600 RESOURCE_LOCK walkthrough)

# Everything the `sanitize` tests need, built by `./facemo sanitize --subset` (CI).
get_property(sanitize_tests GLOBAL PROPERTY FACEMO_SANITIZE_TESTS)
add_custom_target(facemo_sanitize_tests DEPENDS ${sanitize_tests})

# The batch workflow (docs/batch.md) on a generated archive of 3 sessions and 2 speakers: locally
# (a broken take reported, the rest done, re-runs reprocess only what changed), then the same
# archive as Slurm jobs on a single-node cluster the test starts on loopback (skips, exit 77, where
# slurmd cannot start). Snakemake, slurmctld, slurmd and munge are Debian's.
set(FACEMO_BATCH_TEST ${CMAKE_BINARY_DIR}/test-data/batch)
set(batch_test ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/batch/batch_test.py)
add_test(NAME batch_archive_setup COMMAND ${batch_test} archive ${FACEMO_BATCH_TEST} ${CMAKE_BINARY_DIR}/bin)
add_test(NAME Batch.LocalReportsTheBrokenTakeAndRerunsOnlyWhatChanged
         COMMAND ${batch_test} local ${FACEMO_BATCH_TEST} ${CMAKE_BINARY_DIR}/bin)
add_test(NAME Batch.SlurmClusterGivesTheLocalOutputs
         COMMAND ${batch_test} slurm ${FACEMO_BATCH_TEST} ${CMAKE_BINARY_DIR}/bin)
# The three run one after the other (about 100 s): a high COST makes ctest start the chain first
# rather than leave it for the end of the run, where it would run alone on one core.
set_tests_properties(batch_archive_setup PROPERTIES FIXTURES_SETUP batch_archive TIMEOUT 300
  SKIP_RETURN_CODE 77 COST 1000)
set_tests_properties(Batch.LocalReportsTheBrokenTakeAndRerunsOnlyWhatChanged PROPERTIES
  FIXTURES_REQUIRED batch_archive FIXTURES_SETUP batch_local TIMEOUT 300 SKIP_RETURN_CODE 77
  COST 1000)
set_tests_properties(Batch.SlurmClusterGivesTheLocalOutputs PROPERTIES
  FIXTURES_REQUIRED "batch_archive;batch_local" TIMEOUT 600 SKIP_RETURN_CODE 77 COST 1000)
