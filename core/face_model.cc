#include "core/face_model.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string_view>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/gltf_compression.h"
#include "core/numbers.h"

namespace facemo {

namespace {

// Images are kept as the bytes they are (the writer puts the same buffer view back): nothing is
// decoded or re-encoded, so a JPEG texture stays the same JPEG.
bool KeepImageAsIs(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                   const unsigned char* bytes, int size, void*) {
  image->as_is = true;
  if (image->bufferView < 0 && bytes != nullptr && size > 0)
    image->image.assign(bytes, bytes + size);
  return true;
}

int ComponentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

}  // namespace

int GltfComponentBytes(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

double ReadGltfComponent(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const int8_t v = static_cast<int8_t>(p[0]);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    default:
      return 0;
  }
}

namespace {

// The bytes of `count` elements of `element_bytes` at byte_offset in a buffer view, checked
// against the buffer; returns the stride.
const unsigned char* ViewBytes(const tinygltf::Model& m, const std::string& file, int view,
                               size_t byte_offset, size_t count, size_t element_bytes,
                               size_t* stride, const std::string& what) {
  if (view < 0 || static_cast<size_t>(view) >= m.bufferViews.size())
    ThrowFieldError(file, what + ".bufferView", "an existing buffer view", std::to_string(view));
  const tinygltf::BufferView& bv = m.bufferViews[static_cast<size_t>(view)];
  if (bv.buffer < 0 || static_cast<size_t>(bv.buffer) >= m.buffers.size())
    ThrowFieldError(file, "bufferViews[" + std::to_string(view) + "].buffer", "an existing buffer",
                    std::to_string(bv.buffer));
  const auto& data = m.buffers[static_cast<size_t>(bv.buffer)].data;
  *stride = bv.byteStride ? bv.byteStride : element_bytes;
  const size_t need = count == 0 ? 0 : byte_offset + (count - 1) * *stride + element_bytes;
  if (*stride < element_bytes || need > bv.byteLength ||
      bv.byteOffset + bv.byteLength > data.size())
    ThrowFieldError(
        file, what, "data inside its buffer view and buffer",
        std::to_string(need) + " bytes from a view of " + std::to_string(bv.byteLength));
  return data.data() + bv.byteOffset + byte_offset;
}

// An accessor as doubles, count x components (sparse accessors applied).
Eigen::MatrixXd ReadAccessor(const tinygltf::Model& m, const std::string& file, int index) {
  const std::string what = "accessors[" + std::to_string(index) + "]";
  if (index < 0 || static_cast<size_t>(index) >= m.accessors.size())
    ThrowFieldError(file, what, "an existing accessor", "none");
  const tinygltf::Accessor& a = m.accessors[static_cast<size_t>(index)];
  const int comps = ComponentCount(a.type), bytes = GltfComponentBytes(a.componentType);
  if (comps == 0 || bytes == 0)
    ThrowFieldError(file, what + ".type", "SCALAR, VEC2..4 or MAT4 of a known component type",
                    std::to_string(a.type));
  // Bounded by what the file holds: every element takes at least one byte of some buffer.
  size_t total = 0;
  for (const auto& b : m.buffers) total += b.data.size();
  if (a.count > total)
    ThrowFieldError(file, what + ".count", "at most the bytes of the buffers",
                    std::to_string(a.count));
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(a.count), comps);
  if (a.bufferView >= 0) {
    size_t stride = 0;
    const unsigned char* p = ViewBytes(m, file, a.bufferView, a.byteOffset, a.count,
                                       static_cast<size_t>(comps * bytes), &stride, what);
    for (size_t i = 0; i < a.count; ++i)
      for (int c = 0; c < comps; ++c)
        out(static_cast<Eigen::Index>(i), c) = ReadGltfComponent(
            p + i * stride + static_cast<size_t>(c * bytes), a.componentType, a.normalized);
  }
  if (a.sparse.isSparse) {
    const size_t n = static_cast<size_t>(std::max(a.sparse.count, 0));
    const int ib = GltfComponentBytes(a.sparse.indices.componentType);
    const int it = a.sparse.indices.componentType;
    const bool unsigned_type = it == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                               it == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
                               it == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    if (n > a.count || ib == 0 || !unsigned_type)
      ThrowFieldError(file, what + ".sparse", "at most count indices of an unsigned integer type",
                      std::to_string(n));
    size_t is = 0, vs = 0;
    const unsigned char* ip =
        ViewBytes(m, file, a.sparse.indices.bufferView,
                  static_cast<size_t>(std::max(a.sparse.indices.byteOffset, 0)), n,
                  static_cast<size_t>(ib), &is, what + ".sparse.indices");
    const unsigned char* vp =
        ViewBytes(m, file, a.sparse.values.bufferView,
                  static_cast<size_t>(std::max(a.sparse.values.byteOffset, 0)), n,
                  static_cast<size_t>(comps * bytes), &vs, what + ".sparse.values");
    for (size_t k = 0; k < n; ++k) {
      const auto i = static_cast<size_t>(
          ReadGltfComponent(ip + k * is, a.sparse.indices.componentType, false));
      if (i >= a.count)
        ThrowFieldError(file, what + ".sparse.indices", "indices below count", std::to_string(i));
      for (int c = 0; c < comps; ++c)
        out(static_cast<Eigen::Index>(i), c) = ReadGltfComponent(
            vp + k * vs + static_cast<size_t>(c * bytes), a.componentType, a.normalized);
    }
  }
  return out;
}

// mesh.extras.targetNames, else (as UniVRM and other exporters write them) the first
// primitive's extras.targetNames.
std::vector<std::string> TargetNamesOf(const tinygltf::Mesh& mesh) {
  std::vector<std::string> names;
  const tinygltf::Value* holder = nullptr;
  if (mesh.extras.Has("targetNames"))
    holder = &mesh.extras;
  else if (!mesh.primitives.empty() && mesh.primitives[0].extras.Has("targetNames"))
    holder = &mesh.primitives[0].extras;
  if (holder == nullptr) return names;
  const tinygltf::Value& v = holder->Get("targetNames");
  for (size_t i = 0; i < v.ArrayLen(); ++i) {
    const tinygltf::Value& s = v.Get(static_cast<int>(i));
    names.push_back(s.IsString() ? s.Get<std::string>() : "target" + std::to_string(i));
  }
  return names;
}

size_t TargetCount(const tinygltf::Mesh& mesh) {
  size_t n = 0;
  for (const auto& p : mesh.primitives) n = std::max(n, p.targets.size());
  return n;
}

Eigen::Matrix4d NodeMatrix(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int i = 0; i < 16; ++i) m(i % 4, i / 4) = n.matrix[static_cast<size_t>(i)];
    return m;
  }
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3)
    t.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4)
    t.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2])
                 .normalized());
  if (n.scale.size() == 3) t.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
  return t.matrix();
}

