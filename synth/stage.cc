#include "synth/stage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/c3d.h"
#include "core/error.h"
#include "core/face_model.h"
#include "core/labels.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/options.h"
#include "core/output_folder.h"
#include "core/phonesets.h"
#include "core/plot.h"
#include "core/subprocess.h"
#include "core/textgrid.h"
#include "core/wav.h"
#include "learn/coart_file.h"
#include "synth/face_fit.h"
#include "synth/face_outputs.h"
#include "synth/preview.h"
#include "synth/quality.h"
#include "synth/viewer.h"

namespace facemo::synth {
namespace {

namespace fs = std::filesystem;

std::vector<TimedLabel> NormalizePhones(std::vector<TimedLabel> labels, const PhoneSet& set,
                                        const std::string& source) {
  for (auto& l : labels) {
    if (IsPauseLabel(l.label)) {
      l.label = "sil";
      continue;
    }
    auto a = ToArpabet(set, l.label);
    if (a) l.label = *a;
  }
  if (labels.empty()) throw Error(source + ": no phones");
  for (size_t i = 0; i < labels.size(); ++i) {
    if (!(labels[i].end_s > labels[i].start_s) ||
        (i && labels[i].start_s < labels[i - 1].start_s)) {
      ThrowFieldError(source, "phone " + std::to_string(i + 1), "increasing times with end > start",
                      FormatFixed(labels[i].start_s, 3));
    }
  }
  return labels;
}

std::vector<TimedLabel> ReadPhoneFile(const fs::path& path, const std::string& tier,
                                      const std::string& set_name) {
  auto set = PhoneSetFromName(set_name);
  if (!set) throw UsageError("--phoneset: unknown phone set '" + set_name + "'");
  std::vector<TimedLabel> labels;
  if (path.extension() == ".TextGrid") {
    const TextGrid g = ReadTextGrid(path);
    const TextGridTier* t = g.Find(tier);
    if (t == nullptr) ThrowFieldError(path.string(), "tier", "a tier named " + tier, "none");
    labels = t->items;
  } else {
    labels = ReadLabelFile(path);
  }
  return NormalizePhones(labels, *set, path.string());
}

// A constant, or "time value" lines (linear between them, held at the ends), clamped to 0..1.
std::vector<double> Intensity(const std::string& spec, double rate_hz, int64_t frames) {
  std::vector<double> out(static_cast<size_t>(frames));
  double constant = 0;
  if (ParseNumber(spec, constant)) {
    if (!(constant >= 0 && constant <= 1)) {
      throw UsageError("--intensity: expected 0..1 or a file, found " + spec);
    }
    std::fill(out.begin(), out.end(), constant);
    return out;
  }
  std::ifstream in(spec);
  if (!in) throw Error("--intensity: expected 0..1 or a readable file, found '" + spec + "'");
  std::vector<std::pair<double, double>> points;
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    std::string a, b;
    double t = 0, v = 0;
    if (!(f >> a >> b) || !ParseNumber(a, t) || !ParseNumber(b, v) || !std::isfinite(t) ||
        !(v >= 0 && v <= 1) || (!points.empty() && t <= points.back().first)) {
      ThrowFieldError(spec, "line " + std::to_string(n),
                      "'time value' with increasing times and values in 0..1", line);
    }
    points.emplace_back(t, v);
  }
  if (points.empty()) throw Error(spec + ": no 'time value' lines");
  for (int64_t k = 0; k < frames; ++k) {
    const double t = k / rate_hz;
    auto it = std::lower_bound(points.begin(), points.end(), std::make_pair(t, -1.0));
    if (it == points.begin()) {
      out[k] = points.front().second;
    } else if (it == points.end()) {
      out[k] = points.back().second;
    } else {
      const auto& [t1, v1] = *it;
      const auto& [t0, v0] = *(it - 1);
      out[k] = v0 + (t - t0) / (t1 - t0) * (v1 - v0);
    }
  }
  return out;
}

// Phones of `text` in `audio`, by facemo-align run as its own stage into `scratch`.
std::vector<TimedLabel> AlignedPhones(const std::string& text, const std::string& audio,
                                      const std::string& corrections, const fs::path& scratch) {
  const fs::path out = scratch / "alignment";
  RunProcessChecked({SiblingExecutable("facemo-align"), "--quiet", "--progress", "none", audio,
                     "--text", text, "--corrections", corrections, "-o", out.string()});
  const TextGrid g = ReadTextGrid(out.string() + ".TextGrid");
  const TextGridTier* t = g.Find("phones");
  if (t == nullptr) throw Error(out.string() + ".TextGrid: no phones tier");
  return NormalizePhones(t->items, PhoneSet::kArpabet, out.string() + ".TextGrid");
}

// Phones of `text` (facemo-align --pronounce) timed by the learned phone durations, with the
// learned pause before and after.
std::vector<TimedLabel> TimedFromText(const std::string& text, const learn::KeyVisemes& keys,
                                      std::string* note) {
  if (keys.durations.empty())
    throw Error(
        "--text without --audio needs phone durations in key-visemes.json (learn them "
        "again with this version of facemo-learn visemes)");
  const std::string listing = RunProcessChecked(
      {SiblingExecutable("facemo-align"), "--quiet", "--pronounce", "--text", text});
  double all = 0;
  int count = 0;
  for (const auto& [phone, d] : keys.durations)
    if (phone != "sil") all += d.mean_s * d.count, count += d.count;
  const double fallback = count ? all / count : 0.08;
  int unknown = 0;
  const auto sil = keys.durations.find("sil");
  const double pause = sil != keys.durations.end() ? std::max(0.15, sil->second.mean_s) : 0.2;
  std::vector<TimedLabel> phones;
  double t = 0;
  auto add = [&](const std::string& label, double d) {
    phones.push_back({t, t + d, label});
    t += d;
  };
  add("sil", pause);
  std::istringstream lines(listing);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream f(line);
    std::string word, ph;
    f >> word;
    while (f >> ph) {
      const auto d = keys.durations.find(ph);
      if (d == keys.durations.end()) ++unknown;
      add(ph, d == keys.durations.end() ? fallback : d->second.mean_s);
    }
  }
  add("sil", pause);
  if (phones.size() <= 2) throw Error("--text: no phones for '" + text + "'");
  *note =
      "Phones from the text (facemo-align --pronounce), timed by the mean durations learned "
      "from the neutral takes (" +
      std::to_string(count) + " phones" +
      (unknown ? ", " + std::to_string(unknown) + " phones never seen took the overall mean" : "") +
      ").";
  return phones;
}

