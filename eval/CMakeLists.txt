# eval: synthesised against recorded trajectories, with the baselines (README.md, docs/eval.md).
facemo_add_library(eval
  SOURCES evaluation.cc same_words.cc settings.cc
  DEPS facemo::learn)
facemo_add_executable(eval SOURCES tools/eval_main.cc DEPS facemo::eval)
