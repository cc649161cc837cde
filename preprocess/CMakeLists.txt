# preprocess: from recorded takes to clean, aligned data (facemo-sync, facemo-normalize, ...).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgcodecs videoio)
find_package(TinyGLTF REQUIRED)
pkg_check_modules(AVFORMAT REQUIRED IMPORTED_TARGET libavformat libavcodec)
facemo_add_library(preprocess
  SOURCES clean.cc decode.cc normalize.cc pairs.cc sync.cc
  DEPS facemo::core opencv_core opencv_imgcodecs opencv_videoio TinyGLTF::TinyGLTF PkgConfig::AVFORMAT PkgConfig::SWRESAMPLE PkgConfig::AVUTIL)
facemo_add_executable(sync SOURCES tools/sync_main.cc DEPS facemo::preprocess)
facemo_add_executable(normalize SOURCES tools/normalize_main.cc DEPS facemo::preprocess)
facemo_add_executable(clean SOURCES tools/clean_main.cc DEPS facemo::preprocess)
facemo_add_executable(pairs SOURCES tools/pairs_main.cc DEPS facemo::preprocess)
