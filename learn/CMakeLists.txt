# learn: the models of the paper (README.md). One executable, facemo-learn, with a subcommand per
# model.
facemo_add_library(learn
  SOURCES coarticulation.cc contact.cc em_pca.cc expression_space.cc key_visemes.cc lip_take.cc model_json.cc
    rbf.cc trajectory.cc window.cc coart_select.cc coart_file.cc stages.cc cards.cc fusion.cc
    rom.cc
  DEPS facemo::core)
facemo_add_executable(learn SOURCES tools/learn_main.cc DEPS facemo::learn)