// The co-articulation model to use: the file's kind unless the user asked for another one the
// file holds (every file holds deng2006).
learn::CoartKind ChosenKind(const learn::CoartFile& file, const std::string& asked,
                            const std::string& path) {
  if (asked == "file") return file.kind;
  const learn::CoartKind k = *learn::CoartKindFromName(asked);
  if (k != learn::CoartKind::kDeng2006 && k != file.kind)
    throw Error("--coart-model " + asked + ": " + path + " holds the " +
                learn::CoartKindName(file.kind) +
                " model and deng2006 (learn it with facemo-learn coart --model " + asked + ")");
  return k;
}

// The lips' contacts after the expression is added (its displacements may part the lips where
// speech closed them): met again by the smooth correction, the bilabials counted; a warning when
// the speaker's closure is the rest shape's (no P, B or M in the training takes) or coart.json
// has none.
std::string MeetContacts(const learn::CoartFile& coart, const std::vector<std::string>& markers,
                         const std::vector<TimedLabel>& phones, double rate,
                         Eigen::MatrixXd& motion, std::vector<QualityWarning>& warnings) {
  const std::optional<learn::ContactModel> c =
      coart.contacts ? coart.contacts->OnSensors(markers) : std::nullopt;
  if (!c) {
    warnings.push_back({"no-lip-contacts",
                        "coart.json has no lip contacts (written before them, or its lip "
                        "markers lack UL and LL): nothing holds the lips closed at P, B and M"});
    return "";
  }
  std::vector<double> times(static_cast<size_t>(motion.cols()));
  for (size_t f = 0; f < times.size(); ++f) times[f] = static_cast<double>(f) / rate;
  learn::ApplyContacts(c->Pins(phones, times), rate, c->options.reach_s, &motion);
  if (c->source == "rest")
    warnings.push_back({"closure-from-rest",
                        "the training takes had no P, B or M: the lips close to their rest "
                        "shape's gap (" +
                            FormatFixed(c->gap_mm, 1) +
                            " mm between UL and LL), not one the speaker was seen to make"});
  const auto [closed, middles] = c->Closed(phones, times, motion);
  std::ostringstream o;
  o << "Lips: " << closed << " of " << middles << " P B M middles closed on the markers (UL to LL "
    << FormatFixed(c->gap_mm, 2) << " mm, the speaker's closure; closed up to "
    << FormatFixed(c->closed_mm, 2) << " mm).";
  return o.str();
}

