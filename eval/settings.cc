#include "eval/settings.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/numbers.h"
#include "core/plot.h"
#include "core/take.h"

namespace facemo::eval {
namespace {

namespace fs = std::filesystem;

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
  return j;
}

// Fig. 20 of the paper: one sensor's vertical coordinate and its velocity, recorded against
// each method, on the test take.
void PlotSetting(const SettingResult& r, const fs::path& out, const std::string& sensor, int axis) {
  const auto it = std::find(r.sensors.begin(), r.sensors.end(), sensor);
  if (it == r.sensors.end()) return;
  const Eigen::Index row = 3 * (it - r.sensors.begin()) + axis;
  const auto& t = r.test;
  const double t0 = (t.phones.front().start_s + t.phones.front().end_s) / 2;
  const double t1 = (t.phones.back().start_s + t.phones.back().end_s) / 2;
  PlotPanel pos{r.name + ": " + sensor + " (vertical), recorded and synthesised",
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
  const char* colours[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  int k = 0;
  for (const std::string& m : EvalMethods()) {
    const auto c = r.curves.find(m);
    if (c != r.curves.end()) add(m, c->second, colours[k % 6], 1.5);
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

std::vector<learn::LipTake> ReadTakes(const std::vector<std::string>& folders,
                                      const std::vector<std::string>& markers) {
  std::vector<learn::LipTake> out;
  for (const auto& f : folders) out.push_back(learn::ReadLipTake(f, markers));
  return out;
}

}  // namespace

const std::vector<std::string>& EvalMethods() {
  static const std::vector<std::string> methods = {"learned", "deng2006", "trajectory",
                                                   "linear",  "cosine",   "dominance"};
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
  if (!performer.empty() && performer_test < 1)
    throw UsageError("--performer-test: expected at least 1 held-out take");
  if (out.empty()) throw UsageError("-o: expected an output folder");
}

EvalSummary RunEval(const EvalOptions& o, Progress& progress) {
  o.Check();
  EvalSummary summary;
  std::vector<SettingResult>& results = summary.settings;
  std::map<std::string, std::string>& plot_of = summary.plot_sensor;
  const UnseenPolicy policy = o.unseen;
  learn::CoartOptions options;
  auto run = [&](const std::string& name, const std::string& description,
                 std::vector<learn::LipTake> tr, std::vector<learn::LipTake> te,
                 const std::vector<std::string>& sensors, int min_di, int min_tri,
                 const std::string& plot) {
    progress.Begin("evaluating " + name, 0);
    SettingResult r = Evaluate(name, tr, te, options, min_di, min_tri, policy);
    r.description = description;
    r.sensors = sensors;
    results.push_back(std::move(r));
    plot_of[name] = plot;
  };
  if (!o.performer.empty()) {
    const auto lips = learn::DefaultLipMarkers();
    std::vector<std::string> folders;
    for (const auto& f : ListTakeFolders(o.performer)) folders.push_back(f.string());
    if (static_cast<int>(folders.size()) <= o.performer_test)
      throw UsageError("--performer: needs more than --performer-test takes");
    auto takes = ReadTakes(folders, lips);
    std::vector<learn::LipTake> te(takes.end() - o.performer_test, takes.end());
    takes.resize(takes.size() - static_cast<size_t>(o.performer_test));
    run("performer",
        std::to_string(takes.size()) + " neutral sentences learned, " +
            std::to_string(o.performer_test) + " held out; the ten lip markers",
        takes, te, lips, 2, 3, "LL");
  }
  if (!o.haskins_normal.empty() && !o.haskins_fast.empty()) {
    const std::vector<std::string> s = {"UL", "LL", "LCL", "JAW"};
    const auto n = ReadTakes({o.haskins_normal}, s), f = ReadTakes({o.haskins_fast}, s);
    // One training take: every diphone has one recorded segment, so models of one segment are
    // allowed here (the defaults would use none).
    run("haskins_rate",
        "Haskins F01: learned at normal rate, scored at fast rate (UL, LL, ML, JAW)", n, f, s, 1, 1,
        "LL");
    run("haskins_rate_reverse", "Haskins F01: learned at fast rate, scored at normal rate", f, n, s,
        1, 1, "LL");
  }
  if (!o.xrmb.empty()) {
    const std::vector<std::string> s = {"UL", "LL", "JAW"};
    const auto take = ReadTakes({o.xrmb}, s).front();
    // Repetitions 1-5 train, 6-9 test: the split is at the end of the fifth "a".
    int a_count = 0;
    double split = 0;
    for (const auto& p : take.phones)
      if (p.label == "a" && ++a_count == 5) split = p.end_s;
    if (split == 0) throw Error(o.xrmb + ": expected nine 'sa' repetitions in phones.lab");
    run("xrmb_sa", "XRMB jw11 tp005: 'sa' repetitions 1-5 learned, 6-9 scored (UL, LL, MNI)",
        {Slice(take, 0, split)}, {Slice(take, split, 1e9)}, s, 2, 3, "LL");
  }
  if (!o.mocha.empty()) {
    const std::vector<std::string> s = {"UL", "LL", "JAW"};
    const auto take = ReadTakes({o.mocha}, s).front();
    // Two folds by time: each half learned, the other scored.
    const auto& ph = take.phones;
    const double mid = (ph[ph.size() / 2].start_s);
    SettingResult a =
        Evaluate("mocha", {Slice(take, 0, mid)}, {Slice(take, mid, 1e9)}, options, 1, 1, policy);
    SettingResult b =
        Evaluate("mocha", {Slice(take, mid, 1e9)}, {Slice(take, 0, mid)}, options, 1, 1, policy);
    // Pool the two folds.
    for (auto& [m, s1] : a.scores) {
      const Score& s2 = b.scores[m];
      const double n1 = s1.frames, n2 = s2.frames;
      s1.rmse_mm =
          std::sqrt((s1.rmse_mm * s1.rmse_mm * n1 + s2.rmse_mm * s2.rmse_mm * n2) / (n1 + n2));
      s1.velocity_rmse_mm_s = std::sqrt((s1.velocity_rmse_mm_s * s1.velocity_rmse_mm_s * n1 +
                                         s2.velocity_rmse_mm_s * s2.velocity_rmse_mm_s * n2) /
                                        (n1 + n2));
      s1.correlation = (s1.correlation * n1 + s2.correlation * n2) / (n1 + n2);
      for (size_t k = 0; k < s1.sensor_rmse_mm.size() && k < s2.sensor_rmse_mm.size(); ++k)
        s1.sensor_rmse_mm[k] = std::sqrt((s1.sensor_rmse_mm[k] * s1.sensor_rmse_mm[k] * n1 +
                                          s2.sensor_rmse_mm[k] * s2.sensor_rmse_mm[k] * n2) /
                                         (n1 + n2));
      s1.frames += s2.frames;
    }
    a.learned_stats.diphones += b.learned_stats.diphones;
    a.learned_stats.triphones += b.learned_stats.triphones;
    a.learned_stats.cosine += b.learned_stats.cosine;
    a.notes.insert(a.notes.end(), b.notes.begin(), b.notes.end());
    if (a.learned != b.learned)
      a.notes.push_back(
          "the learned model chosen on each half's training data differs: " + a.learned +
          " (first half scored second) and " + b.learned + " (the reverse); 'learned' pools both");
    for (const auto& [m, u] : b.units) a.units[m].insert(a.units[m].end(), u.begin(), u.end());
    for (const auto& [m, e] : b.selection_rmse_mm) {
      const double ea = a.selection_rmse_mm[m];
      a.selection_rmse_mm[m] = std::sqrt((ea * ea + e * e) / 2);
    }
    a.notes.push_back(
        "two folds by time (first half learned / second scored, and the reverse); "
        "one sentence shares few diphones between its halves, so the learned model "
        "mostly falls back to cosine joins");
    a.description = "MOCHA fsew0_001, cross-validated over its two halves (UL, LL, LI)";
    a.sensors = s;
    results.push_back(std::move(a));
    plot_of["mocha"] = "LL";
  }
  if (!o.train.empty()) {
    auto tr = ReadTakes(o.train, o.markers);  // train first: its errors first
    auto te = ReadTakes(o.test, o.markers);
    run("custom", "your setting", std::move(tr), std::move(te), o.markers, 2, 3, o.markers.front());
  }
  progress.End();
  return summary;
}

void WriteEvalOutputs(const EvalSummary& summary_in, const fs::path& out) {
  const fs::path& dir = out;
  const auto& results = summary_in.settings;
  const auto& plot_of = summary_in.plot_sensor;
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
  for (const auto& r : results) {
    nlohmann::ordered_json s;
    for (const std::string& m : EvalMethods()) s[m] = ScoreJson(r.scores.at(m), r.sensors);
    s["description"] = r.description;
    nlohmann::ordered_json sel = nlohmann::ordered_json::object();
    for (const auto& [m, e] : r.selection_rmse_mm) sel[m] = e;
    s["learned_model"] = {{"method", r.learned}, {"folds", r.selection_folds}, {"cv_rmse_mm", sel}};
    // learned / each baseline over the paired test units, with a bootstrap 95 % interval.
    nlohmann::ordered_json ratios = nlohmann::ordered_json::object();
    for (const char* base : {"linear", "cosine", "dominance", "deng2006"}) {
      if (!r.units.count("learned") || !r.units.count(base)) continue;
      const RatioInterval ri = BootstrapRmseRatio(r.units.at("learned"), r.units.at(base));
      ratios[base] = {{"ratio", ri.ratio}, {"ci95", {ri.low, ri.high}}, {"units", ri.units}};
    }
    s["learned_ratio"] = ratios;
    s["learned_joins"] = {{"triphones", r.learned_stats.triphones},
                          {"diphones", r.learned_stats.diphones},
                          {"cosine", r.learned_stats.cosine}};
    nlohmann::ordered_json alpha = nlohmann::ordered_json::object();
    for (const auto& [k, v] : r.dominance.alpha) alpha[k] = v;
    s["dominance_fit"] = {{"theta", r.dominance.theta}, {"c", r.dominance.c}, {"alpha", alpha}};
    s["notes"] = r.notes;
    settings[r.name] = s;
    md << "## " << r.name << "\n\n"
       << r.description << ".\n\n"
       << "| method | RMSE mm | velocity RMSE mm/s | correlation | worst phones "
          "|\n|---|---|---|---|---|\n";
    for (const std::string& m : EvalMethods()) {
      const Score& sc = r.scores.at(m);
      md << "| " << m << " | " << FormatFixed(sc.rmse_mm, 3) << " | "
         << FormatFixed(sc.velocity_rmse_mm_s, 1) << " | " << FormatFixed(sc.correlation, 3)
         << " | ";
      for (size_t k = 0; k < std::min<size_t>(3, sc.worst_phones.size()); ++k)
        md << (k ? ", " : "") << sc.worst_phones[k].first << " "
           << FormatFixed(sc.worst_phones[k].second, 2);
      md << " |\n";
    }
    md << "\nlearned = " << r.learned << ", chosen by cross-validation on the train takes only ("
       << r.selection_folds << "; held-out RMSE";
    for (const auto& [m, e] : r.selection_rmse_mm) md << " " << m << " " << FormatFixed(e, 3);
    md << " mm). deng2006 joins on the test phones: " << r.learned_stats.triphones << " triphones, "
       << r.learned_stats.diphones << " diphones, " << r.learned_stats.cosine
       << " cosine. Dominance fit: theta " << FormatFixed(r.dominance.theta, 1) << ", c "
       << FormatFixed(r.dominance.c, 2) << ".\n";
    for (const auto& n : r.notes) md << "\n- " << n;
    const std::string png = "plots/" + r.name + ".png";
    if (r.name != "mocha" || !r.test.phones.empty()) {
      PlotSetting(r, dir / png, plot_of.at(r.name), r.name.rfind("haskins", 0) == 0 ? 2 : 1);
      if (fs::exists(dir / png)) md << "\n\n![" << r.name << "](" << png << ")\n";
    }
    md << "\n\n";
  }
  summary["settings"] = settings;
  WriteTextFileAtomically(dir / "summary.json", summary.dump(2) + "\n");
  WriteTextFileAtomically(dir / "report.md", md.str());
}

}  // namespace facemo::eval
