// A marker-vertex file for a new head (docs/formats/marker-vertices.md, "Making one"): the
// speaker's marker layout, taken from the learned key visemes (the rest shape synthesis fits the
// face to), is put on the head's mesh through a few landmarks the user names on it (marker label
// -> vertex or position: nose tip, eye corners, mouth corners, chin), then every marker takes a
// vertex of the mesh.
//   1. A similarity (Umeyama 1991) from the landmarks' rest positions onto the head.
//   2. A thin-plate spline (3-D kernel r, with an affine part) through the similarity's residuals
//   at
//      the landmarks, so that the landmarks land where the user put them and the markers between
//      them follow the head's proportions rather than the speaker's.
//   3. Each marker is moved to the nearest point of the mesh's surface; its distance there is the
//      distance reported. It then takes the nearest vertex not already taken, with two rules of
//      the face: when the head has a jawOpen target, a marker whose surface point lies on skin
//      that jawOpen moves takes only vertices it moves, and the others only vertices it leaves
//      (the closed lips' vertices nearly coincide); and a marker on the right takes the mirror
//      image of its left partner's vertex (partners: the marker nearest the rest position
//      mirrored across x = 0 of the head frame), so that mirrored pairs sit on mirrored
//      vertices as the symmetry prior of the fit assumes.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "core/face_model.h"
#include "synth/face_fit.h"

namespace facemo::synth {

// A landmark: a vertex index of the mesh, or a position in the mesh's own coordinates (as a
// modelling tool shows them), which must lie on the surface.
using Landmark = std::variant<int, Eigen::Vector3d>;

// "LABEL=VERTEX" or "LABEL=X,Y,Z"; throws facemo::UsageError naming `text` otherwise.
std::pair<std::string, Landmark> ParseLandmark(const std::string& text);

struct PlaceMarkersOptions {
  std::filesystem::path face;                 // the head (.glb / .gltf)
  std::filesystem::path visemes;              // key-visemes.json: the markers and their rest shape
  std::string mesh;                           // "" = the morph mesh with the most vertices
  std::map<std::string, Landmark> landmarks;  // at least 4, not all in one plane with the origin
  std::vector<std::string> targets;   // the file's "targets"; empty: the 52 ARKit shapes when
                                      // the mesh has them all, else none (fit every target)
  double max_landmark_offset_mm = 5;  // a position landmark farther from the surface is refused
  std::filesystem::path out;          // the marker-vertex file to write (must not exist)
  bool strict = false;                // a landmark off the skin is refused, nothing written
  void Check() const;                 // throws facemo::UsageError
};

struct PlacedMarker {
  std::string label;
  int vertex = -1;
  double surface_mm = 0;  // the warped marker's distance to the surface
  double vertex_mm = 0;   // ... and to the vertex it took
  bool landmark = false;
  bool rides_jaw = false;
  std::string mirror_of;  // the left partner whose vertex this one mirrors, if any
  int primitive = -1;     // the mesh's primitive its vertex is on, and that primitive's material
  std::string material;
};

struct PlaceMarkersSummary {
  std::string mesh;
  MarkerVertices map;
  std::vector<PlacedMarker> markers;
  double similarity_rms_mm = 0;  // landmarks after the similarity, before the spline
  double scale = 0;              // head units per marker mm
  std::vector<std::string> unused_landmarks;
  // The skin the markers were placed on: the primitives most landmarks lie on; and the landmarks
  // that lie elsewhere (an eye, the teeth, the mouth's inside: a warning, refused with --strict),
  // each as "LABEL on primitive P (material M)".
  std::vector<int> skin_primitives;
  std::vector<std::string> off_skin;
  std::vector<std::string> still_targets;  // the head's targets that move no vertex (left out)
  // What facemo-face place logs: the table of every marker (vertex, distances, landmark, mirror,
  // jaw side, primitive and material) with the fit's line; and its warnings (landmarks off the
  // skin, targets left out).
  std::string Table() const;
  std::vector<std::string> Warnings() const;
};

// Places the markers and writes options.out (atomically). Throws facemo::Error naming the file
// and what was expected: a head without morph targets, a mesh not in it, a landmark label not a
// marker of the visemes, a vertex past the mesh, a position off the surface, landmarks that fix
// no similarity.
PlaceMarkersSummary RunPlaceMarkers(const PlaceMarkersOptions& options);

// The same without files (the test's and the bench's entry): `rest_mm` 3 x markers.
PlaceMarkersSummary PlaceMarkers(const FaceMeshGeometry& mesh,
                                 const std::vector<std::string>& markers,
                                 const Eigen::VectorXd& rest_mm,
                                 const std::map<std::string, Landmark>& landmarks,
                                 double max_landmark_offset_mm, const std::string& source);

}  // namespace facemo::synth