// An image's media type from its file name, else from its first bytes ("" when neither says).
std::string ImageMimeType(const std::string& uri, const std::vector<unsigned char>& bytes) {
  std::string ext = std::filesystem::path(uri).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ktx2") return "image/ktx2";
  if (ext == ".webp") return "image/webp";
  if (ext == ".avif") return "image/avif";
  auto starts = [&](std::initializer_list<int> magic) {
    size_t i = 0;
    for (int b : magic)
      if (i >= bytes.size() || bytes[i++] != b) return false;
    return true;
  };
  if (starts({0x89, 'P', 'N', 'G'})) return "image/png";
  if (starts({0xFF, 0xD8, 0xFF})) return "image/jpeg";
  if (starts({0xAB, 'K', 'T', 'X', ' ', '2', '0'})) return "image/ktx2";
  if (bytes.size() > 12 && starts({'R', 'I', 'F', 'F'}) && bytes[8] == 'W' && bytes[9] == 'E')
    return "image/webp";
  if (bytes.size() > 12 && bytes[4] == 'f' && bytes[5] == 't' && bytes[6] == 'y' &&
      bytes[7] == 'p' && bytes[8] == 'a' && bytes[9] == 'v' && bytes[10] == 'i')
    return "image/avif";
  return "";
}

// A texture's image: its own source (PNG or JPEG, the fallback when a texture extension is only
// used), else the one a texture extension names (EXT_texture_webp, EXT_texture_avif,
// KHR_texture_basisu); -1 when there is none.
int TextureSource(const tinygltf::Texture& t) {
  if (t.source >= 0) return t.source;
  for (const char* ext : {"EXT_texture_webp", "EXT_texture_avif", "KHR_texture_basisu"}) {
    const auto it = t.extensions.find(ext);
    if (it == t.extensions.end() || !it->second.IsObject()) continue;
    const tinygltf::Value& source = it->second.Get("source");
    if (source.IsInt()) return source.Get<int>();
    if (source.IsNumber()) return static_cast<int>(source.GetNumberAsDouble());
  }
  return -1;
}

// A triangle primitive's triangles (its indices, or its vertices in order), each index checked as
// read (doubles) before it becomes an int: an index past the vertices is bad input, whatever its
// size. `what` names the indices in messages.
std::vector<Eigen::Vector3i> PrimitiveTriangles(const tinygltf::Model& m, const std::string& file,
                                                const tinygltf::Primitive& p, Eigen::Index vertices,
                                                const std::string& what) {
  Eigen::MatrixXd idx;
  if (p.indices >= 0) {
    idx = ReadAccessor(m, file, p.indices);
  } else {
    idx.resize(vertices, 1);
    for (Eigen::Index i = 0; i < vertices; ++i) idx(i, 0) = static_cast<double>(i);
  }
  std::vector<Eigen::Vector3i> triangles;
  for (Eigen::Index k = 0; k + 2 < idx.rows(); k += 3) {
    for (int c = 0; c < 3; ++c) {
      const double v = idx(k + c, 0);
      if (!(v >= 0 && v < static_cast<double>(vertices)))
        ThrowFieldError(file, what,
                        "vertex indices below the vertex count " + std::to_string(vertices),
                        FormatFixed(v, 0));
    }
    triangles.emplace_back(static_cast<int>(idx(k, 0)), static_cast<int>(idx(k + 1, 0)),
                           static_cast<int>(idx(k + 2, 0)));
  }
  return triangles;
}

// Morph target t's POSITION displacements of a primitive of `vertices` vertices (zero when the
// target moves no position); `what` names the primitive in messages.
Eigen::MatrixXd TargetDelta(const tinygltf::Model& m, const std::string& file,
                            const tinygltf::Primitive& p, size_t t, Eigen::Index vertices,
                            const std::string& what) {
  const auto tp = p.targets[t].find("POSITION");
  if (tp == p.targets[t].end()) return Eigen::MatrixXd::Zero(vertices, 3);
  Eigen::MatrixXd d = ReadAccessor(m, file, tp->second);
  if (d.rows() != vertices || d.cols() != 3)
    ThrowFieldError(file, what + "morph target " + std::to_string(t) + " POSITION",
                    std::to_string(vertices) + " VEC3", std::to_string(d.rows()));
  return d;
}