std::string SpeechNote(const learn::CoartFile& file, learn::CoartKind kind,
                       const SpeechResult& speech, size_t markers) {
  std::ostringstream o;
  if (kind == learn::CoartKind::kDeng2006) {
    o << "Neutral speech by the paper's model (deng2006, Algorithm 1): " << speech.stats.triphones
      << " triphone models, " << speech.stats.diphones << " diphone models, " << speech.stats.cosine
      << " cosine joins where no model was learned.";
  } else {
    o << "Neutral speech by the " << learn::CoartKindName(kind) << " model ("
      << (file.selection_folds == "given"
              ? std::string("chosen by the user when learning")
              : "chosen by cross-validation on the training takes: " + file.selection_folds)
      << "), " << speech.learned_markers << " of " << markers << " markers.";
    if (speech.learned_markers < static_cast<int>(markers))
      o << " The others by the paper's model: " << speech.stats.triphones << " triphone, "
        << speech.stats.diphones << " diphone models, " << speech.stats.cosine << " cosine joins.";
  }
  return o.str();
}

}  // namespace

void SynthOptions::Check() const {
  CheckOption(rate > 0 && rate <= 1000, "--rate", rate, "0 < Hz <= 1000");
  CheckOption(gltf_rate > 0 && gltf_rate <= 1000, "--gltf-rate", gltf_rate, "0 < Hz <= 1000");
  if (renderer != "gl" && renderer != "sketch")
    throw UsageError("--renderer: expected gl or sketch, found '" + renderer + "'");
  if (expression.empty() != expression_space.empty()) {
    throw UsageError("--expression and --expression-space go together");
  }
  if (phones.empty() && text.empty())
    throw UsageError("give the phones: --phones FILE, or --text (with or without --audio)");
  if (!phones.empty() && !text.empty()) throw UsageError("give --phones or --text, not both");
  if (out.empty()) throw UsageError("-o: expected an output folder");
  if (coart.empty()) throw UsageError("--coart: expected coart.json (facemo-learn coart)");
  if (visemes.empty()) throw UsageError("--visemes: expected key-visemes.json");
  if (!calibration.empty() && !rbf.empty())
    throw UsageError("--calibration and --rbf are two mappings onto the face: give one");
  if (coart_model != "file" && !learn::CoartKindFromName(coart_model))
    throw UsageError("--coart-model: expected file, deng2006, trajectory, window or fusion, got '" +
                     coart_model + "'");
}

