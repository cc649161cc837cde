// facemo-face import: a head delivered as OBJ meshes, one neutral and one per shape at full
// activation (Apple's ARKit reference face; the blendshape export of most modelling tools), made
// into a glTF face (docs/formats/face-glb.md): one mesh with the neutral's triangles, a morph
// target per shape named by its file (jawOpen.obj -> jawOpen) holding the shape minus the
// neutral, smooth normals, a skin-coloured material. Every shape must have the neutral's vertex
// count (the vertices correspond by index, as blendshape exports are).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace facemo::synth {

// An OBJ's vertices and triangles (polygons fanned from their first corner; v/vt/vn corners and
// negative indices read; normals, texture coordinates, groups and materials ignored).
struct ObjMesh {
  std::string name;  // its first "o" name, else the file's stem
  Eigen::MatrixX3f vertices;
  std::vector<Eigen::Vector3i> triangles;
};
// Throws facemo::Error naming the file, the line and what was expected; allocates no more than
// the file's size allows.
ObjMesh ReadObj(const std::filesystem::path& path);

struct ImportObjOptions {
  std::filesystem::path neutral;  // the rest shape
  // The shapes: OBJ files, or folders whose *.obj (but the neutral) are taken, sorted by name.
  std::vector<std::filesystem::path> shapes;
  double scale = 1.0;         // OBJ units per metre of glTF: 1 for metres, 100 for cm, 1000 mm
  std::filesystem::path out;  // the .glb to write (must not exist)
  void Check() const;         // throws facemo::UsageError naming the option
};

struct ImportObjSummary {
  int vertices = 0, triangles = 0;
  std::vector<std::string> targets;
  std::vector<std::string> still;  // shapes identical to the neutral (they move no vertex)
  std::string Describe() const;    // one line for the log
};

// Writes options.out atomically. Throws facemo::Error naming the file: an OBJ that cannot be
// read, a shape whose vertex count differs from the neutral's, two shapes of one name, no shape.
ImportObjSummary RunImportObj(const ImportObjOptions& options);

}  // namespace facemo::synth
