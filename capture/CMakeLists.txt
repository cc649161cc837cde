# capture: crash-safe recording of takes from a marker source (README.md).
find_package(Threads REQUIRED)
facemo_add_library(capture
  SOURCES capture.cc device_events.cc devices.cc finalise.cc run.cc
  DEPS facemo::drivers Threads::Threads)
facemo_add_executable(capture SOURCES tools/capture_main.cc DEPS facemo::capture)
