#include "synth/face_outputs.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "learn/rbf.h"
#include "learn/rom.h"
#include "synth/face_fit.h"
#include "synth/synthesis.h"
#include "synth/viewer.h"

namespace facemo::synth {
namespace fs = std::filesystem;

// Curves (rows x frames at rate) resampled to `out_rate` by linear interpolation.
Eigen::MatrixXf Resampled(const Eigen::MatrixXd& w, double rate, double out_rate,
                          std::vector<float>* times) {
  const double duration = (w.cols() - 1) / rate;
  const auto n = static_cast<Eigen::Index>(std::floor(duration * out_rate + 1e-9)) + 1;
  Eigen::MatrixXf out(w.rows(), n);
  times->clear();
  for (Eigen::Index k = 0; k < n; ++k) {
    const double t = k / out_rate;
    times->push_back(static_cast<float>(t));
    const double x = std::min(t * rate, static_cast<double>(w.cols() - 1));
    const auto i0 = static_cast<Eigen::Index>(std::floor(x));
    const Eigen::Index i1 = std::min<Eigen::Index>(i0 + 1, w.cols() - 1);
    out.col(k) = (w.col(i0) + (x - i0) * (w.col(i1) - w.col(i0))).cast<float>();
  }
  return out;
}

// The lips' opening (UL to LL, mm per frame; empty without those markers).
Eigen::VectorXd LipAperture(const std::vector<std::string>& markers,
                            const Eigen::MatrixXd& motion) {
  const auto frames = motion.cols();
  Eigen::VectorXd aperture;
  const auto ul = std::find(markers.begin(), markers.end(), "UL");
  const auto ll = std::find(markers.begin(), markers.end(), "LL");
  if (ul != markers.end() && ll != markers.end()) {
    const Eigen::Index u = 3 * (ul - markers.begin()), l = 3 * (ll - markers.begin());
    aperture.resize(frames);
    for (int64_t f = 0; f < frames; ++f)
      aperture(f) = (motion.block<3, 1>(u, f) - motion.block<3, 1>(l, f)).norm();
  }
  return aperture;
}

namespace {

// The targets among `names` the solve takes: those that move a vertex and, when `drop_presets`,
// not a VRM whole-face preset or hide shape; what is left out goes to `still` and `presets`.
std::vector<std::string> SolvableTargets(const FaceModel& face,
                                         const std::vector<std::string>& names, bool drop_presets,
                                         std::vector<std::string>* still,
                                         std::vector<std::string>* presets) {
  const std::vector<std::string> empty = face.StillTargets();
  std::vector<std::string> out;
  for (const auto& n : names) {
    if (std::find(empty.begin(), empty.end(), n) != empty.end()) {
      // A rest shape exported empty (viseme_sil, a neutral) is what it should be: left out
      // silently; any other empty shape is named.
      if (n != "viseme_sil" && n != "sil" && !IsWholeFacePreset(n)) still->push_back(n);
    } else if (drop_presets && IsWholeFacePreset(n)) {
      presets->push_back(n);
    } else {
      out.push_back(n);
    }
  }
  return out;
}

// The mapping note's account of the targets left out.
std::string LeftOutNote(const std::vector<std::string>& still,
                        const std::vector<std::string>& presets) {
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& n : v) s += (s.empty() ? "" : ", ") + n;
    return s;
  };
  std::string note;
  if (!still.empty())
    note += " Left out of the solve: " + std::to_string(still.size()) +
            " targets that move no vertex (" + list(still) + ").";
  if (!presets.empty())
    note += " Left out as whole-face presets or hide shapes (VRM runtimes drive them whole): " +
            std::to_string(presets.size()) + " (" + list(presets) + ").";
  return note;
}

}  // namespace

// The head's lips for a solve: where they are, the bilabials of the phones and the frames that
// hold them (none without either).
struct LipPlan {
  std::optional<LipSeal> seal;
  std::string missing;  // why the lips were not found
  std::vector<std::pair<double, double>> spans;
  std::vector<Eigen::Index> frames;

