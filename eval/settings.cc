#include "eval/settings.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/plot.h"
#include "core/take.h"

namespace facemo::eval {
namespace {

namespace fs = std::filesystem;

nlohmann::ordered_json ClassesJson(const Score& s) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [name, e] : s.classes) {
    j[name] = {{"mean_abs_error_mm", e.MeanAbs()},
               {"bias_mm", e.Bias()},
               {"recorded_mean_mm", e.MeanRecorded()},
               {"phones", e.count}};
    if (e.judged) {
      j[name]["closed_share"] = e.ClosedShare();
      j[name]["recorded_closed_share"] = e.RecordedClosedShare();
    }
  }
  return j;
}

nlohmann::ordered_json ScoreJson(const Score& s, const std::vector<std::string>& sensors) {
  nlohmann::ordered_json j = {{"rmse_mm", s.rmse_mm},
                              {"velocity_rmse_mm_s", s.velocity_rmse_mm_s},
                              {"correlation", s.correlation},
                              {"frames", s.frames}};
  nlohmann::ordered_json per = nlohmann::ordered_json::object();
  for (size_t k = 0; k < s.sensor_rmse_mm.size() && k < sensors.size(); ++k)
    per[sensors[k]] = s.sensor_rmse_mm[k];
  j["sensor_rmse_mm"] = per;
  nlohmann::ordered_json worst = nlohmann::ordered_json::array();
  for (const auto& [label, e] : s.worst_phones) worst.push_back({{"phone", label}, {"rmse_mm", e}});
  j["worst_phones"] = worst;
  j["phone_classes"] = ClassesJson(s);
  return j;
}

// Fig. 20 of the paper: one sensor's vertical coordinate and its velocity, recorded against
// each method, on the test take.
void PlotSetting(const SettingResult& r, const fs::path& out, const std::string& sensor, int axis,
                 const std::vector<std::string>& methods) {
  const auto it = std::find(r.sensors.begin(), r.sensors.end(), sensor);
  if (it == r.sensors.end()) return;
  const Eigen::Index row = 3 * (it - r.sensors.begin()) + axis;
  const auto& t = r.test;
  const double t0 = (t.phones.front().start_s + t.phones.front().end_s) / 2;
  const double t1 = (t.phones.back().start_s + t.phones.back().end_s) / 2;
  PlotPanel pos{r.name + ": " + sensor + " (vertical), recorded and " +
                    (methods.size() == 1 ? methods.front() : std::string("synthesised")),
                "time (s)",
                "mm",
                {},
                false,
                {}};
  PlotPanel vel{sensor + " vertical velocity", "time (s)", "mm/s", {}, false, {}};
  auto add = [&](const std::string& title, const Eigen::MatrixXd& m, const std::string& colour,
                 double width) {
    PlotSeries p, v;
    p.title = v.title = title;
    p.color = v.color = colour;
    p.width = v.width = width;
    for (Eigen::Index f = 1; f < m.cols(); ++f) {
      const double time = f / t.rate_hz;
      if (time < t0 || time > t1 || !std::isfinite(m(row, f)) || !std::isfinite(m(row, f - 1)))
        continue;
      p.x.push_back(time), p.y.push_back(m(row, f));
      v.x.push_back(time), v.y.push_back((m(row, f) - m(row, f - 1)) * t.rate_hz);
    }
    pos.series.push_back(p);
    vel.series.push_back(v);
  };
  add("recorded", t.frames, "black", 2.5);
  const char* colours[] = {"#d62728", "#1f77b4", "#2ca02c", "#17becf",
                           "#bcbd22", "#9467bd", "#ff7f0e", "#8c564b"};
  int k = 0;
  for (const std::string& m : EvalMethods()) {
    const auto c = r.curves.find(m);
    const bool wanted = std::find(methods.begin(), methods.end(), m) != methods.end();
    if (c != r.curves.end() && wanted) add(m, c->second, colours[k % 8], 1.5);
    ++k;
  }
  for (const auto& p : t.phones) pos.vertical_lines.push_back((p.start_s + p.end_s) / 2);
  Plot plot;
  plot.panels = {pos, vel};
  try {
    WritePlot(out, plot);
  } catch (const std::exception& e) {
    LogWarning(FormatErrorChain(e));
  }
}

