// The synth tests' models: facemo-learn coart and visemes on the learn session, into
// DIR/coart/coart.json and DIR/visemes/key-visemes.json.
#pragma once

#include <filesystem>
#include <string>

#include "tests/support/testing.h"

namespace facemo::testing {

// "" when both were learned, else facemo-learn's stderr.
inline std::string LearnCoartAndVisemes(const std::string& session,
                                        const std::filesystem::path& dir) {
  for (const char* what : {"coart", "visemes"}) {
    const auto r = RunFacemo("learn", {what, session, "-o", (dir / what).string(), "-q"});
    if (r.exit_code != 0) return std::string(what) + ": " + r.err;
  }
  return "";
}

}  // namespace facemo::testing