  const FitContacts* Contacts(const FaceFit& fit, bool wanted, FitContacts* storage) const {
    if (!wanted || !seal || frames.empty()) return nullptr;
    *storage = seal->Contacts(fit.targets, frames);
    return storage;
  }
};

LipPlan PlanLips(const FaceModel& face, const std::string& mesh,
                 const std::vector<TimedLabel>& phones, double rate, Eigen::Index frames) {
  LipPlan p;
  p.spans = BilabialSpans(phones);
  if (p.spans.empty()) return p;
  p.seal = FindLipSeal(face, mesh, &p.missing);
  p.frames = SealFrames(p.spans, rate, frames);
  return p;
}

// The count, the report's sentence and the warnings of the lips at the bilabials.
void CountLips(const LipPlan& plan, const std::string& head, bool held, FaceWeights& out,
               double rate, std::vector<QualityWarning>& warnings) {
  if (plan.spans.empty()) return;
  if (!plan.seal) {
    warnings.push_back({"no-lips", "cannot find the lips of " + head + " (" + plan.missing +
                                       "): its P, B and M are not held closed"});
    return;
  }
  const LipSeal& seal = *plan.seal;
  out.sealed = CountSealed(seal, plan.spans, out.names, out.weights, rate);
  std::ostringstream o;
  o << "Lips on the head: " << out.sealed.sealed << " of " << out.sealed.bilabials
    << " bilabials sealed (" << seal.Describe() << "; sealed: every pair within "
    << (seal.rest_closed ? "its rest gap (to 0.2 mm) or 1 mm" : "1 mm") << " at the phone's middle"
    << (held ? ", held there by the solve" : ", not held by the solve") << ").";
  out.lips = o.str();
  if (out.sealed.sealed == out.sealed.bilabials) return;
  if (!seal.Closable(out.names))
    warnings.push_back(
        {"no-lip-closer", head +
                              ": no combination of the shapes animated brings its lips together "
                              "(they rest " +
                              FormatFixed(seal.rest_gap_mm.minCoeff(), 1) +
                              " mm apart or more): give it a mouthClose or mouthPress shape"});
  warnings.push_back({"unsealed-lips",
                      std::to_string(out.sealed.bilabials - out.sealed.sealed) + " of " +
                          std::to_string(out.sealed.bilabials) + " P, B and M leave the lips of " +
                          head + " apart (widest " + FormatFixed(out.sealed.widest_mm, 1) +
                          " mm at " + FormatFixed(out.sealed.widest_at_s, 2) + " s)"});
}