// Where a node's mesh sits in the scene at rest. Unskinned: the world transform of the node.
// Skinned: a joint's world transform times its inverse bind matrix (identity when the skin has
// none), which is the mesh's bind-shape placement for every joint of a skin at rest; it carries,
// for example, the dequantisation KHR_mesh_quantization writers fold into the skin.
Eigen::Matrix4d MeshPlacement(const tinygltf::Model& model, const std::string& file, int node) {
  std::vector<int> parent(model.nodes.size(), -1);
  for (size_t i = 0; i < model.nodes.size(); ++i)
    for (int c : model.nodes[i].children)
      if (c >= 0 && static_cast<size_t>(c) < parent.size())
        parent[static_cast<size_t>(c)] = static_cast<int>(i);
  auto world = [&](int start) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    std::set<int> visited;
    for (int k = start;
         k >= 0 && static_cast<size_t>(k) < parent.size() && visited.insert(k).second;
         k = parent[static_cast<size_t>(k)])
      m = NodeMatrix(model.nodes[static_cast<size_t>(k)]) * m;
    return m;
  };
  const auto& n = model.nodes[static_cast<size_t>(node)];
  if (n.skin < 0) return world(node);
  if (static_cast<size_t>(n.skin) >= model.skins.size() ||
      model.skins[static_cast<size_t>(n.skin)].joints.empty())
    return Eigen::Matrix4d::Identity();
  const tinygltf::Skin& skin = model.skins[static_cast<size_t>(n.skin)];
  Eigen::Matrix4d ibm = Eigen::Matrix4d::Identity();
  if (skin.inverseBindMatrices >= 0) {
    const Eigen::MatrixXd m = ReadAccessor(model, file, skin.inverseBindMatrices);
    if (m.rows() < 1 || m.cols() != 16)
      ThrowFieldError(file, "skins[" + std::to_string(n.skin) + "].inverseBindMatrices",
                      "a MAT4 accessor", std::to_string(m.cols()) + " components");
    for (int k = 0; k < 16; ++k) ibm(k % 4, k / 4) = m(0, k);
  }
  return world(skin.joints[0]) * ibm;
}

// The expressions binding targets of mesh `mesh`, appended to its deltas (each the weighted sum
// of its binds' deltas), unless a target has the same name.
void AppendExpressionDeltas(const std::vector<FaceExpression>& expressions, int mesh,
                            std::vector<std::string>& names,
                            std::vector<Eigen::MatrixX3f>& deltas) {
  const size_t own = deltas.size();
  for (const auto& e : expressions) {
    if (std::find(names.begin(), names.end(), e.name) != names.end()) continue;
    if (own == 0) return;
    Eigen::MatrixX3f d = Eigen::MatrixX3f::Zero(deltas[0].rows(), 3);
    bool binds_here = false;
    for (const auto& b : e.binds)
      if (b.mesh == mesh && b.target >= 0 && static_cast<size_t>(b.target) < own) {
        d += static_cast<float>(b.weight) * deltas[static_cast<size_t>(b.target)];
        binds_here = true;
      }
    if (!binds_here) continue;
    names.push_back(e.name);
    deltas.push_back(d);
  }
}

}  // namespace

namespace {

// glTF's extensionsRequired are read before tinygltf parses the buffers: an extension neither
// facemo nor tinygltf can honour would otherwise surface as a buffer-size error that names
// nothing the user can act on. Compressed geometry is decoded first (core/gltf_compression.h);
// extensions that only add material or texture data are kept as the file has them: the texture
// formats among them (WebP, AVIF, KTX2 with Basis Universal) are carried into every face.glb and
// the viewer (three.js plays them), and the preview draws those it cannot decode in their base
// colour.
void CheckRequiredExtensions(const nlohmann::json& j, const std::string& name) {
  if (!j.is_object() || !j.contains("extensionsRequired") || !j["extensionsRequired"].is_array())
    return;
  for (const auto& e : j["extensionsRequired"]) {
    if (!e.is_string()) continue;
    const std::string ext = e.get<std::string>();
    if (ext == "KHR_mesh_quantization" || ext == "KHR_texture_transform" ||
        ext == "KHR_texture_basisu" || ext == "EXT_texture_webp" || ext == "EXT_texture_avif" ||
        ext == "KHR_lights_punctual" || ext == "EXT_meshopt_compression" ||
        ext == "KHR_draco_mesh_compression" || ext.rfind("KHR_materials_", 0) == 0)
      continue;
    throw Error(name + ": extensionsRequired: " + ext +
                ", an extension facemo does not know: export the head again without it");
  }
}

// The JSON chunk of a GLB (bounded by the bytes there are), or "" when the header is not one.
std::string GlbJsonChunk(std::string_view bytes) {
  if (bytes.size() < 20 || bytes.substr(0, 4) != "glTF" || bytes.substr(16, 4) != "JSON") return "";
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  if (length > bytes.size() - 20) return "";
  return std::string(bytes.substr(20, length));
}

}  // namespace

FaceModel::FaceModel() : model_(std::make_unique<tinygltf::Model>()) {}
FaceModel::FaceModel(FaceModel&&) noexcept = default;
FaceModel& FaceModel::operator=(FaceModel&&) noexcept = default;
FaceModel::~FaceModel() = default;

FaceModel FaceModel::Load(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path.string() + ": no such file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > std::numeric_limits<unsigned int>::max())
    throw Error(path.string() + ": cannot read glTF: " + (ec ? ec.message() : "larger than 4 GiB"));
  // Read once: the kind is told by the first bytes (the GLB magic, or a JSON object), the
  // required extensions are checked, then tinygltf parses the same bytes (external buffers and
  // images of a .gltf are found beside it).
  std::string bytes(size, '\0');
  std::ifstream(path, std::ios::binary).read(bytes.data(), static_cast<std::streamsize>(size));
  const bool binary = bytes.compare(0, 4, "glTF") == 0;
  const size_t first = bytes.find_first_not_of(" \t\r\n");
  if (!binary && (first == std::string::npos || bytes[first] != '{'))
    throw Error(path.string() +
                ": expected a glTF 2.0 face (GLB starting 'glTF', or .gltf JSON), found "
                "neither");
  return Parse(bytes, binary, path, path.parent_path().string());
}

FaceModel FaceModel::LoadBinary(std::span<const uint8_t> glb, const std::filesystem::path& name) {
  if (glb.size() > std::numeric_limits<unsigned int>::max())
    throw Error(name.string() + ": cannot read glTF: larger than 4 GiB");
  return Parse(std::string_view(reinterpret_cast<const char*>(glb.data()), glb.size()), true, name,
               "");
}

