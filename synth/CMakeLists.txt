# synth: expressive animation from phones and the learned models (README.md).
facemo_add_library(synth
  SOURCES synthesis.cc
  DEPS facemo::learn)
facemo_add_executable(synth SOURCES tools/synth_main.cc DEPS facemo::synth)
