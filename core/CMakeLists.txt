# core: the shared data model, file formats, math and CLI layer. Depends on no other module.
execute_process(COMMAND git -C ${CMAKE_SOURCE_DIR} rev-parse --short HEAD
                OUTPUT_VARIABLE FACEMO_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT FACEMO_GIT_REVISION)
  set(FACEMO_GIT_REVISION "unknown")
endif()
configure_file(version.h.in ${CMAKE_BINARY_DIR}/generated/core/version.h @ONLY)

find_package(TinyGLTF REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(draco REQUIRED)
facemo_add_library(core
  SOURCES
    atomic_file.cc base64.cc c3d.cc checksum.cc cli.cc error.cc face_model.cc gltf_compression.cc info.cc json_io.cc labels.cc log.cc manifest.cc markers.cc media.cc
    nnls.cc numbers.cc options.cc output_folder.cc phonesets.cc plot.cc
    progress.cc subprocess.cc take.cc textgrid.cc timecode.cc trc.cc video.cc visemes.cc wav.cc
  DEPS
    Eigen3::Eigen nlohmann_json::nlohmann_json CLI11::CLI11 PkgConfig::SNDFILE PkgConfig::AVFORMAT PkgConfig::SWRESAMPLE PkgConfig::AVUTIL TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer draco::draco)
target_include_directories(facemo_core PUBLIC ${CMAKE_BINARY_DIR}/generated)

facemo_add_executable(info SOURCES tools/info_main.cc DEPS facemo::core)