FaceModel FaceModel::Parse(std::string_view bytes, bool binary, const std::filesystem::path& name,
                           const std::string& base_dir) {
  const std::string chunk = binary ? GlbJsonChunk(bytes) : std::string();
  nlohmann::json j;
  try {
    const std::string_view text = binary ? std::string_view(chunk) : bytes;
    j = nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception&) {
    j = nullptr;  // not JSON: tinygltf says where
  }
  CheckRequiredExtensions(j, name.string());
  FaceModel face;
  face.path_ = name;
  face.decompressed_ = CompressionExtensionsUsed(j);
  std::string plain;
  if (!face.decompressed_.empty()) {
    plain = DecompressGltf(j, bytes, binary, name.string(), base_dir);
    bytes = plain;
    binary = true;
  }
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageAsIs, nullptr);
  std::string err, warn;
  const auto length = static_cast<unsigned int>(bytes.size());
  const bool ok =
      binary ? loader.LoadBinaryFromMemory(face.model_.get(), &err, &warn,
                                           reinterpret_cast<const unsigned char*>(bytes.data()),
                                           length, base_dir)
             : loader.LoadASCIIFromString(face.model_.get(), &err, &warn, bytes.data(), length,
                                          base_dir);
  if (!ok) throw Error(name.string() + ": cannot read glTF: " + (err.empty() ? warn : err));
  face.Index();
  return face;
}

FaceModel FaceModel::FromModel(tinygltf::Model model, const std::filesystem::path& name) {
  FaceModel face;
  face.path_ = name;
  *face.model_ = std::move(model);
  face.Index();
  return face;
}