namespace {

// Everything RunSynth reads, the cheapest first, before any work: a wrong face or expression
// fails at once. With --text and --audio the phones come from facemo-align (phones.TextGrid in
// the output), with --text alone from the learned durations.
struct SynthInputs {
  learn::CoartFile coart;
  learn::CoartKind kind = learn::CoartKind::kDeng2006;
  learn::KeyVisemes keys;
  std::optional<learn::ExpressionSpace> space;
  std::optional<FaceModel> face;  // always set (FaceModel has no empty state)
  std::vector<TimedLabel> phones;
  std::string timing_note;  // for the report: where the phones' times came from
  Audio audio;              // the speech for the preview and the viewer; empty: silent
};

SynthInputs ReadSynthInputs(const SynthOptions& o, const fs::path& partial, Progress& progress) {
  SynthInputs in;
  if (!o.phones.empty()) {  // the cheapest input first: its errors come before the models'
    in.phones = ReadPhoneFile(o.phones, o.tier, o.phoneset);
    in.timing_note = "Phones with times from " + o.phones + ".";
  }
  in.coart = learn::CoartFile::Read(o.coart);
  in.kind = ChosenKind(in.coart, o.coart_model, o.coart);
  in.keys = learn::KeyVisemes::Read(o.visemes);
  // Every input is read before the work starts: a wrong face or expression fails at once.
  if (!o.expression.empty()) {
    in.space = learn::ExpressionSpace::Read(o.expression_space);
    if (!in.space->expressions.count(o.expression)) {
      std::string names;
      for (const auto& [n, c] : in.space->expressions) names += (names.empty() ? "" : ", ") + n;
      throw Error("--expression " + o.expression + ": " + o.expression_space + " holds " + names);
    }
  }
  in.face = FaceModel::Load(o.face);
  if (o.phones.empty() && !o.audio.empty()) {
    progress.Begin("aligning the text to " + o.audio + " (facemo-align)", 0);
    in.phones = AlignedPhones(o.text, o.audio, o.corrections, partial);
    fs::rename(partial / "alignment.TextGrid", partial / "phones.TextGrid");
    fs::remove(partial / "alignment.json");
    in.timing_note = "Phones aligned to " + o.audio + " by facemo-align (phones.TextGrid).";
  } else if (o.phones.empty()) {
    in.phones = TimedFromText(o.text, in.keys, &in.timing_note);
  }
  // The sound of the preview and the viewer: the speech given (any format facemo-align read).
  if (!o.audio.empty() && (o.preview || o.viewer)) {
    try {
      in.audio = ReadAudio(o.audio);
    } catch (const Error& e) {
      LogWarning(std::string(e.what()) + ": the preview and the viewer stay silent");
    }
  }
  return in;
}

// What the neutral speech says about its inputs: phones without a key viseme, a paper's model
// with no learned join.
std::vector<QualityWarning> SpeechWarnings(const SpeechResult& speech,
                                           const learn::KeyVisemes& keys) {
  std::vector<QualityWarning> warnings;
  if (!speech.missing_visemes.empty()) {
    std::string list;
    for (const auto& m : speech.missing_visemes) list += " " + m;
    warnings.push_back(
        {"phones-fell-back", "no key viseme for the phone labels" + list +
                                 ": they took the silence shape (labels of another phone set? "
                                 "--phoneset, docs/synth.md)"});
  }
  const int drove_deng = static_cast<int>(keys.markers.size()) - speech.learned_markers;
  if (drove_deng > 0 && speech.stats.triphones + speech.stats.diphones == 0 &&
      speech.stats.cosine > 0)
    warnings.push_back({"no-learned-joins",
                        "the paper's model drove " + std::to_string(drove_deng) +
                            " markers with no learned diphone or triphone (" +
                            std::to_string(speech.stats.cosine) +
                            " cosine joins): the training takes do not cover these phone pairs"});
  return warnings;
}

// synth.c3d (every marker of the key visemes at `rate`) and curves.csv (time, intensity, the
// PIEES coordinates).
void WriteMarkerFiles(const fs::path& partial, const std::vector<std::string>& markers,
                      const Eigen::MatrixXd& motion, const std::vector<double>& level,
                      const Eigen::MatrixXd& curve, double rate) {
  const auto frames = static_cast<int64_t>(motion.cols());
  C3dFile c3d;
  c3d.points.labels = markers;
  c3d.points.rate_hz = rate;
  c3d.points.Resize(frames);
  for (int64_t f = 0; f < frames; ++f) {
    for (int m = 0; m < c3d.points.marker_count(); ++m) {
      c3d.points.set_position(f, m, motion.block<3, 1>(3 * m, f).cast<float>());
      const size_t s = c3d.points.sample_index(f, m);
      c3d.points.flags[s] = 0;
      c3d.points.residuals_mm[s] = 0.0f;
    }
  }
  WriteC3d(partial / "synth.c3d", c3d);
  // curves.csv: time, intensity, the PIEES coordinates.
  std::ostringstream csv;
  csv << "time_s,intensity" << (curve.size() ? ",piees_1,piees_2,piees_3" : "") << "\n";
  for (int64_t f = 0; f < frames; ++f) {
    csv << FormatFixed(f / rate, 6) << "," << FormatFixed(level[f], 4);
    for (Eigen::Index k = 0; k < std::min<Eigen::Index>(3, curve.rows()); ++k) {
      csv << "," << FormatFixed(curve(k, f), 5);
    }
    csv << "\n";
  }
  WriteTextFileAtomically(partial / "curves.csv", csv.str());
}

// plots/synth.png: the lip aperture (UL - LL) with the phone middles, the expression curve in the
// PIEES, the five most used weights.
void WriteSynthPlot(const fs::path& path, const SynthOptions& o,
                    const std::vector<TimedLabel>& phones, const Eigen::VectorXd& aperture,
                    const Eigen::MatrixXd& curve, const std::vector<double>& level,
                    const std::vector<std::string>& weight_names, const Eigen::MatrixXd& weights) {
  const auto frames = static_cast<int64_t>(aperture.size());
  PlotSeries opening;
  opening.title = "UL - LL distance (mm)";
  for (int64_t f = 0; f < frames; ++f) {
    opening.x.push_back(f / o.rate);
    opening.y.push_back(aperture(f));
  }
  PlotPanel p{"synthesised lip opening" + (o.expression.empty() ? "" : ", " + o.expression),
              "time (s)",
              "mm",
              {opening},
              false,
              {}};
  for (const auto& ph : phones) {
    p.vertical_lines.push_back((ph.start_s + ph.end_s) / 2);
    p.vertical_labels.push_back(IsPauseLabel(ph.label) ? "" : ph.label);
  }
  Plot plot;
  plot.panels.push_back(p);
  if (curve.size()) {
    PlotPanel e{
        "expression curve in the PIEES (patch sampling)", "time (s)", "coordinate", {}, false, {}};
    for (Eigen::Index k = 0; k < std::min<Eigen::Index>(3, curve.rows()); ++k) {
      PlotSeries s;
      s.title = "PC" + std::to_string(k + 1);
      for (int64_t f = 0; f < frames; ++f) {
        s.x.push_back(f / o.rate);
        s.y.push_back(curve(k, f) * level[f]);
      }
      e.series.push_back(s);
    }
    plot.panels.push_back(e);
  }
  plot.panels.push_back(MostUsedWeightsPanel("blendshape weights (the five most used)",
                                             weight_names, weights, o.rate));
  try {
    WritePlot(path, plot);
  } catch (const std::exception& e) {
    LogWarning(FormatErrorChain(e));
  }
}

struct ReportFacts {
  const std::vector<QualityWarning>& warnings;
  const std::string& timing_note;
  std::string speech_note;
  const std::string& mapping_note;
  const PatchStats& patches;
  bool wrote_viewer = false, has_speech = false;
  const PreviewSummary& preview;
};

// report.md: the warnings first, then what was done, the files, the plot.
void WriteSynthReport(const fs::path& path, const SynthOptions& o,
                      const std::vector<TimedLabel>& phones, int64_t frames, const ReportFacts& f) {
  std::ostringstream report;
  report << "# Synthesis report\n\n";
  report << WarningsMarkdown(f.warnings);
  report << phones.size() << " phones, " << FormatFixed(phones.back().end_s, 3) << " s, " << frames
         << " frames at " << o.rate << " Hz. " << f.timing_note << "\n\n"
         << f.speech_note << "\n";
  if (!o.expression.empty()) {
    report << "\nExpression " << o.expression << " at intensity " << o.intensity << ": "
           << f.patches.patches << " patches of " << o.patch.patch << " (boundary "
           << o.patch.boundary << ", tolerance " << o.patch.tolerance << "), the tolerance relaxed "
           << f.patches.relaxations << " times (largest " << FormatFixed(f.patches.max_tolerance, 3)
           << "), seed " << o.patch.seed << ".\n";
  }
  report << "\nFace " << o.face << ": " << f.mapping_note << "\n"
         << "\nFiles: synth.c3d (markers, head frame, mm), curves.csv, weights.csv, face.glb"
         << (f.wrote_viewer ? ", viewer.html (open it in a browser: the face with its speech, "
                              "phones and curves)"
                            : "")
         << (f.wrote_viewer && f.has_speech ? ", speech.wav" : "")
         << (o.preview ? ", preview.mp4" : "") << ", plots/synth.png.\n\n";
  if (o.preview)
    report << "The preview is drawn by " << f.preview.renderer << ", "
           << FormatFixed(f.preview.render_ms, 1) << " ms a frame.\n\n";
  report << "![synthesis](plots/synth.png)\n";
  WriteTextFileAtomically(path, report.str());
}

}  // namespace