FaceWeights MapToFace(const FaceMapping& o, const FaceModel& face,
                      const std::vector<std::string>& markers, const Eigen::VectorXd& rest,
                      const Eigen::MatrixXd& motion, double rate,
                      const std::vector<TimedLabel>& phones,
                      std::vector<QualityWarning>& warnings) {
  FaceWeights out;
  LipPlan lips;
  bool held = false;
  FitContacts contacts;
  std::vector<std::string>& weight_names = out.names;
  Eigen::MatrixXd& weights = out.weights;
  std::string& mapping_note = out.note;
  if (!o.rbf.empty()) {
    const auto rbf = learn::RbfModel::Read(o.rbf);
    weights = BlendshapeWeights(rbf, markers, motion);
    lips = PlanLips(face, "", phones, rate, motion.cols());
    weight_names = rbf.blendshapes;
    mapping_note = "Weights through the RBF model " + o.rbf + " (" +
                   std::to_string(weight_names.size()) + " blendshapes).";
  } else if (!o.calibration.empty()) {
    const learn::Calibration cal =
        o.calibration_read ? *o.calibration_read : learn::Calibration::Read(o.calibration);
    // The head's targets: those of its morph meshes (one name drives every mesh that has it), but
    // those that move nothing and the whole-face presets.
    std::vector<std::string> still, presets;
    std::vector<std::string> targets =
        SolvableTargets(face, face.target_names(), true, &still, &presets);
    // Of what is left out, only what the calibration would have solved matters here.
    std::erase_if(still, [&](const std::string& n) {
      return std::find(cal.shapes.begin(), cal.shapes.end(), n) == cal.shapes.end();
    });
    FaceFit fit;
    try {
      fit = PrepareCalibratedFit(cal, targets, markers);
    } catch (const Error& e) {
      throw Error(o.calibration + " on " + o.face + ": " + e.what());
    }
    lips = PlanLips(face, "", phones, rate, motion.cols());
    const FitContacts* c = lips.Contacts(fit, o.seal_lips, &contacts);
    held = c != nullptr;
    FitStats fs_stats;
    weights = FitFaceWeights(fit, motion, rate, &fs_stats, c);
    const FaceFitQuality q{true, static_cast<int>(fit.markers.size()), 0.0,
                           fs_stats.rms_residual_mm, still};
    for (auto& w : CheckFaceFit(q)) warnings.push_back(std::move(w));
    weight_names = fit.targets;
    int n_uncovered = 0;
    for (const auto& t : targets)
      if (std::find(fit.targets.begin(), fit.targets.end(), t) == fit.targets.end()) ++n_uncovered;
    // What the speaker can do and the head cannot show.
    std::string uncarried;
    int n_uncarried = 0;
    for (const auto& shape : cal.shapes)
      if (std::find(fit.targets.begin(), fit.targets.end(), shape) == fit.targets.end())
        uncarried += (n_uncarried++ ? ", " : "") + shape;
    if (n_uncarried)
      warnings.push_back(
          {"uncarried-shapes", std::to_string(n_uncarried) + " of the calibration's " +
                                   std::to_string(cal.shapes.size()) +
                                   " shapes are not targets of " + o.face + " (" + uncarried +
                                   "): that motion of the speaker does not reach the head"});
    mapping_note = "Weights solved with the speaker's ROM calibration " + o.calibration + " (" +
                   std::to_string(fit.targets.size()) + " of the head's targets calibrated, " +
                   std::to_string(n_uncovered) +
                   " left at 0; weights in [0, 1] with sparsity, smoothness, symmetry and "
                   "antagonistic pairs apart; docs/synth.md): fit residual " +
                   FormatFixed(fs_stats.rms_residual_mm, 2) + " mm RMS over " +
                   std::to_string(fit.markers.size()) + " markers." + LeftOutNote(still, presets);
    if (!fit.composite.empty()) {
      std::string list;
      for (const auto& t : fit.composite) list += (list.empty() ? "" : ", ") + t;
      mapping_note += " " + std::to_string(fit.composite.size()) +
                      " of them VRM presets or visemes solved as their usual ARKit mixes (" + list +
                      "; synth/face_fit.h PresetRecipes).";
    }
  } else {
    MarkerVertices map;
    if (!o.marker_vertices.empty()) {
      map = ReadMarkerVertices(o.marker_vertices);
    } else {
      for (const auto& mesh : face.morph_meshes()) {
        map.vertices = face.MarkerVertices(mesh);
        if (!map.vertices.empty()) {
          map.mesh = mesh;
          break;
        }
      }
      if (map.vertices.empty())
        throw Error(o.face +
                    ": the face does not say which vertex lies under each marker: give "
                    "--marker-vertices FILE or --rbf rbf.json");
    }
    // The targets to fit: the file's, else the mesh's own but its whole-face presets; never those
    // that move nothing.
    const FaceMeshGeometry mesh = face.Geometry(map.mesh);
    std::vector<std::string> still, presets;
    const bool given = !map.targets.empty();
    if (!given)
      map.targets.assign(mesh.target_names.begin(),
                         mesh.target_names.begin() + static_cast<std::ptrdiff_t>(mesh.own_targets));
    map.targets = SolvableTargets(face, map.targets, !given, &still, &presets);
    if (map.targets.empty())
      throw Error(o.face + ": none of the targets of mesh " + map.mesh +
                  " moves a vertex (or all are whole-face presets): nothing to animate");
    const FaceFit fit = PrepareFaceFit(mesh, map, markers, rest);
    lips = PlanLips(face, map.mesh, phones, rate, motion.cols());
    const FitContacts* c = lips.Contacts(fit, o.seal_lips, &contacts);
    held = c != nullptr;
    FitStats fs_stats;
    weights = FitFaceWeights(fit, motion, rate, &fs_stats, c);
    const FaceFitQuality q{true, static_cast<int>(fit.markers.size()), fit.alignment_rms_mm,
                           fs_stats.rms_residual_mm, still};
    for (auto& w : CheckFaceFit(q)) warnings.push_back(std::move(w));
    weight_names = fit.targets;
    mapping_note = "Weights fitted to the morph targets of mesh " + map.mesh + " at " +
                   std::to_string(fit.markers.size()) +
                   " marked vertices (the retargeting solve, weights in [0, 1], with sparsity, "
                   "smoothness, symmetry and antagonistic pairs apart; docs/synth.md): rest "
                   "alignment " +
                   FormatFixed(fit.alignment_rms_mm, 2) + " mm RMS, fit residual " +
                   FormatFixed(fs_stats.rms_residual_mm, 2) + " mm RMS." +
                   LeftOutNote(still, presets);
    if (!fit.unmatched.empty()) {
      std::string names;
      for (const auto& u : fit.unmatched) names += (names.empty() ? "" : ", ") + u;
      mapping_note += " Marked but left out (not in the motion, or no sample at rest): " +
                      std::to_string(fit.unmatched.size()) + " (" + names + ").";
    }
  }
  CountLips(lips, o.face, held, out, rate, warnings);
  if (!out.lips.empty()) out.note += " " + out.lips;
  return out;
}