FaceModel FaceModel::FromMesh(const MeshSource& src, const std::filesystem::path& name) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = src.generator;
  m.buffers.emplace_back();
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = AppendFloatAccessor(m, src.rest, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["NORMAL"] = AppendFloatAccessor(m, src.normals, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.indices = AppendIndexAccessor(m, src.triangles);
  tinygltf::Mesh mesh;
  mesh.name = src.name;
  tinygltf::Value::Array names;
  for (size_t t = 0; t < src.target_names.size(); ++t) {
    std::map<std::string, int> target;
    target["POSITION"] = AppendFloatAccessor(m, src.deltas[t], TINYGLTF_TARGET_ARRAY_BUFFER);
    prim.targets.push_back(target);
    names.emplace_back(src.target_names[t]);
    mesh.weights.push_back(0.0);
  }
  tinygltf::Material mat;
  mat.name = "skin";
  mat.pbrMetallicRoughness.baseColorFactor = {0.85, 0.66, 0.56, 1.0};
  mat.pbrMetallicRoughness.metallicFactor = 0.0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.7;
  mat.doubleSided = src.double_sided;
  m.materials.push_back(mat);
  prim.material = 0;
  mesh.primitives.push_back(prim);
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(names);
  if (!src.marker_vertices.empty()) {
    tinygltf::Value::Object marked;
    for (const auto& [label, v] : src.marker_vertices) marked[label] = tinygltf::Value(v);
    extras["facemo_marker_vertices"] = tinygltf::Value(marked);
  }
  mesh.extras = tinygltf::Value(extras);
  m.meshes.push_back(mesh);
  tinygltf::Node node;
  node.name = src.name;
  node.mesh = 0;
  m.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.name = "facemo";
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  return FromModel(std::move(m), name);
}

void FaceModel::Index() {
  const std::string file = path_.string();
  names_.clear();
  std::set<std::string> seen;
  for (size_t i = 0; i < model_->meshes.size(); ++i) {
    const tinygltf::Mesh& mesh = model_->meshes[i];
    const size_t n = TargetCount(mesh);
    if (n == 0) continue;
    for (const auto& p : mesh.primitives) {
      if (p.targets.size() != n)
        ThrowFieldError(file, "meshes[" + std::to_string(i) + "].primitives",
                        "the same number of morph targets in every primitive",
                        std::to_string(p.targets.size()) + " and " + std::to_string(n));
    }
    const auto names = TargetNamesOf(mesh);
    if (names.size() != n)
      ThrowFieldError(file, "meshes[" + std::to_string(i) + "].extras.targetNames",
                      std::to_string(n) + " names (one per morph target)",
                      std::to_string(names.size()));
    for (const auto& s : names)
      if (seen.insert(s).second) names_.push_back(s);
  }
  if (names_.empty())
    throw Error(file + ": expected meshes with morph targets named in mesh.extras.targetNames");
  ReadExpressions();
  CheckTexturePayloads();
}

// An image a texture extension declares (WebP, AVIF, KTX2) must hold what it says: facemo carries
// it into every face.glb and the viewer, so a broken one is refused here, named, rather than
// passed on to fail in a player. (PNG and JPEG whose media type is wrong are common in the wild
// and every player reads them by their bytes: they are kept.)
void FaceModel::CheckTexturePayloads() const {
  const tinygltf::Model& m = *model_;
  for (size_t i = 0; i < m.images.size(); ++i) {
    const tinygltf::Image& image = m.images[i];
    const std::string& mime = image.mimeType;
    if (mime != "image/webp" && mime != "image/avif" && mime != "image/ktx2") continue;
    std::vector<unsigned char> head;
    if (image.bufferView >= 0 && static_cast<size_t>(image.bufferView) < m.bufferViews.size()) {
      const size_t length = m.bufferViews[static_cast<size_t>(image.bufferView)].byteLength;
      size_t stride = 0;
      const unsigned char* bytes = ViewBytes(m, path_.string(), image.bufferView, 0, length, 1,
                                             &stride, "images[" + std::to_string(i) + "]");
      head.assign(bytes, bytes + std::min<size_t>(length, 16));
    } else {
      head.assign(image.image.begin(),
                  image.image.begin() +
                      static_cast<std::ptrdiff_t>(std::min<size_t>(image.image.size(), 16)));
    }
    if (head.empty()) continue;  // an external file tinygltf did not load: nothing to judge
    if (ImageMimeType("", head) != mime)
      ThrowFieldError(
          path_.string(), "images[" + std::to_string(i) + "]",
          "the " + mime + " payload its mimeType declares (a texture extension's image)",
          ImageMimeType("", head).empty() ? "bytes of no image format" : ImageMimeType("", head));
  }
}

namespace {

// VRM 0.x preset names in VRM 1.0's words (docs/formats/face-glb.md, "VRM heads").
std::string Vrm1Name(const std::string& preset) {
  static const std::map<std::string, std::string> kRenamed = {{"a", "aa"},
                                                              {"i", "ih"},
                                                              {"u", "ou"},
                                                              {"e", "ee"},
                                                              {"o", "oh"},
                                                              {"joy", "happy"},
                                                              {"sorrow", "sad"},
                                                              {"fun", "relaxed"},
                                                              {"blink_l", "blinkLeft"},
                                                              {"blink_r", "blinkRight"},
                                                              {"lookup", "lookUp"},
                                                              {"lookdown", "lookDown"},
                                                              {"lookleft", "lookLeft"},
                                                              {"lookright", "lookRight"}};
  const auto it = kRenamed.find(preset);
  return it == kRenamed.end() ? preset : it->second;
}

double NumberOf(const tinygltf::Value& v) {
  return v.IsNumber() ? v.GetNumberAsDouble() : (v.IsInt() ? v.Get<int>() : std::nan(""));
}

// Members of a VRM JSON object, with what an absent or mistyped one stands for.
double NumberMember(const tinygltf::Value& v, const char* key, double absent) {
  return v.Has(key) ? NumberOf(v.Get(key)) : absent;
}
bool BoolMember(const tinygltf::Value& v, const char* key) {
  return v.Has(key) && v.Get(key).IsBool() && v.Get(key).Get<bool>();
}
std::string StringMember(const tinygltf::Value& v, const char* key, const std::string& absent) {
  return v.Has(key) && v.Get(key).IsString() ? v.Get(key).Get<std::string>() : absent;
}

// A whole number in [0, size).
bool IsIndex(double v, size_t size) {
  return v >= 0 && v < static_cast<double>(size) && v == std::floor(v);
}

}  // namespace

void FaceModel::ReadExpressions() {
  const std::string file = path_.string();
  expressions_.clear();
  expressions_source_.clear();
  auto bind = [&](const std::string& field, double mesh, const tinygltf::Value& bind_value,
                  double full) {
    if (!IsIndex(mesh, model_->meshes.size()))
      ThrowFieldError(file, field, "a mesh of the file", FormatFixed(mesh, 0));
    const size_t n = TargetCount(model_->meshes[static_cast<size_t>(mesh)]);
    const double t = NumberMember(bind_value, "index", -1);
    if (!IsIndex(t, n))
      ThrowFieldError(
          file, field + ".index",
          "a morph target of mesh " + FormatFixed(mesh, 0) + " (it has " + std::to_string(n) + ")",
          FormatFixed(t, 0));
    const double weight = NumberMember(bind_value, "weight", full);
    if (!(weight >= 0 && weight <= full))
      ThrowFieldError(file, field + ".weight", "a weight from 0 to " + FormatFixed(full, 0),
                      FormatFixed(weight, 3));
    return FaceExpression::Bind{static_cast<int>(mesh), static_cast<int>(t), weight / full};
  };
  const auto vrm1 = model_->extensions.find("VRMC_vrm");
  const auto vrm0 = model_->extensions.find("VRM");
  if (vrm1 != model_->extensions.end() && vrm1->second.Has("expressions")) {
    expressions_source_ = "VRM 1.0";
    const tinygltf::Value& all = vrm1->second.Get("expressions");
    for (const char* group : {"preset", "custom"}) {
      if (!all.Has(group) || !all.Get(group).IsObject()) continue;
      const tinygltf::Value& g = all.Get(group);
      for (const auto& key : g.Keys()) {
        const tinygltf::Value& e = g.Get(key);
        FaceExpression x;
        x.name = key;
        x.binary = BoolMember(e, "isBinary");
        const std::string at = "extensions.VRMC_vrm.expressions." + std::string(group) + "." + key;
        if (e.Has("morphTargetBinds")) {
          const tinygltf::Value& binds = e.Get("morphTargetBinds");
          for (size_t b = 0; b < binds.ArrayLen(); ++b) {
            const tinygltf::Value& v = binds.Get(static_cast<int>(b));
            const std::string field = at + ".morphTargetBinds[" + std::to_string(b) + "]";
            const double node = NumberMember(v, "node", -1);
            if (!IsIndex(node, model_->nodes.size()))
              ThrowFieldError(file, field + ".node", "a node of the file", FormatFixed(node, 0));
            x.binds.push_back(bind(field, model_->nodes[static_cast<size_t>(node)].mesh, v, 1.0));
          }
        }
        expressions_.push_back(std::move(x));
      }
    }
  } else if (vrm0 != model_->extensions.end() && vrm0->second.Has("blendShapeMaster")) {
    expressions_source_ = "VRM 0.x";
    const tinygltf::Value& groups = vrm0->second.Get("blendShapeMaster").Get("blendShapeGroups");
    for (size_t i = 0; i < groups.ArrayLen(); ++i) {
      const tinygltf::Value& e = groups.Get(static_cast<int>(i));
      const std::string preset = StringMember(e, "presetName", "unknown");
      FaceExpression x;
      x.name = preset != "unknown" && !preset.empty()
                   ? Vrm1Name(preset)
                   : StringMember(e, "name", "group" + std::to_string(i));
      x.binary = BoolMember(e, "isBinary");
      const std::string at =
          "extensions.VRM.blendShapeMaster.blendShapeGroups[" + std::to_string(i) + "]";
      if (e.Has("binds")) {
        const tinygltf::Value& binds = e.Get("binds");
        for (size_t b = 0; b < binds.ArrayLen(); ++b) {
          const tinygltf::Value& v = binds.Get(static_cast<int>(b));
          const std::string field = at + ".binds[" + std::to_string(b) + "]";
          x.binds.push_back(bind(field, NumberMember(v, "mesh", -1), v, 100.0));
        }
      }
      expressions_.push_back(std::move(x));
    }
  }
}

std::vector<std::string> FaceModel::morph_meshes() const {
  std::vector<std::string> out;
  for (const auto& m : model_->meshes)
    if (TargetCount(m) > 0) out.push_back(m.name);
  return out;
}

int FaceModel::animation_count() const { return static_cast<int>(model_->animations.size()); }
std::vector<std::string> FaceModel::animation_names() const {
  std::vector<std::string> out;
  for (const auto& a : model_->animations) out.push_back(a.name);
  return out;
}
int FaceModel::skin_count() const { return static_cast<int>(model_->skins.size()); }
std::vector<std::string> FaceModel::extensions_used() const { return model_->extensionsUsed; }
std::vector<std::string> FaceModel::extensions_required() const {
  return model_->extensionsRequired;
}

std::vector<std::string> FaceModel::StillTargets() const {
  std::map<std::string, bool> moves;  // name -> moves a vertex of some mesh
  for (const auto& mesh : morph_meshes()) {
    const FaceMeshGeometry g = Geometry(mesh);
    for (size_t t = 0; t < g.target_names.size(); ++t)
      moves[g.target_names[t]] |= g.deltas[t].size() > 0 && g.deltas[t].cwiseAbs().maxCoeff() > 0;
  }
  std::vector<std::string> still;
  for (const auto& name : names_)
    if (moves.count(name) && !moves[name]) still.push_back(name);
  return still;
}

std::map<std::string, int> FaceModel::MarkerVertices(const std::string& mesh_name) const {
  std::map<std::string, int> out;
  for (const auto& mesh : model_->meshes) {
    if (mesh.name != mesh_name || !mesh.extras.Has("facemo_marker_vertices")) continue;
    const tinygltf::Value& v = mesh.extras.Get("facemo_marker_vertices");
    for (const auto& key : v.Keys()) {
      const tinygltf::Value& i = v.Get(key);
      if (i.IsInt()) out[key] = i.Get<int>();
    }
  }
  return out;
}

FaceMeshGeometry FaceModel::Geometry(const std::string& mesh_name) const {
  const std::string file = path_.string();
  int index = -1;
  for (size_t i = 0; i < model_->meshes.size(); ++i)
    if (model_->meshes[i].name == mesh_name && TargetCount(model_->meshes[i]) > 0)
      index = static_cast<int>(i);
  if (index < 0) ThrowFieldError(file, "meshes", "a morphable mesh named " + mesh_name, "none");
  const tinygltf::Mesh& mesh = model_->meshes[static_cast<size_t>(index)];
  FaceMeshGeometry g;
  g.name = mesh_name;
  g.target_names = TargetNamesOf(mesh);
  const size_t n = TargetCount(mesh);
  std::vector<Eigen::MatrixXd> rest_parts;
  std::vector<std::vector<Eigen::MatrixXd>> delta_parts(n);
  Eigen::Index offset = 0;
  for (const auto& p : mesh.primitives) {
    const auto pos = p.attributes.find("POSITION");
    if (pos == p.attributes.end()) continue;
    const Eigen::MatrixXd rest = ReadAccessor(*model_, file, pos->second);
    if (rest.cols() != 3) ThrowFieldError(file, "POSITION", "VEC3", std::to_string(rest.cols()));
    for (size_t t = 0; t < n; ++t)
      delta_parts[t].push_back(TargetDelta(*model_, file, p, t, rest.rows(), ""));
    if (p.mode == TINYGLTF_MODE_TRIANGLES || p.mode == -1) {
      for (const auto& t :
           PrimitiveTriangles(*model_, file, p, rest.rows(), "indices of mesh " + mesh_name))
        g.triangles.push_back(t + Eigen::Vector3i::Constant(static_cast<int>(offset)));
    }
    rest_parts.push_back(rest);
    offset += rest.rows();
    const int primitive = static_cast<int>(g.primitive_materials.size());
    g.vertex_primitive.insert(g.vertex_primitive.end(), static_cast<size_t>(rest.rows()),
                              primitive);
    g.primitive_materials.push_back(p.material >= 0 && static_cast<size_t>(p.material) <
                                                           model_->materials.size()
                                        ? model_->materials[static_cast<size_t>(p.material)].name
                                        : "");
  }
  g.rest.resize(offset, 3);
  Eigen::Index row = 0;
  for (const auto& r : rest_parts) {
    g.rest.middleRows(row, r.rows()) = r.cast<float>();
    row += r.rows();
  }
  for (size_t t = 0; t < n; ++t) {
    Eigen::MatrixX3f d(offset, 3);
    row = 0;
    for (const auto& part : delta_parts[t]) {
      d.middleRows(row, part.rows()) = part.cast<float>();
      row += part.rows();
    }
    g.deltas.push_back(d);
  }
  // The expressions that bind this mesh's targets, as further deltas.
  g.own_targets = g.target_names.size();
  AppendExpressionDeltas(expressions_, index, g.target_names, g.deltas);
  for (size_t i = 0; i < model_->nodes.size(); ++i) {
    if (model_->nodes[i].mesh != index) continue;
    g.world_from_mesh = MeshPlacement(*model_, file, static_cast<int>(i));
    break;
  }
  return g;
}

FaceScene FaceModel::Scene() const {
  const std::string file = path_.string();
  const tinygltf::Model& m = *model_;
  FaceScene scene;
  for (const auto& mat : m.materials) {
    FaceMaterial f;
    f.name = mat.name;
    const auto& factor = mat.pbrMetallicRoughness.baseColorFactor;
    if (factor.size() == 4)
      f.base_colour = Eigen::Vector4d(factor[0], factor[1], factor[2], factor[3]).cast<float>();
    if (mat.alphaMode == "MASK") f.alpha = FaceMaterial::Alpha::kMask;
    if (mat.alphaMode == "BLEND") f.alpha = FaceMaterial::Alpha::kBlend;
    f.alpha_cutoff = static_cast<float>(mat.alphaCutoff);
    const int tex = mat.pbrMetallicRoughness.baseColorTexture.index;
    if (tex >= 0 && static_cast<size_t>(tex) < m.textures.size()) {
      const int source = TextureSource(m.textures[static_cast<size_t>(tex)]);
      if (source >= 0 && static_cast<size_t>(source) < m.images.size()) {
        const tinygltf::Image& image = m.images[static_cast<size_t>(source)];
        if (image.bufferView >= 0) {
          const size_t length =
              static_cast<size_t>(image.bufferView) < m.bufferViews.size()
                  ? m.bufferViews[static_cast<size_t>(image.bufferView)].byteLength
                  : 0;
          size_t stride = 0;
          const unsigned char* bytes = ViewBytes(m, file, image.bufferView, 0, length, 1, &stride,
                                                 "images[" + std::to_string(source) + "]");
          f.image.assign(bytes, bytes + length);
        } else {
          f.image = image.image;
        }
        f.image_mime = image.mimeType.empty() ? ImageMimeType(image.uri, f.image) : image.mimeType;
      }
    }
    scene.materials.push_back(std::move(f));
  }
  for (size_t node = 0; node < m.nodes.size(); ++node) {
    const int mesh_index = m.nodes[node].mesh;
    if (mesh_index < 0 || static_cast<size_t>(mesh_index) >= m.meshes.size()) continue;
    const tinygltf::Mesh& mesh = m.meshes[static_cast<size_t>(mesh_index)];
    const Eigen::Matrix4d placement = MeshPlacement(m, file, static_cast<int>(node));
    const std::vector<std::string> names = TargetNamesOf(mesh);
    for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const tinygltf::Primitive& p = mesh.primitives[pi];
      const auto pos = p.attributes.find("POSITION");
      if (pos == p.attributes.end() || !(p.mode == TINYGLTF_MODE_TRIANGLES || p.mode == -1))
        continue;
      const std::string what =
          "meshes[" + std::to_string(mesh_index) + "].primitives[" + std::to_string(pi) + "]";
      FacePrimitive f;
      f.mesh = mesh.name;
      f.world_from_mesh = placement;
      f.material =
          p.material >= 0 && static_cast<size_t>(p.material) < m.materials.size() ? p.material : -1;
      const Eigen::MatrixXd rest = ReadAccessor(m, file, pos->second);
      if (rest.cols() != 3) ThrowFieldError(file, what + " POSITION", "VEC3", "other");
      f.positions = rest.cast<float>();
      const int set = f.material >= 0 ? m.materials[static_cast<size_t>(f.material)]
                                            .pbrMetallicRoughness.baseColorTexture.texCoord
                                      : 0;
      const auto uv = p.attributes.find("TEXCOORD_" + std::to_string(set));
      if (uv != p.attributes.end()) {
        const Eigen::MatrixXd t = ReadAccessor(m, file, uv->second);
        if (t.rows() != rest.rows() || t.cols() != 2)
          ThrowFieldError(file, what + " TEXCOORD_" + std::to_string(set),
                          std::to_string(rest.rows()) + " VEC2", std::to_string(t.rows()));
        f.uv = t.cast<float>();
      }
      f.triangles = PrimitiveTriangles(m, file, p, rest.rows(), what + " indices");
      for (size_t t = 0; t < p.targets.size(); ++t) {
        f.target_names.push_back(t < names.size() ? names[t] : "target" + std::to_string(t));
        f.deltas.push_back(TargetDelta(m, file, p, t, rest.rows(), what + " ").cast<float>());
      }
      AppendExpressionDeltas(expressions_, mesh_index, f.target_names, f.deltas);
      scene.primitives.push_back(std::move(f));
    }
  }
  return scene;
}

