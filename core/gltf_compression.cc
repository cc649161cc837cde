#include "core/gltf_compression.h"

#include <draco/compression/decode.h>
#include <meshoptimizer.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/error.h"
#include "core/face_model.h"

namespace facemo {
namespace {

using nlohmann::json;

constexpr const char* kMeshopt = "EXT_meshopt_compression";
constexpr const char* kDraco = "KHR_draco_mesh_compression";
// Decoded data is bounded: 2 GiB in all (a GLB's chunk lengths are 32-bit), and no buffer view
// may claim more than 256 decoded bytes for each compressed byte plus 64 KiB (meshoptimizer's
// codecs reach about 64:1 on constant data; Draco's streams are checked by Draco itself).
constexpr size_t kMaxDecoded = size_t{1} << 31;
constexpr size_t kMaxRatio = 256, kRatioSlack = 64 * 1024;

std::string Index(const char* array, size_t i) {
  return std::string(array) + "[" + std::to_string(i) + "]";
}

// A non-negative integer member of `object` (or `fallback` when absent).
size_t Count(const json& object, const char* key, const std::string& file, const std::string& where,
             std::optional<size_t> fallback = std::nullopt) {
  if (!object.contains(key)) {
    if (fallback) return *fallback;
    ThrowFieldError(file, where + "." + key, "a non-negative integer", "none");
  }
  const json& v = object[key];
  if (!v.is_number_integer() || v.get<int64_t>() < 0)
    ThrowFieldError(file, where + "." + key, "a non-negative integer", v.dump());
  return v.get<size_t>();
}

// The bytes of every buffer: a GLB's binary chunk, a data: URI, or a file beside a .gltf. A
// meshopt fallback buffer (no data by design) is empty.
std::vector<std::string> ReadBuffers(const json& gltf, std::string_view bytes, bool binary,
                                     const std::string& file, const std::filesystem::path& dir) {
  std::string_view bin;
  if (binary) {
    uint32_t json_length = 0;
    std::memcpy(&json_length, bytes.data() + 12, 4);
    const size_t at = 20 + size_t{json_length};
    if (at + 8 <= bytes.size() && bytes.substr(at + 4, 4) == std::string_view("BIN\0", 4)) {
      uint32_t bin_length = 0;
      std::memcpy(&bin_length, bytes.data() + at, 4);
      if (bin_length <= bytes.size() - at - 8) bin = bytes.substr(at + 8, bin_length);
    }
  }
  std::vector<std::string> out;
  const json& buffers = gltf.value("buffers", json::array());
  for (size_t i = 0; i < buffers.size(); ++i) {
    const json& b = buffers[i];
    const std::string where = Index("buffers", i);
    const size_t length = Count(b, "byteLength", file, where);
    if (b.contains("extensions") && b["extensions"].contains(kMeshopt) &&
        b["extensions"][kMeshopt].value("fallback", false) && !b.contains("uri")) {
      out.emplace_back();
      continue;
    }
    std::string data;
    if (!b.contains("uri")) {
      if (!binary || i != 0)
        ThrowFieldError(file, where + ".uri", "a uri (only a GLB's first buffer may omit it)",
                        "none");
      if (length > bin.size())
        ThrowFieldError(
            file, where + ".byteLength", "at most the GLB's binary chunk",
            std::to_string(length) + " bytes, the chunk has " + std::to_string(bin.size()));
      data.assign(bin.substr(0, length));
    } else {
      const std::string uri = b["uri"].is_string() ? b["uri"].get<std::string>() : "";
      if (tinygltf::IsDataURI(uri)) {
        std::vector<unsigned char> decoded;
        std::string mime;
        if (!tinygltf::DecodeDataURI(&decoded, mime, uri, length, true))
          ThrowFieldError(file, where + ".uri", "a base64 data URI of byteLength bytes",
                          "one that does not decode to " + std::to_string(length) + " bytes");
        data.assign(decoded.begin(), decoded.end());
      } else {
        // As tinygltf reads it: relative to the .gltf's folder.
        const std::filesystem::path path = dir / uri;
        std::error_code ec;
        const auto size = std::filesystem::file_size(path, ec);
        if (ec || size < length)
          ThrowFieldError(
              file, where + ".uri", "a file of at least byteLength bytes",
              path.string() + (ec ? ": " + ec.message() : ": " + std::to_string(size) + " bytes"));
        data.resize(length);
        std::ifstream(path, std::ios::binary)
            .read(data.data(), static_cast<std::streamsize>(length));
      }
    }
    out.push_back(std::move(data));
  }
  return out;
}

// A buffer view's bytes, checked against its buffer.
std::string ViewBytes(const json& view, const std::vector<std::string>& buffers,
                      const std::string& file, const std::string& where) {
  const size_t buffer = Count(view, "buffer", file, where);
  const size_t offset = Count(view, "byteOffset", file, where, 0);
  const size_t length = Count(view, "byteLength", file, where);
  if (buffer >= buffers.size())
    ThrowFieldError(file, where + ".buffer", "an existing buffer", std::to_string(buffer));
  if (offset > buffers[buffer].size() || length > buffers[buffer].size() - offset)
    ThrowFieldError(file, where, "a range inside buffers[" + std::to_string(buffer) + "]",
                    std::to_string(offset) + "+" + std::to_string(length) + " of " +
                        std::to_string(buffers[buffer].size()) + " bytes");
  return buffers[buffer].substr(offset, length);
}

// One EXT_meshopt_compression buffer view decoded into the bytes it stands for.
std::string DecodeMeshoptView(const json& view, const std::vector<std::string>& buffers,
                              const std::string& file, const std::string& where) {
  const json& ext = view["extensions"][kMeshopt];
  const std::string at = where + ".extensions." + kMeshopt;
  const std::string source = ViewBytes(ext, buffers, file, at);
  const size_t count = Count(ext, "count", file, at);
  const size_t stride = Count(ext, "byteStride", file, at);
  const size_t length = Count(view, "byteLength", file, where);
  const std::string mode = ext.value("mode", "");
  const std::string filter = ext.value("filter", "NONE");
  if (stride == 0 || stride > 256 || (mode == "ATTRIBUTES" && stride % 4 != 0) ||
      (mode != "ATTRIBUTES" && stride != 2 && stride != 4))
    ThrowFieldError(file, at + ".byteStride",
                    "a multiple of 4 up to 256 (ATTRIBUTES), or 2 or 4 (TRIANGLES, INDICES)",
                    std::to_string(stride));
  if (count > (length / stride))
    ThrowFieldError(file, at + ".count", "at most the view's byteLength / byteStride",
                    std::to_string(count) + " x " + std::to_string(stride) + " bytes in " +
                        std::to_string(length));
  if (length > kMaxRatio * source.size() + kRatioSlack)
    ThrowFieldError(file, where + ".byteLength",
                    "at most 256 times the compressed bytes (meshoptimizer's codecs reach "
                    "about 64)",
                    std::to_string(length) + " from " + std::to_string(source.size()));
  std::string out(length, '\0');
  auto* dst = reinterpret_cast<unsigned char*>(out.data());
  const auto* src = reinterpret_cast<const unsigned char*>(source.data());
  int rc = -1;
  if (mode == "ATTRIBUTES")
    rc = meshopt_decodeVertexBuffer(dst, count, stride, src, source.size());
  else if (mode == "TRIANGLES")
    rc = count % 3 == 0 ? meshopt_decodeIndexBuffer(dst, count, stride, src, source.size()) : -1;
  else if (mode == "INDICES")
    rc = meshopt_decodeIndexSequence(dst, count, stride, src, source.size());
  else
    ThrowFieldError(file, at + ".mode", "ATTRIBUTES, TRIANGLES or INDICES", "\"" + mode + "\"");
  if (rc != 0)
    ThrowFieldError(file, at, "data meshoptimizer decodes (" + mode + ")",
                    "a stream it refuses (code " + std::to_string(rc) + ")");
  if (filter == "OCTAHEDRAL" && mode == "ATTRIBUTES" && (stride == 4 || stride == 8))
    meshopt_decodeFilterOct(dst, count, stride);
  else if (filter == "QUATERNION" && mode == "ATTRIBUTES" && stride == 8)
    meshopt_decodeFilterQuat(dst, count, stride);
  else if (filter == "EXPONENTIAL" && mode == "ATTRIBUTES")
    meshopt_decodeFilterExp(dst, count, stride);
  else if (filter != "NONE")
    ThrowFieldError(file, at + ".filter",
                    "NONE, OCTAHEDRAL (stride 4 or 8), QUATERNION (stride 8) or EXPONENTIAL "
                    "on ATTRIBUTES",
                    "\"" + filter + "\" on " + mode + " with stride " + std::to_string(stride));
  return out;
}

int Components(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  return 0;
}

// One value of a Draco attribute in the accessor's component type, `n` components.
template <typename T>
bool PutValue(const draco::PointAttribute& att, draco::AttributeValueIndex i, int n, char* out) {
  T v[4] = {};
  if (!att.ConvertValue<T>(i, static_cast<int8_t>(n), v)) return false;
  std::memcpy(out, v, sizeof(T) * static_cast<size_t>(n));
  return true;
}

bool PutComponentValue(const draco::PointAttribute& att, draco::AttributeValueIndex i,
                       int component_type, int n, char* out) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return PutValue<float>(att, i, n, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return PutValue<uint32_t>(att, i, n, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return PutValue<uint16_t>(att, i, n, out);
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return PutValue<int16_t>(att, i, n, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return PutValue<uint8_t>(att, i, n, out);
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return PutValue<int8_t>(att, i, n, out);
    default:
      return false;
  }
}

// accessor.min / max of decoded values, in the accessor's component values (as glTF defines).
void SetBounds(json& accessor, const std::string& data, size_t points, size_t stride, int component,
               int n) {
  const size_t bytes = static_cast<size_t>(GltfComponentBytes(component));
  std::vector<double> lo(static_cast<size_t>(n), 0), hi(static_cast<size_t>(n), 0);
  for (size_t i = 0; i < points; ++i)
    for (size_t c = 0; c < static_cast<size_t>(n); ++c) {
      const double v = ReadGltfComponent(
          reinterpret_cast<const unsigned char*>(data.data()) + i * stride + c * bytes, component,
          false);
      lo[c] = i == 0 ? v : std::min(lo[c], v);
      hi[c] = i == 0 ? v : std::max(hi[c], v);
    }
  if (component == TINYGLTF_COMPONENT_TYPE_FLOAT) {
    accessor["min"] = lo;
    accessor["max"] = hi;
  } else {
    accessor["min"] = json::array();
    accessor["max"] = json::array();
    for (size_t c = 0; c < lo.size(); ++c) {
      accessor["min"].push_back(static_cast<int64_t>(lo[c]));
      accessor["max"].push_back(static_cast<int64_t>(hi[c]));
    }
  }
}

// Float skin weights quantised by Draco no longer sum to 1, as glTF requires of them: each
// vertex's weights are divided by their sum again (as renderers do when they load them).
void NormalizeWeights(std::string& data, size_t points, size_t stride, int n) {
  for (size_t i = 0; i < points; ++i) {
    float w[4] = {};
    std::memcpy(w, data.data() + i * stride, sizeof(float) * static_cast<size_t>(n));
    double sum = 0;
    for (int c = 0; c < n; ++c) sum += w[c];
    if (!(sum > 0)) continue;
    for (int c = 0; c < n; ++c) w[c] = static_cast<float>(w[c] / sum);
    std::memcpy(data.data() + i * stride, w, sizeof(float) * static_cast<size_t>(n));
  }
}

// The decoded glTF under construction: the JSON and one byte string per buffer view.
struct Plain {
  json gltf;
  std::vector<std::string> views;
  std::vector<bool> dead;  // views whose data was compressed and is now decoded elsewhere
};

// Appends a buffer view holding `bytes` (target: 34962 vertex data, 34963 indices); returns it.
size_t AddView(Plain& p, std::string bytes, int target, size_t stride) {
  json view = {{"buffer", 0}, {"byteLength", bytes.size()}, {"target", target}};
  if (stride) view["byteStride"] = stride;
  p.gltf["bufferViews"].push_back(view);
  p.views.push_back(std::move(bytes));
  p.dead.push_back(false);
  return p.views.size() - 1;
}

// One KHR_draco_mesh_compression primitive decoded: its attributes and indices get new buffer
// views, its morph targets (stored uncompressed, as the extension requires) are checked to have
// as many vertices as Draco decoded.
void DecodeDracoPrimitive(Plain& p, json& prim, const std::string& file, const std::string& where) {
  const json ext = prim["extensions"][kDraco];
  const std::string at = where + ".extensions." + kDraco;
  const size_t view = Count(ext, "bufferView", file, at);
  if (view >= p.views.size())
    ThrowFieldError(file, at + ".bufferView", "an existing buffer view", std::to_string(view));
  const std::string& stream = p.views[view];
  draco::DecoderBuffer buffer;
  buffer.Init(stream.data(), stream.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok())
    ThrowFieldError(file, at, "a Draco mesh stream",
                    "one Draco refuses: " + decoded.status().error_msg_string());
  const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
  const size_t points = mesh->num_points();
  json& accessors = p.gltf["accessors"];
  auto accessor = [&](const json& index, const std::string& field) -> json& {
    if (!index.is_number_unsigned() || index.get<size_t>() >= accessors.size())
      ThrowFieldError(file, field, "an existing accessor", index.dump());
    return accessors[index.get<size_t>()];
  };
  if (!ext.contains("attributes") || !ext["attributes"].is_object())
    ThrowFieldError(file, at + ".attributes", "an object of attribute ids", "none");
  for (const auto& [name, id] : ext["attributes"].items()) {
    if (!prim["attributes"].contains(name))
      ThrowFieldError(file, at + ".attributes." + name, "an attribute of the primitive", "none");
    json& a = accessor(prim["attributes"][name], where + ".attributes." + name);
    const draco::PointAttribute* att =
        id.is_number_unsigned() ? mesh->GetAttributeByUniqueId(id.get<uint32_t>()) : nullptr;
    if (att == nullptr)
      ThrowFieldError(file, at + ".attributes." + name, "an attribute id of the Draco stream",
                      id.dump());
    const int component = a.value("componentType", 0);
    const int n = Components(a.value("type", ""));
    const int bytes = GltfComponentBytes(component);
    if (n == 0 || bytes == 0 || a.value("count", size_t{0}) != points)
      ThrowFieldError(file, where + ".attributes." + name,
                      "an accessor of " + std::to_string(points) + " values (as Draco decoded)",
                      a.dump());
    // Vertex attributes start on 4-byte boundaries: elements are padded to a multiple of 4.
    const size_t element = static_cast<size_t>(n * bytes), stride = (element + 3) / 4 * 4;
    std::string data(points * stride, '\0');
    for (size_t i = 0; i < points; ++i)
      if (!PutComponentValue(*att, att->mapped_index(draco::PointIndex(static_cast<uint32_t>(i))),
                             component, n, data.data() + i * stride))
        ThrowFieldError(file, at + ".attributes." + name,
                        "values convertible to the accessor's component type",
                        "Draco data type " + std::to_string(att->data_type()));
    if (component == TINYGLTF_COMPONENT_TYPE_FLOAT && name == "WEIGHTS_0" &&
        !prim["attributes"].contains("WEIGHTS_1"))
      NormalizeWeights(data, points, stride, n);
    // Draco's quantisation moves values: the bounds the accessor declares are those decoded.
    if (a.contains("min") || a.contains("max")) SetBounds(a, data, points, stride, component, n);
    a["bufferView"] = AddView(p, std::move(data), 34962, stride == element ? 0 : stride);
    a.erase("byteOffset");
  }
  if (!prim.contains("indices"))
    ThrowFieldError(file, where + ".indices", "an indices accessor for the Draco faces", "none");
  json& ia = accessor(prim["indices"], where + ".indices");
  const int index_type = ia.value("componentType", 0);
  const size_t index_bytes = static_cast<size_t>(GltfComponentBytes(index_type));
  const size_t faces = mesh->num_faces();
  if (index_type == TINYGLTF_COMPONENT_TYPE_FLOAT || index_bytes == 0 ||
      ia.value("count", size_t{0}) != faces * 3)
    ThrowFieldError(
        file, where + ".indices",
        "an unsigned accessor of " + std::to_string(faces * 3) + " indices (as Draco decoded)",
        ia.dump());
  std::string indices(faces * 3 * index_bytes, '\0');
  for (size_t f = 0; f < faces; ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = mesh->face(draco::FaceIndex(static_cast<uint32_t>(f)))[k].value();
      std::memcpy(indices.data() + (f * 3 + static_cast<size_t>(k)) * index_bytes, &v, index_bytes);
    }
  ia["bufferView"] = AddView(p, std::move(indices), 34963, 0);
  ia.erase("byteOffset");
  for (size_t t = 0; t < prim.value("targets", json::array()).size(); ++t)
    for (const auto& [name, index] : prim["targets"][t].items()) {
      const std::string field = where + ".targets[" + std::to_string(t) + "]." + name;
      if (accessor(index, field).value("count", size_t{0}) != points)
        ThrowFieldError(file, field,
                        std::to_string(points) +
                            " values, the vertices Draco decoded (morph targets need a "
                            "Draco encoding that keeps the vertex order)",
                        std::to_string(accessor(index, field).value("count", size_t{0})));
    }
  p.dead[view] = true;
  prim["extensions"].erase(kDraco);
  if (prim["extensions"].empty()) prim.erase("extensions");
}

// Every live view into one binary chunk (each on an 8-byte boundary), the indices renumbered
// where the glTF refers to buffer views, one buffer left.
std::string Repack(Plain& p) {
  std::vector<int64_t> renumber(p.views.size(), -1);
  json views = json::array();
  std::string bin;
  json& old_views = p.gltf["bufferViews"];
  for (size_t i = 0; i < p.views.size(); ++i) {
    if (p.dead[i]) continue;
    bin.append((8 - bin.size() % 8) % 8, '\0');
    json v = old_views[i];
    v["buffer"] = 0;
    v["byteOffset"] = bin.size();
    v["byteLength"] = p.views[i].size();
    if (v.contains("extensions")) {
      v["extensions"].erase(kMeshopt);
      if (v["extensions"].empty()) v.erase("extensions");
    }
    bin += p.views[i];
    renumber[i] = static_cast<int64_t>(views.size());
    views.push_back(std::move(v));
  }
  bin.append((4 - bin.size() % 4) % 4, '\0');
  auto fix = [&](json& object) {
    if (object.is_object() && object.contains("bufferView") &&
        object["bufferView"].is_number_unsigned() &&
        object["bufferView"].get<size_t>() < renumber.size())
      object["bufferView"] = renumber[object["bufferView"].get<size_t>()];
  };
  for (json& a : p.gltf["accessors"]) {
    fix(a);
    if (a.contains("sparse")) {
      fix(a["sparse"]["indices"]);
      fix(a["sparse"]["values"]);
    }
  }
  if (p.gltf.contains("images"))
    for (json& image : p.gltf["images"]) fix(image);
  p.gltf["bufferViews"] = std::move(views);
  p.gltf["buffers"] = json::array({{{"byteLength", bin.size()}}});
  return bin;
}

void EraseName(json& gltf, const char* key, const std::string& name) {
  if (!gltf.contains(key) || !gltf[key].is_array()) return;
  json& list = gltf[key];
  list.erase(std::remove(list.begin(), list.end(), json(name)), list.end());
  if (list.empty()) gltf.erase(key);
}

}  // namespace

std::string MakeGlb(std::string json_text, const std::string& bin) {
  json_text.append((4 - json_text.size() % 4) % 4, ' ');
  std::string glb = "glTF";
  auto u32 = [&](size_t v) {
    const auto w = static_cast<uint32_t>(v);
    glb.append(reinterpret_cast<const char*>(&w), 4);
  };
  u32(2);
  u32(12 + 8 + json_text.size() + (bin.empty() ? 0 : 8 + bin.size()));
  u32(json_text.size());
  glb += "JSON" + json_text;
  if (!bin.empty()) {
    u32(bin.size());
    glb += std::string("BIN\0", 4) + bin;
  }
  return glb;
}

std::vector<std::string> CompressionExtensionsUsed(const json& gltf) {
  std::vector<std::string> out;
  if (!gltf.is_object() || !gltf.contains("extensionsUsed") || !gltf["extensionsUsed"].is_array())
    return out;
  for (const auto& e : gltf["extensionsUsed"])
    if (e == kMeshopt || e == kDraco) out.push_back(e.get<std::string>());
  return out;
}

std::string DecompressGltf(const json& gltf, std::string_view bytes, bool binary,
                           const std::string& name, const std::filesystem::path& base_dir) {
  Plain p;
  p.gltf = gltf;
  const std::vector<std::string> buffers = ReadBuffers(gltf, bytes, binary, name, base_dir);
  const json& views = gltf.value("bufferViews", json::array());
  size_t decoded = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    const std::string where = Index("bufferViews", i);
    const json& v = views[i];
    const bool meshopt = v.contains("extensions") && v["extensions"].contains(kMeshopt);
    p.views.push_back(meshopt ? DecodeMeshoptView(v, buffers, name, where)
                              : ViewBytes(v, buffers, name, where));
    p.dead.push_back(false);
    decoded += p.views.back().size();
    if (decoded > kMaxDecoded)
      ThrowFieldError(name, where, "at most 2 GiB of geometry in all", "more");
  }
  if (p.gltf.contains("meshes"))
    for (size_t m = 0; m < p.gltf["meshes"].size(); ++m) {
      json& mesh = p.gltf["meshes"][m];
      for (size_t k = 0; k < mesh.value("primitives", json::array()).size(); ++k) {
        json& prim = mesh["primitives"][k];
        if (prim.contains("extensions") && prim["extensions"].contains(kDraco))
          DecodeDracoPrimitive(p, prim, name, Index("meshes", m) + "." + Index("primitives", k));
      }
    }
  std::string bin = Repack(p);
  for (const char* ext : {kMeshopt, kDraco}) {
    EraseName(p.gltf, "extensionsUsed", ext);
    EraseName(p.gltf, "extensionsRequired", ext);
  }
  if (bin.size() > kMaxDecoded) ThrowFieldError(name, "bufferViews", "at most 2 GiB", "more");
  return MakeGlb(p.gltf.dump(), bin);
}

}  // namespace facemo
