// facemo-synth: expressive facial motion from phones with times and the learned models
// (Algorithm 2 up to the marker level): synth.c3d, curves.csv, a report and plots.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/c3d.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/labels.h"
#include "core/numbers.h"
#include "core/phonesets.h"
#include "core/plot.h"
#include "core/textgrid.h"
#include "synth/synthesis.h"

namespace fs = std::filesystem;
using namespace facemo;

namespace {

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
  for (auto& l : labels) {
    if (l.label.empty() || l.label == "sp" || l.label == "pau" || l.label == "#") {
      l.label = "sil";
      continue;
    }
    auto a = ToArpabet(*set, l.label);
    if (a) l.label = *a;
  }
  if (labels.empty()) throw Error(path.string() + ": no phones");
  for (size_t i = 0; i < labels.size(); ++i) {
    if (!(labels[i].end_s > labels[i].start_s) ||
        (i && labels[i].start_s < labels[i - 1].start_s)) {
      ThrowFieldError(path.string(), "phone " + std::to_string(i + 1),
                      "increasing times with end > start", FormatFixed(labels[i].start_s, 3));
    }
  }
  return labels;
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
  if (!in) throw UsageError("--intensity: expected 0..1 or a readable file, found '" + spec + "'");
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

}  // namespace

int main(int argc, char** argv) {
  Cli cli("synth",
          "Synthesise expressive facial motion from phones with times and the learned models "
          "(co-articulation, key visemes, expression space).");
  std::string phones_path, tier = "phones", phoneset = "arpabet", coart_path, visemes_path,
                           expr_path, expression, intensity = "1", out;
  double rate = 120;
  synth::PatchOptions po;
  auto& app = cli.app();
  app.add_option("--phones", phones_path, "phones with times: TextGrid, or 'start end label' lines")
      ->required();
  app.add_option("--tier", tier, "TextGrid tier")->capture_default_str();
  app.add_option("--phoneset", phoneset, "phone set of the labels")->capture_default_str();
  app.add_option("--coart", coart_path, "coart.json (facemo-learn coart)")->required();
  app.add_option("--visemes", visemes_path, "key-visemes.json (facemo-learn visemes)")->required();
  app.add_option("--expression-space", expr_path, "expression-space.json (facemo-learn expr)");
  app.add_option("--expression", expression, "expression name (needs --expression-space)");
  app.add_option("--intensity", intensity, "0..1, or a file of 'time value' lines")
      ->capture_default_str();
  app.add_option("--rate", rate, "frames per second")->capture_default_str();
  app.add_option("--seed", po.seed, "random seed of the patch sampling")->capture_default_str();
  app.add_option("--patch", po.patch, "patch size, samples")->capture_default_str();
  app.add_option("--boundary", po.boundary, "boundary zone, samples")->capture_default_str();
  app.add_option("--tolerance", po.tolerance, "patch tolerance (relative)")->capture_default_str();
  std::string rbf_path;
  app.add_option("--rbf", rbf_path, "rbf.json (facemo-learn rbf): also write blendshape weights");
  app.add_option("-o,--out", out, "output folder to create")->required();

  return cli.Run(argc, argv, [&] {
    if (!(rate > 0 && rate <= 1000)) throw UsageError("--rate: expected 0 < rate <= 1000");
    if (expression.empty() != expr_path.empty()) {
      throw UsageError("--expression and --expression-space go together");
    }
    if (fs::exists(out) && !fs::is_empty(out)) {
      throw UsageError(out + ": exists and is not empty (nothing is overwritten)");
    }
    const fs::path partial = out + ".partial";
    fs::remove_all(partial);
    fs::create_directories(partial / "plots");
    // A run that fails leaves nothing behind.
    struct Cleanup {
      fs::path dir;
      bool keep = false;
      ~Cleanup() {
        std::error_code ec;
        if (!keep) fs::remove_all(dir, ec);
      }
    } cleanup{partial};
    const auto phones = ReadPhoneFile(phones_path, tier, phoneset);
    const auto coart = learn::CoarticulationModel::Read(coart_path);
    const auto keys = learn::KeyVisemes::Read(visemes_path);
    const double duration = phones.back().end_s;
    const int64_t frames = static_cast<int64_t>(std::floor(duration * rate)) + 1;
    const synth::SpeechResult speech = synth::SynthesizeSpeech(coart, keys, phones, rate, frames);
    Eigen::MatrixXd motion = speech.markers_mm;
    Eigen::MatrixXd curve;
    synth::PatchStats ps;
    std::vector<double> level(static_cast<size_t>(frames), 0.0);
    if (!expression.empty()) {
      const auto space = learn::ExpressionSpace::Read(expr_path);
      level = Intensity(intensity, rate, frames);
      const Eigen::MatrixXd d =
          synth::ExpressionDisplacements(space, expression, keys.markers, frames, po, &ps, &curve);
      for (int64_t f = 0; f < frames; ++f) motion.col(f) += level[f] * d.col(f);
    }
    // synth.c3d: every marker of the key visemes, the rate asked for.
    C3dFile c3d;
    c3d.points.labels = keys.markers;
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
    // weights.csv: one column per blendshape of the RBF model, in [0, 1].
    if (!rbf_path.empty()) {
      const auto rbf = learn::RbfModel::Read(rbf_path);
      const Eigen::MatrixXd w = synth::BlendshapeWeights(rbf, keys.markers, motion);
      std::ostringstream wc;
      wc << "time_s";
      for (const auto& b : rbf.blendshapes) wc << "," << b;
      wc << "\n";
      for (int64_t f = 0; f < frames; ++f) {
        wc << FormatFixed(f / rate, 6);
        for (Eigen::Index b = 0; b < w.rows(); ++b) wc << "," << FormatFixed(w(b, f), 5);
        wc << "\n";
      }
      WriteTextFileAtomically(partial / "weights.csv", wc.str());
    }
    // Plot: lip aperture (UL - LL along the vertical of the head frame) with phone middles.
    const auto ul = std::find(keys.markers.begin(), keys.markers.end(), "UL");
    const auto ll = std::find(keys.markers.begin(), keys.markers.end(), "LL");
    if (ul != keys.markers.end() && ll != keys.markers.end()) {
      const int u = static_cast<int>(ul - keys.markers.begin());
      const int l = static_cast<int>(ll - keys.markers.begin());
      PlotSeries aperture;
      aperture.title = "UL - LL distance (mm)";
      for (int64_t f = 0; f < frames; ++f) {
        aperture.x.push_back(f / rate);
        aperture.y.push_back((motion.block<3, 1>(3 * u, f) - motion.block<3, 1>(3 * l, f)).norm());
      }
      PlotPanel p{"synthesised lip opening" + (expression.empty() ? "" : ", " + expression),
                  "time (s)",
                  "mm",
                  {aperture},
                  false,
                  {}};
      for (const auto& ph : phones) p.vertical_lines.push_back((ph.start_s + ph.end_s) / 2);
      Plot plot;
      plot.panels.push_back(p);
      if (curve.size()) {
        PlotPanel e{"expression curve in the PIEES (patch sampling)",
                    "time (s)",
                    "coordinate",
                    {},
                    false,
                    {}};
        for (Eigen::Index k = 0; k < std::min<Eigen::Index>(3, curve.rows()); ++k) {
          PlotSeries s;
          s.title = "PC" + std::to_string(k + 1);
          for (int64_t f = 0; f < frames; ++f) {
            s.x.push_back(f / rate);
            s.y.push_back(curve(k, f) * level[f]);
          }
          e.series.push_back(s);
        }
        plot.panels.push_back(e);
      }
      try {
        WritePlot(partial / "plots/synth.png", plot);
      } catch (const std::exception& e) {
        LogWarning(FormatErrorChain(e));
      }
    }
    std::ostringstream report;
    report << "# Synthesis report\n\n"
           << phones.size() << " phones from " << phones_path << ", " << FormatFixed(duration, 3)
           << " s, " << frames << " frames at " << rate << " Hz.\n\n"
           << "Neutral speech (Algorithm 1): " << speech.stats.triphones << " triphone models, "
           << speech.stats.diphones << " diphone models, " << speech.stats.cosine
           << " cosine joins where no model was learned.\n";
    if (!speech.missing_visemes.empty()) {
      report << "Phones without a key viseme (the silence shape was used):";
      for (const auto& m : speech.missing_visemes) report << " " << m;
      report << "\n";
    }
    if (!expression.empty()) {
      report << "\nExpression " << expression << " at intensity " << intensity << ": " << ps.patches
             << " patches of " << po.patch << " (boundary " << po.boundary << ", tolerance "
             << po.tolerance << "), the tolerance relaxed " << ps.relaxations << " times (largest "
             << FormatFixed(ps.max_tolerance, 3) << "), seed " << po.seed << ".\n";
    }
    report << "\nFiles: synth.c3d (markers, head frame, mm), curves.csv"
           << (rbf_path.empty() ? ""
                                : ", weights.csv (blendshape weights through " + rbf_path + ")")
           << ", plots/synth.png.\n";
    WriteTextFileAtomically(partial / "report.md", report.str());
    if (fs::exists(out)) fs::remove(out);
    fs::rename(partial, out);
    cleanup.keep = true;
    std::printf("%s\n", out.c_str());
    LogInfo(std::to_string(frames) + " frames; " + std::to_string(speech.stats.triphones) +
            " triphones, " + std::to_string(speech.stats.diphones) + " diphones, " +
            std::to_string(speech.stats.cosine) + " cosine joins");
  });
}
