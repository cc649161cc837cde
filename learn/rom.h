// Range-of-motion calibration (docs/learn.md, "ROM calibration"; docs/formats/calibration.md):
// the performer records a FACS-style ROM take, holding named poses (jaw open, smile, pucker, brow
// raise, blink, ...) with the pose names as labels (poses.lab); each pose of the pose table names
// the head shapes it makes (ARKit names, with weights). facemo learns the speaker's own marker
// displacement for a unit weight of each shape:
//
//   D_p = hold(p) - neutral     the median of pose p's hold, minus the median of the neutral holds
//   C   = argmin_C sum_p |D_p - sum_u P_pu C_u|^2     P: the table's weights of the recorded poses
//
// over units u (a shape, or a left/right pair acted together), then a pair's column is split by
// side: the markers on the speaker's left (x > 3 mm in the head frame) go to its Left shape, those
// on the right to its Right shape, the midline half to each. The retargeting solve then explains
// the speaker's markers with these columns (synth/face_fit.h, PrepareCalibratedFit): the weights
// it finds mean what the shapes' names mean, on any head that has them, whatever its proportions
// (the paper's mapping from marker motion to blendshape weights learned from pairs, with the pairs
// made by the ROM instead of an artist).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/labels.h"
#include "core/markers.h"
#include "core/progress.h"

namespace facemo::learn {

// One pose of the ROM: its label in poses.lab and the shapes it makes (name -> weight in (0, 1]).
struct RomPose {
  std::string name;
  std::map<std::string, double> shapes;  // empty for "neutral"
  std::string description;               // what the performer does
};

// facemo's ROM sheet (docs/learn.md has the table): neutral, jaw open / left / right / forward,
// mouth close, lower lip down, upper lip up, pucker, funnel, stretch, press, roll, smile, frown,
// dimple, sneer, cheek puff, brow inner up / outer up / down, cheek raise, squint, wide, blink.
const std::vector<RomPose>& DefaultRomPoses();
// A pose table of one's own: {"format": "facemo-rom-poses", "version": 1, "poses": [{"name",
// "shapes": {NAME: WEIGHT}, "description"}]}; throws facemo::Error naming the file and field.
std::vector<RomPose> ReadRomPoses(const std::filesystem::path& path);
// The same from JSON already parsed; `source` names the file in messages.
std::vector<RomPose> RomPosesFromJson(const nlohmann::json& j, const std::string& source);
// The table as that file (the default sheet written out is a start for one's own).
nlohmann::ordered_json RomPosesToJson(const std::vector<RomPose>& poses);

struct Calibration {
  std::string subject;               // whose ROM
  std::vector<std::string> markers;  // the markers the columns are over
  Eigen::VectorXd rest_mm;           // 3 x markers: the neutral holds' median
  std::vector<std::string> shapes;   // the shapes calibrated
  Eigen::MatrixXd columns_mm;        // (3 x markers) x shapes: displacement for a unit weight
  struct PoseFit {
    std::string name;
    int holds = 0;              // labelled intervals of the pose
    int frames = 0;             // frames in their holds
    double magnitude_mm = 0;    // RMS over markers of the pose's displacement
    double residual_mm = 0;     // ... of what the columns leave of it
    double hold_spread_mm = 0;  // RMS of the hold's frames about its median (a held pose: small)
  };
  std::vector<PoseFit> poses;
  std::vector<std::string> unrecorded;  // poses of the table the take has no label for

  void Write(const std::filesystem::path& path) const;  // JSON, atomic
  // One line for the log: shapes, poses and the worst pose's unexplained RMS.
  std::string Summary() const;
  static Calibration Read(const std::filesystem::path& path);
  // The same from JSON already parsed; `source` names the file in messages.
  static Calibration FromJson(const nlohmann::json& j, const std::string& source);
  nlohmann::ordered_json ToJson() const;
};

// markers: the ROM take in the head frame (normalized); labels: its poses.lab. Poses labelled
// but not in the table, a shape left undetermined by the recorded poses, a marker with no sample
// in a hold: facemo::Error naming `source`, the pose and what is missing.
Calibration LearnCalibration(const MarkerTrajectories& markers,
                             const std::vector<TimedLabel>& labels,
                             const std::vector<RomPose>& table, const std::string& source);

struct LearnRomOptions {
  std::filesystem::path take;   // a normalized ROM take folder with a "poses" file (poses.lab)
  std::filesystem::path poses;  // the pose labels instead of the take's own; empty: the take's
  std::filesystem::path table;  // a pose table (ReadRomPoses); empty: DefaultRomPoses()
  std::filesystem::path out;    // the model folder to create
  void Check() const;           // throws facemo::UsageError naming the option
};
// OUT/calibration.json, OUT/rom-card.md.
Calibration RunLearnRom(const LearnRomOptions& options, Progress& progress);

}  // namespace facemo::learn