PlotPanel MostUsedWeightsPanel(const std::string& title, const std::vector<std::string>& names,
                               const Eigen::MatrixXd& weights, double rate, size_t count) {
  std::vector<Eigen::Index> order(static_cast<size_t>(weights.rows()));
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<Eigen::Index>(i);
  std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return weights.row(a).sum() > weights.row(b).sum();
  });
  PlotPanel panel{title, "time (s)", "weight", {}, false, {}};
  for (size_t k = 0; k < std::min(count, order.size()); ++k) {
    PlotSeries s;
    s.title = names[static_cast<size_t>(order[k])];
    for (Eigen::Index f = 0; f < weights.cols(); ++f) {
      s.x.push_back(static_cast<double>(f) / rate);
      s.y.push_back(weights(order[k], f));
    }
    panel.series.push_back(s);
  }
  return panel;
}

// weights.csv (docs/formats/weights-csv.md).
void WriteWeightsCsv(const fs::path& path, const std::vector<std::string>& names,
                     const Eigen::MatrixXd& weights, double rate) {
  std::ostringstream wc;
  wc << "time_s";
  for (const auto& b : names) wc << "," << b;
  wc << "\n";
  for (Eigen::Index f = 0; f < weights.cols(); ++f) {
    wc << FormatFixed(f / rate, 6);
    for (Eigen::Index b = 0; b < weights.rows(); ++b) wc << "," << FormatFixed(weights(b, f), 5);
    wc << "\n";
  }
  WriteTextFileAtomically(path, wc.str());
}

namespace {

// viewer.html beside face.glb (synth/viewer.h), with speech.wav when there is speech; the curves
// drawn are the eight most active of the animation's keys.
void WriteViewerOf(const fs::path& partial, const std::string& title, const Audio& audio,
                   const std::string& animation_name, const std::vector<TimedLabel>& phones,
                   const std::vector<std::string>& weight_names, const Eigen::MatrixXf& keyed,
                   double key_rate) {
  ViewerContent vc;
  vc.title = title;
  vc.glb = partial / "face.glb";
  if (audio.frame_count() > 0) {
    // The speech beside the animation (16-bit WAV every browser and DCC tool plays).
    Audio speech_wav = audio;
    speech_wav.encoding = SampleEncoding::kPcm16;
    speech_wav.bext.reset();
    WriteWav(partial / "speech.wav", speech_wav);
    vc.wav = partial / "speech.wav";
  }
  vc.animation = animation_name;
  vc.duration_s = phones.back().end_s;
  vc.phones = phones;
  vc.curve_rate_hz = key_rate;
  const std::vector<int> top = MostActiveRows(keyed, 8);
  vc.curves.resize(static_cast<Eigen::Index>(top.size()), keyed.cols());
  for (size_t k = 0; k < top.size(); ++k) {
    vc.curve_names.push_back(weight_names[static_cast<size_t>(top[k])]);
    vc.curves.row(static_cast<Eigen::Index>(k)) = keyed.row(top[k]);
  }
  WriteViewer(partial / "viewer.html", vc);
}

}  // namespace

