# preprocess: from recorded takes to clean, aligned data (facemo-sync, facemo-normalize, ...).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgcodecs videoio)
find_package(TinyGLTF REQUIRED)
# Debian's pocketsphinx.pc names include directories that do not exist: the target is made here.
find_path(POCKETSPHINX_INCLUDE_DIR pocketsphinx.h PATH_SUFFIXES pocketsphinx REQUIRED)
find_path(SPHINXBASE_INCLUDE_DIR sphinxbase/fsg_model.h PATH_SUFFIXES x86_64-linux-gnu REQUIRED)
find_library(POCKETSPHINX_LIBRARY pocketsphinx REQUIRED)
find_library(SPHINXBASE_LIBRARY sphinxbase REQUIRED)
add_library(pocketsphinx_lib INTERFACE)
target_include_directories(pocketsphinx_lib SYSTEM INTERFACE
  ${POCKETSPHINX_INCLUDE_DIR} ${SPHINXBASE_INCLUDE_DIR} ${SPHINXBASE_INCLUDE_DIR}/sphinxbase)
target_link_libraries(pocketsphinx_lib INTERFACE ${POCKETSPHINX_LIBRARY} ${SPHINXBASE_LIBRARY})

facemo_add_library(preprocess
  SOURCES align.cc align_eval.cc align_stage.cc boundary_corrections.cc clean.cc lexicon.cc normalize.cc pairs.cc sync.cc
  DEPS facemo::core pocketsphinx_lib opencv_core opencv_imgcodecs opencv_videoio TinyGLTF::TinyGLTF PkgConfig::AVFORMAT PkgConfig::SWRESAMPLE PkgConfig::AVUTIL)
facemo_add_executable(sync SOURCES tools/sync_main.cc DEPS facemo::preprocess)
facemo_add_executable(normalize SOURCES tools/normalize_main.cc DEPS facemo::preprocess)
facemo_add_executable(clean SOURCES tools/clean_main.cc DEPS facemo::preprocess)
facemo_add_executable(pairs SOURCES tools/pairs_main.cc DEPS facemo::preprocess)
facemo_add_executable(align SOURCES tools/align_main.cc DEPS facemo::preprocess)
target_compile_definitions(facemo_preprocess PRIVATE FACEMO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
