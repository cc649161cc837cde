# drivers: device links (README.md): mks1, marker sources, the rig simulator.
facemo_add_library(drivers
  SOURCES mks1.cc qtm.cc sources.cc vicon_broadcast.cc
  DEPS facemo::core PkgConfig::AVUTIL)
facemo_add_executable(rig SOURCES tools/rig_main.cc DEPS facemo::drivers)