// RMSE against training sentences, one line per method.
void PlotLearningCurve(const std::vector<LearningCurvePoint>& curve, const fs::path& out) {
  PlotPanel panel{"performer: held-out RMSE against training sentences (last " +
                      std::to_string(curve.front().test) + " sentences scored)",
                  "training sentences",
                  "position RMSE (mm)",
                  {},
                  false,
                  {}};
  for (const std::string& m : EvalMethods()) {
    PlotSeries s;
    s.title = m;
    s.style = PlotSeries::Style::kLinesPoints;
    for (const auto& p : curve) s.x.push_back(p.train), s.y.push_back(p.rmse_mm.at(m));
    panel.series.push_back(s);
  }
  Plot plot;
  plot.panels = {panel};
  try {
    WritePlot(out, plot);
  } catch (const std::exception& e) {
    LogWarning(FormatErrorChain(e));
  }
}

std::vector<learn::LipTake> ReadTakes(const std::vector<std::string>& folders,
                                      const std::vector<std::string>& markers) {
  std::vector<learn::LipTake> out;
  for (const auto& f : folders) out.push_back(learn::ReadLipTake(f, markers));
  return out;
}

// The take with its phone labels in ARPAbet (labels the set has no entry for kept): the context
// models back off through ARPAbet's viseme classes, and MOCHA's "breath" is a pause.
learn::LipTake InArpabet(learn::LipTake take, PhoneSet set) {
  for (auto& p : take.phones)
    if (const auto a = ToArpabet(set, p.label)) p.label = *a;
  return take;
}

}  // namespace

const std::vector<std::string>& EvalMethods() {
  static const std::vector<std::string> methods = {
      "learned", "deng2006", "trajectory", "window", "fusion", "linear", "cosine", "dominance"};
  return methods;
}

void EvalOptions::Check() const {
  if (performer.empty() && haskins_normal.empty() && haskins_fast.empty() && xrmb.empty() &&
      mocha.empty() && train.empty() && test.empty())
    throw UsageError("nothing to evaluate: give --performer, the EMA takes, or --train/--test");
  if (haskins_normal.empty() != haskins_fast.empty())
    throw UsageError("--haskins-normal and --haskins-fast go together");
  if (train.empty() != test.empty() || (!train.empty() && markers.empty()))
    throw UsageError("--train, --test and --markers go together");
  if (!performer.empty() && (performer_folds < 2 || performer_folds > 100))
    throw UsageError("--performer-folds: expected 2..100 folds, got " +
                     std::to_string(performer_folds));
  for (int n : learning_curve)
    if (n < 2) throw UsageError("--learning-curve: expected sizes of 2 or more train sentences");
  if (!learning_curve.empty() && learning_curve_test < 1)
    throw UsageError("--learning-curve-test: expected at least 1 held-out sentence");
  if (out.empty()) throw UsageError("-o: expected an output folder");
}

std::vector<learn::LipTake> XrmbRepetitions(const learn::LipTake& take, const std::string& source) {
  std::vector<double> ends;
  for (const auto& p : take.phones)
    if (p.label == "a") ends.push_back(p.end_s);
  if (ends.size() != 9)
    throw Error(source + ": phones.lab: expected nine 'sa' repetitions (nine 'a'), found " +
                std::to_string(ends.size()));
  std::vector<learn::LipTake> reps;
  for (size_t k = 0; k < ends.size(); ++k)
    reps.push_back(Mask(take, k == 0 ? 0.0 : ends[k - 1], k + 1 == ends.size() ? 1e9 : ends[k]));
  return reps;
}