FaceOutputs WriteFaceOutputs(const fs::path& partial, FaceModel& face,
                             const std::vector<std::string>& markers, const Eigen::MatrixXd& motion,
                             FaceWeights& fw, const std::vector<TimedLabel>& phones,
                             const Audio& audio, const FaceOutputOptions& o,
                             std::vector<QualityWarning>& warnings, Progress& progress) {
  FaceOutputs out;
  const std::vector<std::string>& weight_names = fw.names;
  const Eigen::MatrixXd& weights = fw.weights;
  // What jawOpen should follow.
  out.aperture = LipAperture(markers, motion);
  const auto jaw = std::find(weight_names.begin(), weight_names.end(), "jawOpen");
  if (jaw != weight_names.end() && out.aperture.size() > 0) {
    // Over the frames where both lip markers were seen (a captured take has gaps).
    std::vector<double> a, j;
    for (Eigen::Index f = 0; f < out.aperture.size(); ++f) {
      if (!std::isfinite(out.aperture(f))) continue;
      a.push_back(out.aperture(f));
      j.push_back(weights(jaw - weight_names.begin(), f));
    }
    const auto n = static_cast<Eigen::Index>(a.size());
    out.jaw_aperture_r = Correlation(Eigen::Map<const Eigen::VectorXd>(j.data(), n),
                                     Eigen::Map<const Eigen::VectorXd>(a.data(), n));
    fw.note += " jawOpen follows the lips' opening (UL to LL) with r = " +
               FormatFixed(out.jaw_aperture_r, 3) + ".";
  }
  WriteWeightsCsv(partial / "weights.csv", weight_names, weights, o.rate);
  for (auto& w : CheckWeights(weight_names, weights, o.rate)) warnings.push_back(std::move(w));
  for (auto& w : CheckJawFollowsLips(out.jaw_aperture_r)) warnings.push_back(std::move(w));
  for (auto& w : CheckExpression(o.expression, weight_names, weights))
    warnings.push_back(std::move(w));
  for (const auto& w : warnings) LogWarning(w.message + " [" + w.code + "]");
  std::vector<float> key_times;
  const Eigen::MatrixXf keyed = Resampled(weights, o.rate, o.gltf_rate, &key_times);
  out.animated = face.AddWeightsAnimation(o.animation, weight_names, key_times, keyed);
  face.WriteGlb(partial / "face.glb");
  fw.note += " face.glb animates " + std::to_string(out.animated) + " of the face's " +
             std::to_string(face.target_names().size()) + " targets at " +
             FormatFixed(o.gltf_rate, 0) + " keys/s.";
  if (o.viewer && !ViewerAvailable()) {
    LogWarning(
        "this build has no three.js: no viewer.html (./facemo installs three.js and esbuild into "
        ".tools/ and rebuilds)");
  } else if (o.viewer) {
    progress.Begin("writing the viewer", 0);
    WriteViewerOf(partial, o.title, audio, o.animation, phones, weight_names, keyed, o.gltf_rate);
    out.wrote_viewer = true;
  }
  if (o.preview) {
    progress.Begin("rendering the preview video", 0);
    PreviewOptions vo;
    vo.caption = o.caption;
    vo.renderer = o.renderer;
    out.preview = WritePreview(partial / "preview.mp4", face, weight_names, weights, o.rate, phones,
                               audio, vo);
  }
  return out;
}

}  // namespace facemo::synth
