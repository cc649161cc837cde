#include "synth/retarget.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/face_model.h"
#include "core/labels.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/options.h"
#include "core/output_folder.h"
#include "core/plot.h"
#include "core/take.h"
#include "learn/rom.h"
#include "synth/face_fit.h"
#include "synth/face_outputs.h"

namespace facemo::synth {
namespace fs = std::filesystem;

void RetargetOptions::Check() const {
  if (take.empty()) throw UsageError("take: expected a normalized take folder");
  if (out.empty()) throw UsageError("-o: expected an output folder");
  if (face.empty()) throw UsageError("--face: expected a head (.glb or .gltf)");
  if (!calibration.empty() && !marker_vertices.empty())
    throw UsageError(
        "--calibration and --marker-vertices are two mappings onto the head: give one");
  CheckOption(gltf_rate > 0 && gltf_rate <= 1000, "--gltf-rate", gltf_rate, "0 < Hz <= 1000");
  if (renderer != "gl" && renderer != "sketch")
    throw UsageError("--renderer: expected gl or sketch, found '" + renderer + "'");
  CheckOption(rest_frame >= -1, "--rest-frame", rest_frame, "a frame index >= 0");
}

namespace {

// The take's markers as (3 x markers) x frames, a sample without a position NaN (a gap the
// solve carries the weights across).
Eigen::MatrixXd MotionOf(const MarkerTrajectories& m) {
  Eigen::MatrixXd out(3 * m.marker_count(), m.frame_count);
  for (int64_t f = 0; f < m.frame_count; ++f) {
    for (int k = 0; k < m.marker_count(); ++k) {
      if (SampleHasPosition(m.flags[m.sample_index(f, k)]))
        out.block<3, 1>(3 * k, f) = m.position(f, k).cast<double>();
      else
        out.block<3, 1>(3 * k, f).setConstant(std::nan(""));
    }
  }
  return out;
}

// The rest pose without a calibration: one frame, or the per-coordinate median of the first
// 0.25 s (gaps skipped).
Eigen::VectorXd RestOf(const Eigen::MatrixXd& motion, double rate, int64_t frame,
                       const std::string& take) {
  const Eigen::Index frames = motion.cols();
  if (frame >= frames)
    throw Error(take + ": --rest-frame " + std::to_string(frame) + " is past the take's " +
                std::to_string(frames) + " frames");
  const Eigen::Index first = frame >= 0 ? frame : 0;
  const Eigen::Index last =
      frame >= 0
          ? frame
          : std::min<Eigen::Index>(frames, std::max<Eigen::Index>(1, std::llround(0.25 * rate)));
  Eigen::VectorXd rest(motion.rows());
  for (Eigen::Index r = 0; r < motion.rows(); ++r) {
    std::vector<double> v;
    for (Eigen::Index f = first; f < std::max(last, first + 1); ++f)
      if (std::isfinite(motion(r, f))) v.push_back(motion(r, f));
    if (v.empty()) {  // the fit leaves the marker out (PrepareFaceFit), the report counts it
      rest(r) = std::nan("");
      continue;
    }
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    rest(r) = v[v.size() / 2];
  }
  return rest;
}

// A take and a calibration normalized onto different references are in different head frames:
// the take's first 0.25 s (the performer at rest before speaking) against the calibration's
// neutral, RMS over the markers both have; above 5 mm (a few times what speaking at rest moves)
// a warning.
void CheckHeadFrame(const learn::Calibration& cal, const std::vector<std::string>& labels,
                    const Eigen::VectorXd& start, const std::string& source,
                    std::vector<QualityWarning>& warnings) {
  double sq = 0;
  int n = 0;
  for (size_t k = 0; k < cal.markers.size(); ++k) {
    const auto it = std::find(labels.begin(), labels.end(), cal.markers[k]);
    if (it == labels.end()) continue;
    const Eigen::Vector3d a = start.segment<3>(3 * (it - labels.begin()));
    if (!a.allFinite()) continue;
    sq += (a - cal.rest_mm.segment<3>(3 * static_cast<Eigen::Index>(k))).squaredNorm();
    ++n;
  }
  const double rms = n ? std::sqrt(sq / n) : 0.0;
  if (rms > 5.0)
    warnings.push_back(
        {"head-frame", "the take's first 0.25 s lie " + FormatFixed(rms, 1) +
                           " mm RMS from the neutral pose of " + source +
                           " (above 5 mm): normalize the take and the ROM take "
                           "onto the same reference (facemo-normalize --reference)"});
}

// The labels `wanted` names that the take does not have; an error naming them and `source`.
void RequireMarkers(const std::vector<std::string>& wanted, const std::vector<std::string>& have,
                    const std::string& source, const std::string& take) {
  std::string missing;
  int n = 0;
  for (const auto& w : wanted)
    if (std::find(have.begin(), have.end(), w) == have.end()) missing += (n++ ? ", " : "") + w;
  if (n)
    throw Error(take + ": the take has no marker " + missing + " (" + std::to_string(n) +
                " of the " + std::to_string(wanted.size()) + " that " + source +
                " names): a take of another rig or marker set");
}

// plots/retarget.png: the lips' opening and the five most used weights.
void WriteRetargetPlot(const fs::path& path, const Eigen::VectorXd& aperture, double rate,
                       const std::vector<std::string>& names, const Eigen::MatrixXd& weights,
                       const std::string& take) {
  Plot plot;
  if (aperture.size() > 0) {
    PlotSeries s;
    s.title = "UL - LL distance (mm)";
    for (Eigen::Index f = 0; f < aperture.size(); ++f) {
      if (!std::isfinite(aperture(f))) continue;
      s.x.push_back(f / rate);
      s.y.push_back(aperture(f));
    }
    plot.panels.push_back({"the take's lip opening, " + take, "time (s)", "mm", {s}, false, {}});
  }
  plot.panels.push_back(
      MostUsedWeightsPanel("the head's weights (the five most used)", names, weights, rate));
  try {
    WritePlot(path, plot);
  } catch (const std::exception& e) {
    LogWarning(FormatErrorChain(e));
  }
}

}  // namespace

RetargetSummary RunRetarget(const RetargetOptions& o, Progress& progress) {
  o.Check();
  OutputFolder folder(o.out, "plots");
  const fs::path& partial = folder.partial();
  progress.Begin("reading " + o.take.string(), 0);
  const Take take = ReadTakeFolder(o.take, {.verify_checksums = true, .read_audio = true});
  const std::string take_name = o.take.string();
  if (!take.manifest.extra.count("normalize"))
    throw Error(take_name +
                ": take.json has no normalize record: the markers are not in the head frame (run "
                "facemo-normalize on the take first)");
  const MarkerTrajectories& m = take.markers;
  if (m.frame_count < 2) throw Error(take_name + ": the take has fewer than 2 frames");
  const double rate = m.rate_hz;
  // Every input before the work: the head, the mapping, the markers it names.
  FaceModel face = FaceModel::Load(o.face);
  std::optional<learn::Calibration> cal;
  if (!o.calibration.empty()) {
    cal = learn::Calibration::Read(o.calibration);
    RequireMarkers(cal->markers, m.labels, o.calibration, take_name);
  } else if (!o.marker_vertices.empty()) {
    std::vector<std::string> wanted;
    for (const auto& [label, v] : ReadMarkerVertices(o.marker_vertices).vertices)
      wanted.push_back(label);
    RequireMarkers(wanted, m.labels, o.marker_vertices, take_name);
  }
  std::vector<TimedLabel> phones;
  if (const auto it = take.attachments.find("phones"); it != take.attachments.end())
    phones = ReadLabelFile(o.take / it->second);
  const double duration = static_cast<double>(m.frame_count - 1) / rate;
  if (phones.empty() || phones.back().end_s < duration)
    phones.push_back({phones.empty() ? 0.0 : phones.back().end_s, duration, ""});

  progress.Begin("solving the head's weights, " + std::to_string(m.frame_count) + " frames", 0);
  const Eigen::MatrixXd motion = MotionOf(m);
  // The rest pose: the calibration's neutral, or the take's own (RestOf).
  const Eigen::VectorXd rest =
      o.calibration.empty() ? RestOf(motion, rate, o.rest_frame, take_name) : Eigen::VectorXd();
  std::vector<QualityWarning> warnings;
  if (cal)
    CheckHeadFrame(*cal, m.labels, RestOf(motion, rate, -1, take_name), o.calibration, warnings);
  FaceWeights fw =
      MapToFace({o.face, "", o.calibration, o.marker_vertices, cal ? &*cal : nullptr, o.seal_lips},
                face, m.labels, rest, motion, rate, phones, warnings);
  FaceOutputOptions fo;
  fo.rate = rate, fo.gltf_rate = o.gltf_rate, fo.viewer = o.viewer, fo.preview = o.preview;
  fo.renderer = o.renderer;
  fo.animation = take.manifest.take_id.empty() ? "take" : take.manifest.take_id;
  fo.caption = take.manifest.take_id +
               (take.manifest.expression.empty() ? "" : " (" + take.manifest.expression + ")");
  fo.title = "take " + fo.caption +
             (take.manifest.sentence.empty() ? "" : ": \"" + take.manifest.sentence + "\"");
  fo.expression = take.manifest.expression;
  const Audio audio = take.audio ? *take.audio : Audio{};
  const FaceOutputs written =
      WriteFaceOutputs(partial, face, m.labels, motion, fw, phones, audio, fo, warnings, progress);
  progress.End();
  WriteRetargetPlot(partial / "plots/retarget.png", written.aperture, rate, fw.names, fw.weights,
                    take.manifest.take_id);

  std::ostringstream report;
  report << "# Retarget report\n\n";
  report << WarningsMarkdown(warnings);
  report << "Take " << take_name << " (" << take.manifest.take_id << ", subject "
         << take.manifest.subject << ", expression "
         << (take.manifest.expression.empty() ? "-" : take.manifest.expression)
         << "): " << m.frame_count << " frames at " << FormatFixed(rate, 3) << " Hz, "
         << m.marker_count() << " markers, " << FormatFixed(100 * m.GapFraction(), 2)
         << " % of samples in gaps (the solve carries the weights across them).\n\n"
         << "Rest: "
         << (o.calibration.empty()
                 ? (o.rest_frame >= 0 ? "frame " + std::to_string(o.rest_frame)
                                      : std::string("the median of the take's first 0.25 s"))
                 : std::string("the calibration's neutral"))
         << ".\n\nHead " << o.face << ": " << fw.note << "\n\nFiles: weights.csv, face.glb"
         << (written.wrote_viewer ? ", viewer.html (open it in a browser)" : "")
         << (written.wrote_viewer && audio.frame_count() > 0 ? ", speech.wav (the take's sound)"
                                                             : "")
         << (o.preview ? ", preview.mp4" : "") << ", plots/retarget.png.\n\n"
         << "![retarget](plots/retarget.png)\n";
  WriteTextFileAtomically(partial / "report.md", report.str());
  folder.Commit();
  RetargetSummary s;
  s.frames = m.frame_count;
  s.rate_hz = rate;
  s.animated_targets = written.animated;
  s.weight_names = fw.names;
  s.warnings = warnings;
  s.jaw_open_aperture_r = written.jaw_aperture_r;
  ThrowIfStrict(o.strict, o.out.string(), warnings);
  return s;
}

}  // namespace facemo::synth
