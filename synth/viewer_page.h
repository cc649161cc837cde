// The viewer page's template as facemo-synth carries it: synth/viewer/viewer.html with three.js
// and synth/viewer/viewer.js bundled in by esbuild at build time (synth/viewer/embed.cmake writes
// the chunks). Empty when the build had no three.js (./facemo installs it into .tools/).
#pragma once

#include <string_view>
#include <vector>

namespace facemo::synth {

const std::vector<std::string_view>& ViewerPageChunks();

// three.js's Basis Universal transcoder (basis_transcoder.js and .wasm) as base64 chunks, embedded
// in the pages of heads with KTX2 textures (synth/viewer/embed_basis.cjs); empty without three.js.
const std::vector<std::string_view>& ViewerBasisTranscoderJs();
const std::vector<std::string_view>& ViewerBasisTranscoderWasm();

}  // namespace facemo::synth
