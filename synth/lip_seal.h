// The head's lips (docs/synth.md, "Lips that seal"): where its upper and lower lip meet, found
// from the head alone, so that the face solve can hold them together at P, B and M and the
// synthesis say whether it did (JALI, Edwards et al. 2016: a "b" with the lips apart is the error
// a viewer sees first).
//
// Found from the shape that opens the mouth (jawOpen; else mouthOpen, viseme_aa, VRM's aa, the
// first that finds any): the lips are where that shape tears the surface apart. Pairs of vertices
// close at rest (within 2 mm, else 4, else 8: a head whose lips rest apart) that the opener
// separates by at least a third of its largest displacement and by at least three times their
// rest distance; each vertex in one pair (the nearest at rest first); the lower vertex of a pair
// is the one the opener moves more. Of those, the ones within 6 mm of the front-most (the lips
// before the teeth and the mouth's inside) in the middle half of the mouth's width: the lips'
// middle, where a closure shows. Head units are glTF's metres (with the node's scale).
//
// A pair is sealed when its gap is within 1 mm, or no wider than its rest gap (to 0.2 mm) where
// the head's rest pose has the lips closed (rest gaps up to 1.5 mm: the lips touch, as modelled).
// The solve holds every pair at its target gap (the rest gap of a closed rest pose, else touching)
// through FitContacts (synth/face_fit.h).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/face_model.h"
#include "core/labels.h"
#include "synth/face_fit.h"

namespace facemo::synth {

struct LipSeal {
  std::string mesh;    // the mesh the lips were found on
  std::string opener;  // the target that found them
  double mm_per_unit = 1000;
  std::vector<std::pair<int, int>> pairs;  // (upper, lower) vertices, from right to left
  Eigen::VectorXd rest_gap_mm;             // per pair
  Eigen::VectorXd tolerance_mm;            // per pair: sealed up to this gap
  bool rest_closed = false;                // every pair's rest gap within 1.5 mm
  // Per pair, upper minus lower at rest (3 x pairs, mm) and its change per unit weight of each of
  // the mesh's targets ((3 x pairs) x targets, mm).
  Eigen::VectorXd rest_mm;
  Eigen::MatrixXd deltas_mm;
  std::vector<std::string> target_names;

  // Each pair's gap (pairs x frames, mm) under the weights (names x frames; names the mesh lacks
  // move nothing).
  Eigen::MatrixXd Gaps(const std::vector<std::string>& names, const Eigen::MatrixXd& weights) const;
  // Whether a frame's gaps (one column of Gaps) are all within their tolerance.
  bool Sealed(const Eigen::Ref<const Eigen::VectorXd>& gaps) const;
  // Whether some weights in [0, 1] of `names` seal the lips (always, when they rest closed).
  bool Closable(const std::vector<std::string>& names) const;
  // The contact term for a fit with `targets` at `frames` (synth/face_fit.h).
  FitContacts Contacts(const std::vector<std::string>& targets,
                       std::vector<Eigen::Index> frames) const;
  // One line: how many pairs, the opener, the rest gap.
  std::string Describe() const;
};

// The shapes that open the mouth, in order of preference (ARKit, Ready Player Me's visemes, VRM
// 1.0 and 0.x presets, VRoid's own).
const std::vector<std::string>& MouthOpeners();
// The first of them that moves a vertex of the mesh (its index in target_names), -1 if none.
int MovingOpener(const FaceMeshGeometry& mesh);

// The lips of a mesh; nullopt with the reason in `why` when the mesh has no opener or it tears
// nothing apart.
std::optional<LipSeal> FindLipSeal(const FaceMeshGeometry& mesh, std::string* why = nullptr);
// The same on a head: the given mesh, else the morph mesh with the most vertices.
std::optional<LipSeal> FindLipSeal(const FaceModel& face, const std::string& mesh = "",
                                   std::string* why = nullptr);

// The P, B and M of `phones` (ARPAbet, Festival or TIMIT spellings) as (start, end) seconds.
std::vector<std::pair<double, double>> BilabialSpans(const std::vector<TimedLabel>& phones);

// The frames (at rate_hz, inside [0, frames)) the lips are held at: the middle third of each span
// (at least its middle frame).
std::vector<Eigen::Index> SealFrames(const std::vector<std::pair<double, double>>& spans,
                                     double rate_hz, Eigen::Index frames);

struct SealCount {
  int sealed = 0, bilabials = 0;
  double widest_mm = 0;  // the widest gap at an unsealed bilabial's middle (0 when all sealed)
  double widest_at_s = 0;
};
// How many bilabial middles the weights seal.
SealCount CountSealed(const LipSeal& seal, const std::vector<std::pair<double, double>>& spans,
                      const std::vector<std::string>& names, const Eigen::MatrixXd& weights,
                      double rate_hz);

// facemo-face lips: a head's lips and, given a synthesis's weights and phones, its bilabials.
struct InspectLipsOptions {
  std::string face;     // the head (.glb/.gltf)
  std::string mesh;     // "" = the morph mesh with the most vertices
  std::string weights;  // optional weights.csv (docs/formats/weights-csv.md)
  std::string phones;   // its phones (TextGrid or label file); needed with weights
  void Check() const;   // throws facemo::UsageError naming the option
};

struct BilabialSeal {
  std::string phone;
  double time_s = 0;     // the phone's middle
  double widest_mm = 0;  // the widest of the lip pairs' gaps there
  bool sealed = false;
};

struct InspectLipsSummary {
  LipSeal seal;
  std::vector<BilabialSeal> bilabials;  // with weights
  // What facemo-face lips prints: the pairs (upper, lower, rest gap), then each bilabial (phone,
  // time, widest gap, sealed or APART), tab-separated; and its log line.
  std::string Table() const;
  std::string Describe() const;
};

// Throws facemo::Error naming the file when the head's lips cannot be found.
InspectLipsSummary RunInspectLips(const InspectLipsOptions& options);

}  // namespace facemo::synth