// Appends `bytes` to buffer 0 (4-byte aligned) as a new buffer view; returns the view's index.
int AppendBufferView(tinygltf::Model& m, const void* bytes, size_t n, int target) {
  if (m.buffers.empty()) m.buffers.emplace_back();
  auto& data = m.buffers[0].data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView bv;
  bv.buffer = 0;
  bv.byteOffset = data.size();
  bv.byteLength = n;
  bv.target = target;
  const auto* p = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), p, p + n);
  m.bufferViews.push_back(bv);
  return static_cast<int>(m.bufferViews.size() - 1);
}

int AppendFloatAccessor(tinygltf::Model& m, const Eigen::MatrixXf& values, int target) {
  if (values.cols() != 1 && values.cols() != 3) throw Error("AppendFloatAccessor: 1 or 3 columns");
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = values;
  tinygltf::Accessor a;
  a.bufferView =
      AppendBufferView(m, rm.data(), static_cast<size_t>(values.size()) * sizeof(float), target);
  a.byteOffset = 0;
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = static_cast<size_t>(values.rows());
  a.type = values.cols() == 3 ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_SCALAR;
  for (Eigen::Index c = 0; c < values.cols(); ++c) {
    a.minValues.push_back(values.rows() ? values.col(c).minCoeff() : 0.0);
    a.maxValues.push_back(values.rows() ? values.col(c).maxCoeff() : 0.0);
  }
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

int AppendIndexAccessor(tinygltf::Model& m, const std::vector<Eigen::Vector3i>& triangles) {
  std::vector<uint32_t> indices;
  indices.reserve(triangles.size() * 3);
  uint32_t lo = UINT32_MAX, hi = 0;
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      const auto v = static_cast<uint32_t>(t[k]);
      lo = std::min(lo, v), hi = std::max(hi, v);
      indices.push_back(v);
    }
  }
  const int view = AppendBufferView(m, indices.data(), indices.size() * sizeof(uint32_t),
                                    TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  a.count = triangles.size() * 3;
  a.type = TINYGLTF_TYPE_SCALAR;
  a.minValues = {static_cast<double>(lo)};
  a.maxValues = {static_cast<double>(hi)};
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

int FaceModel::AddWeightsAnimation(const std::string& name, const std::vector<std::string>& names,
                                   const std::vector<float>& times_s,
                                   const Eigen::MatrixXf& weights) {
  if (weights.rows() != static_cast<Eigen::Index>(names.size()) ||
      weights.cols() != static_cast<Eigen::Index>(times_s.size()) || times_s.empty())
    throw Error("AddWeightsAnimation: weights must be names x times, with at least one time");
  for (size_t k = 1; k < times_s.size(); ++k)
    if (!(times_s[k] > times_s[k - 1])) throw Error("AddWeightsAnimation: times must increase");
  tinygltf::Model& m = *model_;
  // The buffer that becomes the GLB's BIN chunk holds the animation too.
  if (m.buffers.empty()) m.buffers.emplace_back();
  m.buffers[0].uri.clear();
  Eigen::MatrixXf t(static_cast<Eigen::Index>(times_s.size()), 1);
  for (size_t k = 0; k < times_s.size(); ++k) t(static_cast<Eigen::Index>(k), 0) = times_s[k];
  const int input = AppendFloatAccessor(m, t, 0);
  tinygltf::Animation anim;
  anim.name = name;
  std::set<std::string> animated;
  std::map<int, int> output_of_mesh;  // one output accessor per mesh, shared by its nodes
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const int mi = m.nodes[ni].mesh;
    if (mi < 0 || static_cast<size_t>(mi) >= m.meshes.size()) continue;
    const tinygltf::Mesh& mesh = m.meshes[static_cast<size_t>(mi)];
    const size_t n = TargetCount(mesh);
    if (n == 0) continue;
    auto it = output_of_mesh.find(mi);
    if (it == output_of_mesh.end()) {
      const auto mesh_names = TargetNamesOf(mesh);
      // Output: for each time, one weight per target of this mesh.
      Eigen::MatrixXf out = Eigen::MatrixXf::Zero(static_cast<Eigen::Index>(times_s.size() * n), 1);
      for (size_t tg = 0; tg < n; ++tg) {
        const auto f = std::find(names.begin(), names.end(), mesh_names[tg]);
        if (f == names.end()) continue;
        animated.insert(mesh_names[tg]);
        const auto row = f - names.begin();
        for (size_t k = 0; k < times_s.size(); ++k)
          out(static_cast<Eigen::Index>(k * n + tg), 0) =
              weights(row, static_cast<Eigen::Index>(k));
      }
      // Rows named after expressions drive their binds (a target of the same name wins).
      bool driven = false;
      for (const auto& e : expressions_) {
        const auto f = std::find(names.begin(), names.end(), e.name);
        if (f == names.end() ||
            std::find(mesh_names.begin(), mesh_names.end(), e.name) != mesh_names.end())
          continue;
        const auto row = f - names.begin();
        for (const auto& b : e.binds) {
          if (b.mesh != mi) continue;
          animated.insert(e.name);
          driven = true;
          for (size_t k = 0; k < times_s.size(); ++k)
            out(static_cast<Eigen::Index>(k * n + static_cast<size_t>(b.target)), 0) +=
                static_cast<float>(b.weight) * weights(row, static_cast<Eigen::Index>(k));
        }
      }
      if (driven) out = out.cwiseMax(0.0f).cwiseMin(1.0f);
      it = output_of_mesh.emplace(mi, AppendFloatAccessor(m, out, 0)).first;
    }
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = it->second;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel c;
    c.sampler = static_cast<int>(anim.samplers.size() - 1);
    c.target_node = static_cast<int>(ni);
    c.target_path = "weights";
    anim.channels.push_back(c);
  }
  if (anim.channels.empty()) throw Error(path_.string() + ": no node carries a morphable mesh");
  m.animations.push_back(anim);
  return static_cast<int>(animated.size());
}