namespace {

Setting MakeSetting(const EvalOptions& o, const std::string& name, const std::string& description,
                    const std::vector<std::string>& sensors, int vertical, int forward,
                    PhoneSet phones) {
  Setting s;
  s.name = name, s.description = description, s.sensors = sensors;
  s.lips = LipFrame::Of(sensors, vertical, forward, phones);
  s.unseen = o.unseen;
  s.contacts = o.contacts;
  s.contact_options.labiodental = s.contact_options.rounding = o.lip_shapes;
  return s;
}

// The performer's neutral takes in --performer-folds folds by sentence. Its head frame after
// normalization: z up, y backwards (docs/performer.md).
Setting PerformerSetting(const EvalOptions& o, const std::vector<learn::LipTake>& takes) {
  const int n = static_cast<int>(takes.size());
  Setting s = MakeSetting(o, "performer", "", learn::DefaultLipMarkers(), 2, 1, PhoneSet::kArpabet);
  const int k = o.performer_folds;
  for (int fold = 0; fold < k; ++fold) {
    Fold f;
    for (int i = 0; i < n; ++i) (i * k / n == fold ? f.test : f.train).push_back(takes[i]);
    s.folds.push_back(std::move(f));
  }
  s.description = std::to_string(n) + " neutral sentences in " + std::to_string(k) +
                  " folds by sentence (each learned on the others); the ten lip markers";
  s.folds_description = std::to_string(k) + " folds by sentence (contiguous blocks of " +
                        std::to_string(n / k) + " to " + std::to_string((n + k - 1) / k) +
                        " sentences)";
  return s;
}

// The learning curve: the last learning_curve_test sentences held out throughout.
std::vector<LearningCurvePoint> LearningCurve(const EvalOptions& o,
                                              const std::vector<learn::LipTake>& takes,
                                              const learn::CoartOptions& options,
                                              Progress& progress) {
  std::vector<LearningCurvePoint> curve;
  for (int size : o.learning_curve) {
    if (size + o.learning_curve_test > static_cast<int>(takes.size())) continue;
    progress.Begin("performer learning curve: " + std::to_string(size) + " sentences", 0);
    Setting c =
        MakeSetting(o, "performer_curve", "", learn::DefaultLipMarkers(), 2, 1, PhoneSet::kArpabet);
    c.folds = {{std::vector<learn::LipTake>(takes.begin(), takes.begin() + size),
                std::vector<learn::LipTake>(takes.end() - o.learning_curve_test, takes.end())}};
    const SettingResult r = EvaluateSetting(c, options);
    LearningCurvePoint p;
    p.train = size, p.test = o.learning_curve_test, p.learned = r.learned;
    for (const auto& m : EvalMethods()) p.rmse_mm[m] = r.scores.at(m).rmse_mm;
    curve.push_back(p);
  }
  return curve;
}

// Haskins F01 in both directions between its normal- and fast-rate takes. Haskins: x forward,
// z up (docs/import.md).
std::vector<Setting> HaskinsSettings(const EvalOptions& o) {
  const std::vector<std::string> sensors = {"UL", "LL", "LCL", "JAW"};
  const auto n = ReadTakes({o.haskins_normal}, sensors).front();
  const auto f = ReadTakes({o.haskins_fast}, sensors).front();
  // One training take: every diphone has one recorded segment, so models of one segment are
  // allowed here (the defaults would use none).
  Setting a =
      MakeSetting(o, "haskins_rate",
                  "Haskins F01: learned at normal rate, scored at fast rate (UL, LL, ML, JAW)",
                  sensors, 2, 0, PhoneSet::kArpabet);
  a.min_diphone = a.min_triphone = 1;
  a.folds = {{{n}, {f}}};
  a.folds_description = "one split: the normal-rate take learned, the fast-rate take scored";
  Setting b = a;
  b.name = "haskins_rate_reverse";
  b.description = "Haskins F01: learned at fast rate, scored at normal rate";
  b.folds = {{{f}, {n}}};
  b.folds_description = "one split: the fast-rate take learned, the normal-rate take scored";
  return {std::move(a), std::move(b)};
}

// XRMB: midsagittal, x forward, y up; its labels "s" and "a" are MOCHA's, read in ARPAbet.
Setting XrmbSetting(const EvalOptions& o) {
  const std::vector<std::string> sensors = {"UL", "LL", "JAW"};
  const auto reps = XrmbRepetitions(ReadTakes({o.xrmb}, sensors).front(), o.xrmb);
  Setting s = MakeSetting(o, "xrmb_sa",
                          "XRMB jw11 tp005: nine 'sa' repetitions, each scored after learning the "
                          "other eight (UL, LL, MNI)",
                          sensors, 1, 0, PhoneSet::kArpabet);
  for (size_t k = 0; k < reps.size(); ++k) {
    Fold f;
    for (size_t i = 0; i < reps.size(); ++i)
      (i == k ? f.test : f.train).push_back(InArpabet(reps[i], PhoneSet::kMocha));
    s.folds.push_back(std::move(f));
  }
  s.folds_description = "leave one repetition out (9 folds)";
  return s;
}

// MOCHA: midsagittal, x forward, y up.
Setting MochaSetting(const EvalOptions& o) {
  const std::vector<std::string> sensors = {"UL", "LL", "JAW"};
  const auto take = InArpabet(ReadTakes({o.mocha}, sensors).front(), PhoneSet::kMocha);
  const double mid = take.phones[take.phones.size() / 2].start_s;
  const auto first = Slice(take, 0, mid), second = Slice(take, mid, 1e9);
  Setting s =
      MakeSetting(o, "mocha", "MOCHA fsew0_001, cross-validated over its two halves (UL, LL, LI)",
                  sensors, 1, 0, PhoneSet::kArpabet);
  s.min_diphone = s.min_triphone = 1;
  s.folds = {{{first}, {second}}, {{second}, {first}}};
  s.folds_description =
      "two folds by time (first half learned / second scored, and the reverse); one sentence "
      "shares few diphones between its halves, so deng2006 mostly falls back to cosine joins";
  return s;
}

}  // namespace

