# drivers: device links (README.md): mks1, marker sources, the rig simulator.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
find_package(Threads REQUIRED)
facemo_add_library(drivers
  SOURCES mks1.cc mks1_server.cc qtm.cc qtm_server.cc sources.cc usb.cc vicon_broadcast.cc
  DEPS facemo::core PkgConfig::AVUTIL PkgConfig::LIBUSB Threads::Threads)
facemo_add_executable(rig SOURCES tools/rig_main.cc DEPS facemo::drivers)
