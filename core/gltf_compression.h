// Compressed glTF geometry made plain: EXT_meshopt_compression buffer views are decoded by
// meshoptimizer, KHR_draco_mesh_compression primitives by Draco, and the result is a GLB whose
// accessors point at ordinary buffer views, which tinygltf and the rest of facemo read like any
// other file (docs/formats/face-glb.md, "Compressed geometry"). Written back, such a head is
// uncompressed: compression is a delivery choice, made again by the tool that made it.
#pragma once

#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace facemo {

// The compression extensions a glTF's JSON uses, of those facemo decodes (in extensionsUsed
// order): "EXT_meshopt_compression", "KHR_draco_mesh_compression".
std::vector<std::string> CompressionExtensionsUsed(const nlohmann::json& gltf);

// `gltf` is the JSON (of a .gltf, or a GLB's JSON chunk), `bytes` the whole file, `binary` true for
// a GLB; a .gltf's external buffers are read from base_dir. Returns an equivalent GLB with every
// compressed buffer view and primitive decoded, the data in one binary chunk, the unused
// compressed bytes dropped and the two extensions removed from extensionsUsed/Required. Throws
// facemo::Error naming `name`, the field and what was expected (a range outside its buffer, a
// decoder's refusal, morph targets whose vertex count Draco changed, more than 2 GiB decoded).
std::string DecompressGltf(const nlohmann::json& gltf, std::string_view bytes, bool binary,
                           const std::string& name, const std::filesystem::path& base_dir);

// A GLB container: the JSON chunk (padded with spaces) and, unless `bin` is empty, the binary
// chunk (bin.size() a multiple of 4).
std::string MakeGlb(std::string json_text, const std::string& bin);

}  // namespace facemo