EvalSummary RunEval(const EvalOptions& o, Progress& progress) {
  o.Check();
  EvalSummary summary;
  learn::CoartOptions options;
  auto run = [&](Setting s, const std::string& plot) {
    progress.Begin("evaluating " + s.name + " (" + std::to_string(s.folds.size()) + " folds)", 0);
    summary.settings.push_back(EvaluateSetting(s, options));
    summary.plot_sensor[s.name] = plot;
  };
  if (!o.performer.empty()) {
    std::vector<std::string> folders;
    for (const auto& f : ListTakeFolders(o.performer)) folders.push_back(f.string());
    if (static_cast<int>(folders.size()) < o.performer_folds)
      throw UsageError("--performer: " + std::to_string(folders.size()) +
                       " takes, fewer than --performer-folds " + std::to_string(o.performer_folds));
    const auto takes = ReadTakes(folders, learn::DefaultLipMarkers());
    run(PerformerSetting(o, takes), "LL");
    summary.learning_curve = LearningCurve(o, takes, options, progress);
  }
  if (!o.haskins_normal.empty() && !o.haskins_fast.empty()) {
    for (auto& s : HaskinsSettings(o)) run(std::move(s), "LL");
  }
  if (!o.xrmb.empty()) run(XrmbSetting(o), "LL");
  if (!o.mocha.empty()) run(MochaSetting(o), "LL");
  if (!o.train.empty()) {
    auto tr = ReadTakes(o.train, o.markers);  // train first: its errors first
    auto te = ReadTakes(o.test, o.markers);
    Setting s = MakeSetting(o, "custom", "your setting", o.markers, 2, 1, PhoneSet::kArpabet);
    s.folds = {{std::move(tr), std::move(te)}};
    s.folds_description = "one split: --train learned, --test scored";
    run(std::move(s), o.markers.front());
  }
  progress.End();
  return summary;
}

