# ingest: recordings made by other systems into take folders (library facemo::ingest, executable
# facemo-import; docs/import.md). Links core only.
facemo_add_library(ingest SOURCES importers.cc DEPS facemo::core)
facemo_add_executable(import SOURCES tools/import_main.cc DEPS facemo::ingest)