SynthSummary RunSynth(const SynthOptions& o, Progress& progress) {
  o.Check();
  OutputFolder folder(o.out);
  const fs::path& partial = folder.partial();
  SynthInputs in = ReadSynthInputs(o, partial, progress);
  const learn::CoartFile& coart = in.coart;
  const learn::CoartKind kind = in.kind;
  const learn::KeyVisemes& keys = in.keys;
  const std::vector<TimedLabel>& phones = in.phones;
  const std::optional<learn::ExpressionSpace>& space = in.space;
  FaceModel& face = *in.face;
  const Audio& audio = in.audio;
  const std::string& timing_note = in.timing_note;
  const double duration = phones.back().end_s;
  const int64_t frames = static_cast<int64_t>(std::floor(duration * o.rate)) + 1;
  progress.Begin(std::string("neutral speech (") + learn::CoartKindName(kind) + "), " +
                     std::to_string(frames) + " frames",
                 0);
  const SpeechResult speech = SynthesizeSpeech(coart, kind, keys, phones, o.rate, frames);
  std::vector<QualityWarning> warnings = SpeechWarnings(speech, keys);
  Eigen::MatrixXd motion = speech.markers_mm;
  Eigen::MatrixXd curve;
  PatchStats ps;
  std::vector<double> level(static_cast<size_t>(frames), 0.0);
  if (!o.expression.empty()) {
    progress.Begin("expression " + o.expression + " (patch sampling in the PIEES)", 0);
    level = Intensity(o.intensity, o.rate, frames);
    const Eigen::MatrixXd d =
        ExpressionDisplacements(*space, o.expression, keys.markers, frames, o.patch, &ps, &curve);
    for (int64_t f = 0; f < frames; ++f) motion.col(f) += level[f] * d.col(f);
  }
  const std::string contact_note =
      MeetContacts(coart, keys.markers, phones, o.rate, motion, warnings);
  WriteMarkerFiles(partial, keys.markers, motion, level, curve, o.rate);

  // The face: its weights through the RBF model, the calibration, or fitted to its targets.
  progress.Begin("mapping to the face " + o.face, 0);
  // The face's rest pose is the face at rest: the silence key shape, else the neutral mean.
  const auto sil = keys.visemes.find("sil");
  const Eigen::VectorXd rest =
      sil != keys.visemes.end() ? sil->second.mean_mm : keys.neutral_mean_mm;
  FaceWeights fw =
      MapToFace({o.face, o.rbf, o.calibration, o.marker_vertices, nullptr, o.seal_lips}, face,
                keys.markers, rest, motion, o.rate, phones, warnings);
  const std::vector<std::string>& weight_names = fw.names;
  const Eigen::MatrixXd& weights = fw.weights;
  const std::string caption =
      o.expression.empty() ? "neutral speech" : o.expression + ", intensity " + o.intensity;
  FaceOutputOptions fo;
  fo.rate = o.rate, fo.gltf_rate = o.gltf_rate, fo.viewer = o.viewer, fo.preview = o.preview;
  fo.renderer = o.renderer;
  fo.animation = o.expression.empty() ? "speech" : o.expression;
  fo.caption = caption;
  fo.title = caption + (o.text.empty() ? "" : ": \"" + o.text + "\"");
  fo.expression = o.expression;
  const FaceOutputs written = WriteFaceOutputs(partial, face, keys.markers, motion, fw, phones,
                                               audio, fo, warnings, progress);
  const std::string& mapping_note = fw.note;
  const Eigen::VectorXd& aperture = written.aperture;
  const double summary_jaw_aperture_r = written.jaw_aperture_r;
  const int animated = written.animated;
  const bool wrote_viewer = written.wrote_viewer;
  const PreviewSummary& preview = written.preview;

  progress.End();
  if (aperture.size() > 0)
    WriteSynthPlot(partial / "plots/synth.png", o, phones, aperture, curve, level, weight_names,
                   weights);
  ReportFacts facts{warnings,
                    timing_note,
                    SpeechNote(coart, kind, speech, keys.markers.size()) +
                        (contact_note.empty() ? "" : " " + contact_note),
                    mapping_note,
                    ps,
                    wrote_viewer,
                    audio.frame_count() > 0,
                    preview};
  WriteSynthReport(partial / "report.md", o, phones, frames, facts);
  folder.Commit();
  SynthSummary summary;
  summary.frames = frames;
  summary.phones = static_cast<int>(phones.size());
  summary.kind = kind;
  summary.speech = speech.stats;
  summary.learned_markers = speech.learned_markers;
  summary.animated_targets = animated;
  summary.warnings = warnings;
  summary.jaw_open_aperture_r = summary_jaw_aperture_r;
  ThrowIfStrict(o.strict, o.out.string(), warnings);
  return summary;
}

}  // namespace facemo::synth