namespace {

// A GLB keeps its data in one binary chunk: the buffers of a .gltf (files beside it or data
// URIs) are appended to buffer 0, and every image read from a file or a data URI becomes a
// buffer view of it, its bytes as they were.
void PackIntoOneBuffer(tinygltf::Model& m) {
  if (m.buffers.empty()) m.buffers.emplace_back();
  auto& bin = m.buffers[0].data;
  std::vector<size_t> base(m.buffers.size(), 0);
  for (size_t b = 1; b < m.buffers.size(); ++b) {
    while (bin.size() % 8) bin.push_back(0);
    base[b] = bin.size();
    bin.insert(bin.end(), m.buffers[b].data.begin(), m.buffers[b].data.end());
  }
  for (auto& v : m.bufferViews)
    if (v.buffer > 0 && static_cast<size_t>(v.buffer) < base.size()) {
      v.byteOffset += base[static_cast<size_t>(v.buffer)];
      v.buffer = 0;
    }
  m.buffers.resize(1);
  m.buffers[0].uri.clear();
  for (auto& image : m.images) {
    if (image.bufferView >= 0 || image.image.empty()) continue;
    const std::string mime = ImageMimeType(image.uri, image.image);
    if (mime.empty()) continue;  // written as the file had it
    while (bin.size() % 4) bin.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bin.size();
    view.byteLength = image.image.size();
    bin.insert(bin.end(), image.image.begin(), image.image.end());
    m.bufferViews.push_back(view);
    image.bufferView = static_cast<int>(m.bufferViews.size() - 1);
    image.mimeType = mime;
    image.uri.clear();
    image.image.clear();
  }
}

}  // namespace

void FaceModel::WriteGlb(const std::filesystem::path& path) const {
  // Only a face read from a .gltf (or made in memory) has more than the one buffer or images
  // outside it; it is packed on a copy, so the face stays as it was read.
  bool packed =
      model_->buffers.size() <= 1 && (model_->buffers.empty() || model_->buffers[0].uri.empty());
  for (const auto& image : model_->images)
    if (image.bufferView < 0) packed = false;
  std::unique_ptr<tinygltf::Model> copy;
  if (!packed) {
    copy = std::make_unique<tinygltf::Model>(*model_);
    PackIntoOneBuffer(*copy);
  }
  const tinygltf::Model* model = packed ? model_.get() : copy.get();
  WriteAtomically(path, [&](const std::filesystem::path& temp) {
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToFile(model, temp.string(), /*embedImages=*/true,
                                     /*embedBuffers=*/true, /*prettyPrint=*/false,
                                     /*writeBinary=*/true))
      throw Error(path.string() + ": tinygltf could not write the GLB");
  });
}

}  // namespace facemo
