// A target face: a glTF 2.0 model (.glb or .gltf, read and written through tinygltf) whose meshes
// carry morph targets named in mesh.extras.targetNames. Read for the geometry (rest positions,
// target displacements, triangles) and written back with an animation of the morph weights,
// keeping everything the file had: images stay in their encoded form, extras and extensions are
// carried through (docs/formats/face-glb.md).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace tinygltf {
class Model;
}

namespace facemo {

// The geometry of one mesh with morph targets, all primitives concatenated, in the mesh's own
// coordinates (for a skinned mesh: the bind pose). The head's expressions that bind targets of the
// mesh follow its own targets as further deltas (each the weighted sum of its binds' deltas),
// unless a target has the same name.
struct FaceMeshGeometry {
  std::string name;
  std::vector<std::string> target_names;  // one per delta: the mesh's targets, then expressions
  size_t own_targets = 0;                 // how many of them are the mesh's own morph targets
  Eigen::MatrixX3f rest;                  // vertices x 3
  std::vector<Eigen::MatrixX3f> deltas;   // one per target, vertices x 3
  std::vector<Eigen::Vector3i> triangles;
  Eigen::Matrix4d world_from_mesh = Eigen::Matrix4d::Identity();  // node transform (unskinned)
  // Which primitive of the mesh each vertex came from, and each primitive's material name
  // ("" without one): a head's skin, eyes, lashes and mouth are often primitives of one mesh.
  std::vector<int> vertex_primitive;
  std::vector<std::string> primitive_materials;
};

// Everything a renderer needs to draw the head as its file shows it (FaceModel::Scene): every
// triangle primitive of every mesh node, placed at rest, with its material.
struct FacePrimitive {
  std::string mesh;                        // the mesh's name
  Eigen::MatrixX3f positions;              // rest, mesh coordinates (a skinned mesh: bind pose)
  Eigen::MatrixX2f uv;                     // the base colour texture's TEXCOORD_n; empty if none
  std::vector<Eigen::Vector3i> triangles;  // into positions
  // As FaceMeshGeometry: the mesh's own targets, then the expressions binding them.
  std::vector<std::string> target_names;
  std::vector<Eigen::MatrixX3f> deltas;
  Eigen::Matrix4d world_from_mesh = Eigen::Matrix4d::Identity();
  int material = -1;  // FaceScene::materials, -1: glTF's default material
};

struct FaceMaterial {
  std::string name;
  Eigen::Vector4f base_colour = Eigen::Vector4f::Ones();  // baseColorFactor, linear RGBA
  std::string image_mime;                                 // the base colour texture, encoded
  std::vector<uint8_t> image;                             // (PNG, JPEG, ...); empty if none
  enum class Alpha { kOpaque, kMask, kBlend } alpha = Alpha::kOpaque;
  float alpha_cutoff = 0.5f;
};

struct FaceScene {
  std::vector<FacePrimitive> primitives;
  std::vector<FaceMaterial> materials;
};

// A named expression of the head (VRM 1.0 `VRMC_vrm.expressions`, VRM 0.x
// `VRM.blendShapeMaster.blendShapeGroups`): morph targets of meshes with weights. Named in VRM
// 1.0's vocabulary (VRM 0.x presets renamed: a -> aa, i -> ih, u -> ou, e -> ee, o -> oh,
// joy -> happy, sorrow -> sad, fun -> relaxed, blink_l -> blinkLeft, ...; custom ones keep
// their names).
struct FaceExpression {
  struct Bind {
    int mesh = -1;      // meshes[]
    int target = -1;    // the mesh's morph target
    double weight = 0;  // 0..1 (VRM 0.x's 0..100 divided by 100)
  };
  std::string name;
  std::vector<Bind> binds;
  bool binary = false;  // isBinary: the runtime rounds the weight to 0 or 1
};

class FaceModel {
 public:
  // Throws facemo::Error naming the file and what is wrong (no morph targets, names that differ
  // between the primitives of a mesh, accessors outside their buffers, ...).
  static FaceModel Load(const std::filesystem::path& path);
  // A binary glTF (.glb) already in memory; `name` stands for the file in messages.
  static FaceModel LoadBinary(std::span<const uint8_t> glb, const std::filesystem::path& name);
  FaceModel(FaceModel&&) noexcept;
  FaceModel& operator=(FaceModel&&) noexcept;
  ~FaceModel();

