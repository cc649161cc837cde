# synth: expressive animation from phones and the learned models (README.md).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc)
facemo_add_library(synth
  SOURCES face_fit.cc marker_placement.cc preview.cc quality.cc retarget_recovery.cc stage.cc synthesis.cc
  DEPS facemo::learn opencv_core opencv_imgproc)
facemo_add_executable(synth SOURCES tools/synth_main.cc DEPS facemo::synth)
# The face used when none is given (fixtures/face/default-face.glb, made by facemo-fixture).
target_compile_definitions(facemo-synth PRIVATE
  FACEMO_DEFAULT_FACE="${CMAKE_SOURCE_DIR}/fixtures/face/default-face.glb")
facemo_add_executable(face SOURCES tools/face_main.cc DEPS facemo::synth)