namespace {

// One setting's entry of summary.json (docs/formats/eval-summary.md).
nlohmann::ordered_json SettingJson(const SettingResult& r) {
  nlohmann::ordered_json s;
  for (const std::string& m : EvalMethods()) s[m] = ScoreJson(r.scores.at(m), r.sensors);
  s["description"] = r.description;
  s["folds"] = r.folds;
  nlohmann::ordered_json rmse = nlohmann::ordered_json::object(), velocity = rmse, score = rmse;
  for (const auto& [m, e] : r.selection)
    rmse[m] = e.rmse_mm, velocity[m] = e.velocity_rmse_mm_s, score[m] = e.score_mm;
  s["learned_model"] = {
      {"method", r.learned}, {"per_fold", r.learned_per_fold},    {"folds", r.selection_folds},
      {"cv_rmse_mm", rmse},  {"cv_velocity_rmse_mm_s", velocity}, {"cv_score_mm", score}};
  // learned / each other method over the paired test units, with a bootstrap 95 % interval.
  auto ratios_of = [](const std::map<std::string, std::vector<std::pair<double, double>>>& u) {
    nlohmann::ordered_json ratios = nlohmann::ordered_json::object();
    for (const char* base :
         {"linear", "cosine", "dominance", "deng2006", "trajectory", "window", "fusion"}) {
      if (!u.count("learned") || !u.count(base)) continue;
      const RatioInterval ri = BootstrapRmseRatio(u.at("learned"), u.at(base));
      ratios[base] = {{"ratio", ri.ratio}, {"ci95", {ri.low, ri.high}}, {"units", ri.units}};
    }
    return ratios;
  };
  s["learned_ratio"] = ratios_of(r.units);
  if (r.scores.count(kSameWords)) {
    // The reference where the train takes say the test's words (eval/same_words.h).
    nlohmann::ordered_json same = ScoreJson(r.scores.at(kSameWords), r.sensors);
    same["description"] =
        "the train takes that say the same words, time-warped onto the test's phone "
        "boundaries and averaged: the error the speaker's own variation leaves";
    for (const char* m : {"learned", "dominance"}) {
      const RatioInterval ri = BootstrapRmseRatio(r.units.at(m), r.units.at(kSameWords));
      same[std::string(m) + "_ratio"] = {
          {"ratio", ri.ratio}, {"ci95", {ri.low, ri.high}}, {"units", ri.units}};
    }
    s[kSameWords] = same;
  }
  nlohmann::ordered_json units = {{"names", r.unit_names}};
  for (const std::string& m : EvalMethods()) {
    std::vector<double> e;
    for (const auto& [sq, n] : r.units.at(m)) e.push_back(n > 0 ? std::sqrt(sq / n) : NAN);
    units[m] = e;
  }
  s["unit_rmse_mm"] = units;
  nlohmann::ordered_json predicted = nlohmann::ordered_json::object();
  for (const std::string& m : EvalMethods()) {
    const Score& sc = r.predicted.at(m);
    predicted[m] = {{"rmse_mm", sc.rmse_mm},
                    {"velocity_rmse_mm_s", sc.velocity_rmse_mm_s},
                    {"correlation", sc.correlation},
                    {"phone_classes", ClassesJson(sc)}};
  }
  predicted["learned_ratio"] = ratios_of(r.predicted_units);
  s["predicted_durations"] = predicted;
  s["learned_joins"] = {{"triphones", r.learned_stats.triphones},
                        {"diphones", r.learned_stats.diphones},
                        {"cosine", r.learned_stats.cosine}};
  nlohmann::ordered_json alpha = nlohmann::ordered_json::object();
  for (const auto& [k, v] : r.dominance.alpha) alpha[k] = v;
  s["dominance_fit"] = {{"theta", r.dominance.theta}, {"c", r.dominance.c}, {"alpha", alpha}};
  s["notes"] = r.notes;
  return s;
}

// One setting's section of report.md, with its plots (written into dir/plots).
void SettingMarkdown(const SettingResult& r, const fs::path& dir,
                     const std::map<std::string, std::string>& plot_sensor,
                     std::ostringstream& md) {
  md << "## " << r.name << "\n\n"
     << r.description << ".\n\n"
     << "| method | RMSE mm | velocity RMSE mm/s | correlation | worst phones "
        "|\n|---|---|---|---|---|\n";
  for (const std::string& m : EvalMethods()) {
    const Score& sc = r.scores.at(m);
    md << "| " << m << " | " << FormatFixed(sc.rmse_mm, 3) << " | "
       << FormatFixed(sc.velocity_rmse_mm_s, 1) << " | " << FormatFixed(sc.correlation, 3) << " | ";
    for (size_t k = 0; k < std::min<size_t>(3, sc.worst_phones.size()); ++k)
      md << (k ? ", " : "") << sc.worst_phones[k].first << " "
         << FormatFixed(sc.worst_phones[k].second, 2);
    md << " |\n";
  }
  if (r.scores.count(kSameWords)) {
    const Score& sc = r.scores.at(kSameWords);
    md << "| *same words (reference)* | " << FormatFixed(sc.rmse_mm, 3) << " | "
       << FormatFixed(sc.velocity_rmse_mm_s, 1) << " | " << FormatFixed(sc.correlation, 3)
       << " | |\n\n*Same words*: the train takes that say the test's words, time-warped onto "
          "its phone boundaries and averaged; no model, so its error is what the speaker's own "
          "variation between renditions leaves to every phone-driven method.\n";
  }
  md << "\nFolds: " << r.folds << ".\n";
  md << "\nlearned = " << r.learned << ", chosen by cross-validation on the train takes only ("
     << r.selection_folds << "; held-out score, learn/coart_select.h";
  for (const auto& [m, e] : r.selection) md << " " << m << " " << FormatFixed(e.score_mm, 3);
  md << " mm). deng2006 joins on the test phones: " << r.learned_stats.triphones << " triphones, "
     << r.learned_stats.diphones << " diphones, " << r.learned_stats.cosine
     << " cosine. Dominance fit: theta " << FormatFixed(r.dominance.theta, 1) << ", c "
     << FormatFixed(r.dominance.c, 2) << ".\n";
  // Ratios with intervals, natural and predicted durations.
  md << "\n\n| learned / | natural durations | predicted durations |\n|---|---|---|\n";
  for (const char* base :
       {"dominance", "linear", "cosine", "deng2006", "trajectory", "window", "fusion"}) {
    auto cell = [&](const std::map<std::string, std::vector<std::pair<double, double>>>& u) {
      if (!u.count("learned") || !u.count(base)) return std::string("-");
      const RatioInterval ri = BootstrapRmseRatio(u.at("learned"), u.at(base));
      return FormatFixed(ri.ratio, 3) + " [" + FormatFixed(ri.low, 3) + ", " +
             FormatFixed(ri.high, 3) + "] over " + std::to_string(ri.units);
    };
    md << "| " << base << " | " << cell(r.units) << " | " << cell(r.predicted_units) << " |\n";
  }
  // Errors by phone class.
  md << "\n| method | RMSE, predicted durations mm |";
  for (const auto& c : PhoneClassNames()) md << " " << c << " mm |";
  md << "\n|---|---|";
  for (size_t k = 0; k < PhoneClassNames().size(); ++k) md << "---|";
  md << "\n";
  for (const std::string& m : EvalMethods()) {
    md << "| " << m << " | " << FormatFixed(r.predicted.at(m).rmse_mm, 3) << " |";
    const Score& sc = r.scores.at(m);
    for (const auto& c : PhoneClassNames()) {
      const auto it = sc.classes.find(c);
      md << " "
         << (it == sc.classes.end()
                 ? std::string("-")
                 : FormatFixed(it->second.MeanAbs(), 2) + " (bias " +
                       FormatFixed(it->second.Bias(), 2) + ", n " +
                       std::to_string(it->second.count) +
                       (it->second.judged
                            ? ", closed " + FormatFixed(100 * it->second.ClosedShare(), 0) + " %"
                            : std::string()) +
                       ")")
         << " |";
    }
    md << "\n";
  }
  md << "\nPhone classes: the mean absolute error (natural durations) of lip aperture at the "
        "middles of P B M and of open vowels, of lip protrusion at UW W, of mouth width at IY, "
        "of the lower lip's height at F V; "
        "bias = synthesised - recorded; closed: the P B M middles whose aperture is no wider "
        "than the train takes' 95th percentile there (the recorded test takes: ";
  if (const auto it = r.scores.begin()->second.classes.find("bilabial_aperture");
      it != r.scores.begin()->second.classes.end() && it->second.judged)
    md << FormatFixed(100 * it->second.RecordedClosedShare(), 0) << " %";
  else
    md << "-";
  md << ").\n";
  for (const auto& n : r.notes) md << "\n- " << n;
  const std::string png = "plots/" + r.name + ".png";
  if (!r.test.phones.empty()) {
    const int axis = r.lips.vertical_axis;
    PlotSetting(r, dir / png, plot_sensor.at(r.name), axis, EvalMethods());
    if (fs::exists(dir / png)) md << "\n\n![" << r.name << "](" << png << ")\n";
    md << "\nEach method alone:";
    for (const std::string& m : EvalMethods()) {
      const std::string one = "plots/" + r.name + "_" + m + ".png";
      PlotSetting(r, dir / one, plot_sensor.at(r.name), axis, {m});
      if (fs::exists(dir / one)) md << " [" << m << "](" << one << ")";
    }
    md << "\n";
  }
  md << "\n\n";
}

// The performer learning curve: its table in report.md, its plot; returns its summary.json entry.
nlohmann::ordered_json LearningCurve(const std::vector<LearningCurvePoint>& points,
                                     const fs::path& dir, std::ostringstream& md) {
  nlohmann::ordered_json curve = nlohmann::ordered_json::array();
  md << "## performer learning curve\n\n| train sentences | learned model |";
  for (const auto& m : EvalMethods()) md << " " << m << " |";
  md << "\n|---|---|";
  for (size_t k = 0; k < EvalMethods().size(); ++k) md << "---|";
  md << "\n";
  for (const auto& p : points) {
    nlohmann::ordered_json rm = nlohmann::ordered_json::object();
    md << "| " << p.train << " | " << p.learned << " |";
    for (const auto& m : EvalMethods()) {
      rm[m] = p.rmse_mm.at(m);
      md << " " << FormatFixed(p.rmse_mm.at(m), 3) << " |";
    }
    md << "\n";
    curve.push_back({{"train_sentences", p.train},
                     {"test_sentences", p.test},
                     {"learned_model", p.learned},
                     {"rmse_mm", rm}});
  }
  PlotLearningCurve(points, dir / "plots/learning_curve.png");
  if (fs::exists(dir / "plots/learning_curve.png"))
    md << "\n![learning curve](plots/learning_curve.png)\n";
  return curve;
}

}  // namespace

void WriteEvalOutputs(const EvalSummary& summary_in, const fs::path& out) {
  const fs::path& dir = out;
  fs::create_directories(dir / "plots");
  nlohmann::ordered_json summary;
  summary["format"] = "facemo-eval-summary";
  summary["version"] = 1;
  nlohmann::ordered_json settings = nlohmann::ordered_json::object();
  std::ostringstream md;
  md << "# Evaluation\n\nPosition RMSE is the root mean square of the Euclidean distance per "
        "sensor and frame, from the first to the last phone middle of the test take; every "
        "method uses the same key shapes (mean of the train takes' phone-middle frames per "
        "phone label) and the test take's phone timing.\n\n";
  for (const auto& r : summary_in.settings) {
    settings[r.name] = SettingJson(r);
    SettingMarkdown(r, dir, summary_in.plot_sensor, md);
  }
  summary["settings"] = settings;
  if (!summary_in.learning_curve.empty())
    summary["learning_curve"] = LearningCurve(summary_in.learning_curve, dir, md);
  WriteTextFileAtomically(dir / "summary.json", summary.dump(2) + "\n");
  WriteTextFileAtomically(dir / "report.md", md.str());
}

}  // namespace facemo::eval