  const std::filesystem::path& path() const { return path_; }
  // Every target name of every morphable mesh, first appearance order.
  const std::vector<std::string>& target_names() const { return names_; }
  // Names of the meshes with morph targets.
  std::vector<std::string> morph_meshes() const;
  FaceMeshGeometry Geometry(const std::string& mesh) const;  // throws if absent
  // Every mesh node's triangles with their materials, for drawing (throws as Geometry does).
  FaceScene Scene() const;
  // The head's VRM expressions (empty for plain glTF); "VRM 1.0", "VRM 0.x" or "".
  const std::vector<FaceExpression>& expressions() const { return expressions_; }
  const std::string& expressions_source() const { return expressions_source_; }
  // The target names (target_names() order) that move no vertex of any morph mesh: exported
  // empty, they animate nothing.
  std::vector<std::string> StillTargets() const;
  // mesh.extras.facemo_marker_vertices of a mesh (label -> vertex), empty when it has none.
  std::map<std::string, int> MarkerVertices(const std::string& mesh) const;
  int animation_count() const;
  std::vector<std::string> animation_names() const;  // "" for an unnamed one
  int skin_count() const;
  std::vector<std::string> extensions_used() const;
  std::vector<std::string> extensions_required() const;
  // The compression extensions the file used, decoded when it was read (and not written back).
  const std::vector<std::string>& decompressed_extensions() const { return decompressed_; }

  // Adds an animation `name` sampling every morphable node's weights at times_s (increasing)
  // from weights (names.size() x times): a target takes the row of its name, targets not in
  // `names` keep 0; a row named after an expression adds its weight times each bind's to the
  // bound targets (clamped to [0, 1]). Returns the number of target and expression names of the
  // face that were animated.
  int AddWeightsAnimation(const std::string& name, const std::vector<std::string>& names,
                          const std::vector<float>& times_s, const Eigen::MatrixXf& weights);

  // Binary glTF, written to a temporary name and renamed.
  void WriteGlb(const std::filesystem::path& path) const;

  // For building a face from scratch (the default face): takes the model over.
  static FaceModel FromModel(tinygltf::Model model, const std::filesystem::path& name);
  // A face of one morphable mesh made from scratch (the default face, a head imported from OBJ):
  // positions and unit normals in metres, its triangles, one target per name with its
  // displacements, a skin-coloured material, the mesh's extras.targetNames and, when given,
  // extras.facemo_marker_vertices; one node, one scene.
  struct MeshSource {
    std::string name, generator;
    Eigen::MatrixX3f rest, normals;
    std::vector<Eigen::Vector3i> triangles;
    std::vector<std::string> target_names;
    std::vector<Eigen::MatrixX3f> deltas;
    bool double_sided = false;  // a mask open at the mouth and the eyes
    std::map<std::string, int> marker_vertices;
  };
  static FaceModel FromMesh(const MeshSource& mesh, const std::filesystem::path& name);

 private:
  FaceModel();
  // GLB or .gltf bytes; base_dir: where a .gltf's external buffers and images are.
  static FaceModel Parse(std::string_view bytes, bool binary, const std::filesystem::path& name,
                         const std::string& base_dir);
  void Index();  // fills names_ and checks the morph meshes
  std::filesystem::path path_;
  std::unique_ptr<tinygltf::Model> model_;
  std::vector<std::string> names_;
  std::vector<std::string> decompressed_;
  std::vector<FaceExpression> expressions_;
  std::string expressions_source_;
  void ReadExpressions();             // from the VRM extensions, checked against the meshes
  void CheckTexturePayloads() const;  // WebP, AVIF, KTX2 images hold what they declare
};

// Bytes of one component of a glTF componentType (5120..5126), 0 for another value.
int GltfComponentBytes(int component_type);
// One component at p as a number; normalized integers map to [0, 1] or [-1, 1] as glTF says.
double ReadGltfComponent(const unsigned char* p, int component_type, bool normalized);

// Appends float data (count x components, row-major in `values`) to buffer 0 as a new buffer view
// and accessor (type "SCALAR" or "VEC3"; min and max set, as POSITION and animation inputs need);
// returns the accessor's index. target: 0, or the buffer view target (34962 for vertex data).
int AppendFloatAccessor(tinygltf::Model& model, const Eigen::MatrixXf& values, int target);
// Appends unsigned 32-bit triangle indices; returns the accessor's index.
int AppendIndexAccessor(tinygltf::Model& model, const std::vector<Eigen::Vector3i>& triangles);

}  // namespace facemo
