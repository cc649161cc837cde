// The face side that facemo-synth and facemo-retarget share: marker motion onto a head (the RBF
// model, the speaker's ROM calibration, or the head's own targets at its marked vertices; one
// solve, synth/face_fit.h), then weights.csv, the animated face.glb, viewer.html and the preview
// video, with the quality warnings of what the head does (synth/quality.h).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/face_model.h"
#include "core/labels.h"
#include "core/plot.h"
#include "core/progress.h"
#include "core/wav.h"
#include "learn/rom.h"
#include "synth/lip_seal.h"
#include "synth/preview.h"
#include "synth/quality.h"

namespace facemo::synth {

// How markers map onto the face: an RBF model, a ROM calibration, or the head's targets at
// marked vertices (a marker-vertex file, else the face's own facemo_marker_vertices).
struct FaceMapping {
  std::string face;  // the head's path, for messages
  std::string rbf, calibration, marker_vertices;
  const learn::Calibration* calibration_read = nullptr;  // `calibration` already read, if it was
  // The head's lips held together at every P, B and M inside the solve (synth/lip_seal.h);
  // false: the solve without it (what it is measured against).
  bool seal_lips = true;
};

struct FaceWeights {
  std::vector<std::string> names;
  Eigen::MatrixXd weights;  // names x frames
  std::string note;         // for the report
  std::string lips;         // "Lips on the head: k of n bilabials sealed ..." ("" without P B M)
  SealCount sealed;         // at the bilabials' middles
};

// The face's weights for `motion` ((3 x markers) x frames at `rate`, mm, in the speaker's head
// frame); `rest` is the markers' rest shape (3 x markers) the head's rest pose corresponds to
// (unused with a calibration or an RBF model); at the P, B and M of `phones` the head's lips are
// held together (FaceMapping::seal_lips) and counted. The fit's quality warnings join `warnings`:
// unsealed-lips (a bilabial the head's lips do not seal), no-lips (the head's lips cannot be
// found), no-lip-closer (no shape of the head brings lips that rest apart together).
FaceWeights MapToFace(const FaceMapping& mapping, const FaceModel& face,
                      const std::vector<std::string>& markers, const Eigen::VectorXd& rest,
                      const Eigen::MatrixXd& motion, double rate,
                      const std::vector<TimedLabel>& phones, std::vector<QualityWarning>& warnings);

// Curves (rows x frames at rate) resampled to `out_rate` by linear interpolation.
Eigen::MatrixXf Resampled(const Eigen::MatrixXd& w, double rate, double out_rate,
                          std::vector<float>* times);
// The lips' opening (UL to LL, mm per frame; empty without those markers).
Eigen::VectorXd LipAperture(const std::vector<std::string>& markers, const Eigen::MatrixXd& motion);
// A plot panel of the `count` most used weights (largest sum over the frames) against time.
PlotPanel MostUsedWeightsPanel(const std::string& title, const std::vector<std::string>& names,
                               const Eigen::MatrixXd& weights, double rate, size_t count = 5);
// weights.csv (docs/formats/weights-csv.md).
void WriteWeightsCsv(const std::filesystem::path& path, const std::vector<std::string>& names,
                     const Eigen::MatrixXd& weights, double rate);

struct FaceOutputOptions {
  double rate = 120, gltf_rate = 30;
  bool viewer = true, preview = true;
  std::string renderer = "gl";
  std::string animation = "speech";  // the glTF animation's name
  std::string caption, title;        // the preview's caption, the viewer's title
  std::string expression;            // checked for its signature shapes; "" or neutral: none
};

struct FaceOutputs {
  int animated = 0;
  bool wrote_viewer = false;
  PreviewSummary preview;
  Eigen::VectorXd aperture;  // LipAperture of the motion
  double jaw_aperture_r = std::numeric_limits<double>::quiet_NaN();
};

// weights.csv, face.glb, viewer.html (+ speech.wav), preview.mp4 into `partial`; the weight
// warnings join `warnings` (all of them are printed); fw.note gains what was written.
FaceOutputs WriteFaceOutputs(const std::filesystem::path& partial, FaceModel& face,
                             const std::vector<std::string>& markers, const Eigen::MatrixXd& motion,
                             FaceWeights& fw, const std::vector<TimedLabel>& phones,
                             const Audio& audio, const FaceOutputOptions& options,
                             std::vector<QualityWarning>& warnings, Progress& progress);

}  // namespace facemo::synth
