// The viewer page's template as facemo-synth carries it: synth/viewer/viewer.html with three.js
// and synth/viewer/viewer.js bundled in by esbuild at build time (synth/viewer/embed.cmake writes
// the chunks). Empty when the build had no three.js (./facemo installs it into .tools/).
#pragma once

#include <string_view>
#include <vector>

namespace facemo::synth {

const std::vector<std::string_view>& ViewerPageChunks();

}  // namespace facemo::synth
