#include "learn/rom.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/numbers.h"
#include "core/options.h"
#include "core/output_folder.h"
#include "core/take.h"
#include "learn/model_json.h"

namespace facemo::learn {

const std::vector<RomPose>& DefaultRomPoses() {
  using S = std::map<std::string, double>;
  static const std::vector<RomPose> poses = {
      {"neutral", {}, "face at rest, lips together, teeth apart, eyes open"},
      {"jaw_open", S{{"jawOpen", 1}}, "the jaw dropped as far as is comfortable, lips relaxed"},
      {"jaw_left", S{{"jawLeft", 1}}, "the jaw slid to the performer's left, lips closed"},
      {"jaw_right", S{{"jawRight", 1}}, "the jaw slid to the performer's right, lips closed"},
      {"jaw_forward", S{{"jawForward", 1}}, "the jaw pushed forward, lips closed"},
      {"mouth_close", S{{"jawOpen", 1}, {"mouthClose", 1}}, "the jaw dropped, the lips kept shut"},
      {"lower_lip_down", S{{"mouthLowerDownLeft", 1}, {"mouthLowerDownRight", 1}},
       "the lower lip pulled down off the teeth, jaw still"},
      {"upper_lip_up", S{{"mouthUpperUpLeft", 1}, {"mouthUpperUpRight", 1}},
       "the upper lip raised off the teeth, jaw still"},
      {"pucker", S{{"mouthPucker", 1}}, "the lips pushed forward and narrowed, as for a kiss"},
      {"funnel", S{{"mouthFunnel", 1}, {"jawOpen", 0.25}},
       "the lips rounded and open, as for 'oo' in 'who', the jaw a quarter open"},
      {"stretch", S{{"mouthStretchLeft", 1}, {"mouthStretchRight", 1}},
       "the mouth corners pulled straight out, lips closed"},
      {"press", S{{"mouthPressLeft", 1}, {"mouthPressRight", 1}}, "the lips pressed together hard"},
      {"roll_lower", S{{"mouthRollLower", 1}}, "the lower lip rolled in over the teeth"},
      {"roll_upper", S{{"mouthRollUpper", 1}}, "the upper lip rolled in under the teeth"},
      {"smile", S{{"mouthSmileLeft", 1}, {"mouthSmileRight", 1}},
       "a broad closed-mouth smile, the corners up and back"},
      {"frown", S{{"mouthFrownLeft", 1}, {"mouthFrownRight", 1}}, "the mouth corners pulled down"},
      {"dimple", S{{"mouthDimpleLeft", 1}, {"mouthDimpleRight", 1}},
       "the corners tightened back into dimples"},
      {"sneer", S{{"noseSneerLeft", 1}, {"noseSneerRight", 1}},
       "the nose wrinkled, the upper lip lifting at the sides"},
      {"cheek_puff", S{{"cheekPuff", 1}}, "the cheeks blown out, lips shut"},
      {"brow_inner_up", S{{"browInnerUp", 1}}, "the inner brows raised (worry)"},
      {"brow_outer_up", S{{"browOuterUpLeft", 1}, {"browOuterUpRight", 1}},
       "the outer brows raised (surprise)"},
      {"brow_down", S{{"browDownLeft", 1}, {"browDownRight", 1}},
       "the brows lowered and drawn together (anger)"},
      {"cheek_raise", S{{"cheekSquintLeft", 1}, {"cheekSquintRight", 1}},
       "the cheeks raised towards the eyes"},
      {"squint", S{{"eyeSquintLeft", 1}, {"eyeSquintRight", 1}},
       "the lower lids raised, eyes narrowed"},
      {"eyes_wide", S{{"eyeWideLeft", 1}, {"eyeWideRight", 1}}, "the eyes opened wide"},
      {"blink", S{{"eyeBlinkLeft", 1}, {"eyeBlinkRight", 1}}, "both eyes closed"},
  };
  return poses;
}

std::vector<RomPose> ReadRomPoses(const std::filesystem::path& path) {
  return RomPosesFromJson(ReadJsonFile(path), path.string());
}

std::vector<RomPose> RomPosesFromJson(const nlohmann::json& j, const std::string& source) {
  return WithJsonErrors(source, [&] {
    const JsonFields f(j, source);
    if (f.String("format") != "facemo-rom-poses") f.Fail("format", "\"facemo-rom-poses\"");
    f.CheckVersion("facemo-rom-poses", 1);
    std::vector<RomPose> out;
    std::set<std::string> seen;
    const nlohmann::json& poses = f.Array("poses");
    for (size_t i = 0; i < poses.size(); ++i) {
      const JsonFields p(poses[i], source, "poses[" + std::to_string(i) + "].");
      RomPose pose;
      pose.name = p.String("name");
      if (pose.name.empty() || !seen.insert(pose.name).second)
        p.Fail("name", "a pose name used once");
      pose.description = p.String("description", "");
      if (p.Has("shapes")) {
        const JsonFields s = p.Object("shapes");
        for (const auto& [name, w] : s.json().items()) {
          const double v = s.Number(name);
          if (!(v > 0 && v <= 1)) s.Fail(name, "a weight in (0, 1]");
          pose.shapes[name] = v;
        }
      }
      out.push_back(std::move(pose));
    }
    if (!seen.count("neutral")) f.Fail("poses", "a pose named \"neutral\" (the rest)");
    return out;
  });
}

nlohmann::ordered_json RomPosesToJson(const std::vector<RomPose>& poses) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& p : poses) {
    nlohmann::ordered_json shapes = nlohmann::ordered_json::object();
    for (const auto& [name, w] : p.shapes) shapes[name] = w;
    list.push_back({{"name", p.name}, {"shapes", shapes}, {"description", p.description}});
  }
  return {{"format", "facemo-rom-poses"}, {"version", 1}, {"poses", list}};
}

namespace {

constexpr double kMidlineMm = 3.0;  // markers within this of x = 0 are on the midline

// "mouthSmileLeft" -> "mouthSmile" and side 1 (Right: -1); 0 for a shape without a side.
std::pair<std::string, int> SideOf(const std::string& shape) {
  for (const auto& [suffix, side] : {std::pair<std::string, int>{"Left", 1}, {"Right", -1}}) {
    if (shape.size() > suffix.size() &&
        shape.compare(shape.size() - suffix.size(), suffix.size(), suffix) == 0)
      return {shape.substr(0, shape.size() - suffix.size()), side};
  }
  return {shape, 0};
}

// The pose's frames: the middle 60 % of each labelled interval (the hold, without the ramps).
struct PoseFrames {
  std::vector<int64_t> frames;
  int holds = 0;
};

std::map<std::string, PoseFrames> HoldFrames(const MarkerTrajectories& m,
                                             const std::vector<TimedLabel>& labels) {
  std::map<std::string, PoseFrames> out;
  for (const auto& l : labels) {
    const double d = l.end_s - l.start_s;
    const auto first = static_cast<int64_t>(std::ceil((l.start_s + 0.2 * d) * m.rate_hz));
    const auto last = static_cast<int64_t>(std::floor((l.end_s - 0.2 * d) * m.rate_hz));
    PoseFrames& p = out[l.label];
    ++p.holds;
    for (int64_t f = std::max<int64_t>(0, first); f <= std::min(last, m.frame_count - 1); ++f)
      p.frames.push_back(f);
  }
  return out;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Per coordinate the median over the frames of the samples that have a position; the RMS
// distance of the frames from it per marker in *spread.
Eigen::VectorXd HoldMedian(const MarkerTrajectories& m, const std::vector<int64_t>& frames,
                           const std::string& pose, const std::string& source, double* spread) {
  const int n = m.marker_count();
  Eigen::VectorXd out(3 * n);
  double sq = 0;
  int64_t count = 0;
  for (int k = 0; k < n; ++k) {
    std::vector<double> c[3];
    for (int64_t f : frames) {
      if (!SampleHasPosition(m.flags[m.sample_index(f, k)])) continue;
      const Eigen::Vector3f p = m.position(f, k);
      for (int a = 0; a < 3; ++a) c[a].push_back(p(a));
    }
    if (c[0].empty())
      throw Error(source + ": marker " + m.labels[static_cast<size_t>(k)] +
                  " has no sample in the hold of pose " + pose +
                  " (fill the gap with facemo-clean, or record the pose again)");
    for (int a = 0; a < 3; ++a) out(3 * k + a) = Median(c[a]);
    for (size_t i = 0; i < c[0].size(); ++i) {
      sq += std::pow(c[0][i] - out(3 * k), 2) + std::pow(c[1][i] - out(3 * k + 1), 2) +
            std::pow(c[2][i] - out(3 * k + 2), 2);
      ++count;
    }
  }
  *spread = count ? std::sqrt(sq / static_cast<double>(count)) : 0.0;
  return out;
}

// How far the rest shape is from its own mirror image across the plane through the origin normal
// to `axis`: the RMS over markers of the distance from each mirrored marker to the nearest marker.
double MirrorResidual(const Eigen::VectorXd& rest, int axis) {
  const Eigen::Index n = rest.size() / 3;
  double sq = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Vector3d m = rest.segment<3>(3 * k);
    m(axis) = -m(axis);
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < n; ++j) best = std::min(best, (rest.segment<3>(3 * j) - m).norm());
    sq += best * best;
  }
  return std::sqrt(sq / static_cast<double>(std::max<Eigen::Index>(1, n)));
}

double RmsPerMarker(const Eigen::VectorXd& v) {
  return std::sqrt(v.squaredNorm() / static_cast<double>(std::max<Eigen::Index>(1, v.size() / 3)));
}

}  // namespace

Calibration LearnCalibration(const MarkerTrajectories& m, const std::vector<TimedLabel>& labels,
                             const std::vector<RomPose>& table, const std::string& source) {
  std::map<std::string, const RomPose*> by_name;
  for (const auto& p : table) by_name[p.name] = &p;
  const std::map<std::string, PoseFrames> holds = HoldFrames(m, labels);
  for (const auto& [name, pf] : holds) {
    if (!by_name.count(name)) {
      std::string known;
      for (const auto& p : table) known += (known.empty() ? "" : ", ") + p.name;
      throw Error(source + ": pose label '" + name + "' is not a pose of the table (" + known +
                  ")");
    }
    if (pf.frames.empty())
      throw Error(source + ": pose " + name + ": its labelled intervals hold no frame of the take");
  }
  if (!holds.count("neutral"))
    throw Error(source + ": no interval labelled 'neutral' (the rest every pose is measured from)");
  Calibration c;
  c.markers = m.labels;
  const auto n = static_cast<Eigen::Index>(m.labels.size());
  std::vector<std::string> recorded;
  std::map<std::string, Eigen::VectorXd> hold;
  for (const auto& [name, pf] : holds) {
    Calibration::PoseFit fit;
    fit.name = name;
    fit.holds = pf.holds;
    fit.frames = static_cast<int>(pf.frames.size());
    hold[name] = HoldMedian(m, pf.frames, name, source, &fit.hold_spread_mm);
    c.poses.push_back(fit);
    if (name != "neutral") recorded.push_back(name);
  }
  for (const auto& p : table)
    if (!holds.count(p.name)) c.unrecorded.push_back(p.name);
  c.rest_mm = hold["neutral"];
  if (recorded.empty()) throw Error(source + ": only the neutral pose is labelled");
  // Left and right are told apart by the sign of x: the face must be mirror-symmetric across
  // x = 0 of the head frame (facemo-normalize's, with the nose at the origin) rather than across
  // another axis, or the calibration's Left shapes would land on the wrong side or both.
  const double mx = MirrorResidual(c.rest_mm, 0), my = MirrorResidual(c.rest_mm, 1),
               mz = MirrorResidual(c.rest_mm, 2);
  if (mx > std::min(my, mz))
    throw Error(source +
                ": the neutral pose is not mirror-symmetric across x = 0 of the head "
                "frame (mirrored across x its markers are " +
                FormatFixed(mx, 1) + " mm RMS from the nearest marker, across y " +
                FormatFixed(my, 1) + ", across z " + FormatFixed(mz, 1) +
                "): left and right are told by the sign of x; normalize the take onto a "
                "reference whose x axis runs across the face (docs/normalize.md)");
  // Units: a shape, or the left/right pair of a base name that a recorded pose acts together
  // (jawLeft and jawRight, acted apart, stay two units).
  std::set<std::string> paired;
  for (const auto& name : recorded) {
    const auto& shapes = by_name[name]->shapes;
    for (const auto& [shape, w] : shapes) {
      const auto [base, side] = SideOf(shape);
      if (side != 1 || !shapes.count(base + "Right")) continue;
      if (shapes.at(base + "Right") != w)
        throw Error(source + ": pose " + name + " moves " + base + "Left and " + base +
                    "Right by different amounts: facemo calibrates a left/right pair from poses "
                    "that act both sides alike (the columns are split by side)");
      paired.insert(base);
    }
  }
  std::vector<std::string> units;
  for (const auto& name : recorded) {
    for (const auto& [shape, w] : by_name[name]->shapes) {
      const auto [base, side] = SideOf(shape);
      const std::string unit = side && paired.count(base) ? base + "*" : shape;
      if (std::find(units.begin(), units.end(), unit) == units.end()) units.push_back(unit);
    }
  }
  for (const auto& name : recorded) {
    const auto& shapes = by_name[name]->shapes;
    for (const auto& base : paired)
      if (shapes.count(base + "Left") != shapes.count(base + "Right"))
        throw Error(source + ": pose " + name + " moves one side of " + base +
                    "Left/Right, which other poses act together (the columns are split by side)");
  }
  // P C = D over the recorded poses, least squares; every unit must be determined.
  const auto np = static_cast<Eigen::Index>(recorded.size());
  const auto nu = static_cast<Eigen::Index>(units.size());
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(np, nu), d(np, 3 * n);
  for (Eigen::Index i = 0; i < np; ++i) {
    const auto& shapes = by_name[recorded[static_cast<size_t>(i)]]->shapes;
    for (Eigen::Index u = 0; u < nu; ++u) {
      const std::string& unit = units[static_cast<size_t>(u)];
      const std::string shape =
          unit.back() == '*' ? unit.substr(0, unit.size() - 1) + "Left" : unit;
      const auto it = shapes.find(shape);
      if (it != shapes.end()) p(i, u) = it->second;
    }
    d.row(i) = (hold[recorded[static_cast<size_t>(i)]] - c.rest_mm).transpose();
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(p);
  if (qr.rank() < nu)
    throw Error(source +
                ": the recorded poses do not tell their shapes apart (every shape needs a pose "
                "that moves it differently from the others; see the pose table)");
  const Eigen::MatrixXd units_mm = qr.solve(d).transpose();  // 3n x units
  for (auto& fit : c.poses) {
    if (fit.name == "neutral") continue;
    const auto i = std::find(recorded.begin(), recorded.end(), fit.name) - recorded.begin();
    fit.magnitude_mm = RmsPerMarker(d.row(i).transpose());
    fit.residual_mm = RmsPerMarker(d.row(i).transpose() - units_mm * p.row(i).transpose());
  }
  // The columns, a pair split by side.
  std::vector<Eigen::VectorXd> cols;
  for (Eigen::Index u = 0; u < nu; ++u) {
    const std::string& unit = units[static_cast<size_t>(u)];
    if (unit.back() != '*') {
      c.shapes.push_back(unit);
      cols.push_back(units_mm.col(u));
      continue;
    }
    const std::string base = unit.substr(0, unit.size() - 1);
    for (int side : {1, -1}) {
      Eigen::VectorXd col = units_mm.col(u);
      for (Eigen::Index k = 0; k < n; ++k) {
        const double x = c.rest_mm(3 * k);
        const double share = std::abs(x) < kMidlineMm ? 0.5 : (x * side > 0 ? 1.0 : 0.0);
        col.segment<3>(3 * k) *= share;
      }
      c.shapes.push_back(base + (side > 0 ? "Left" : "Right"));
      cols.push_back(col);
    }
  }
  // By name (as the file keeps them).
  std::vector<size_t> order(cols.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t x, size_t y) { return c.shapes[x] < c.shapes[y]; });
  const std::vector<std::string> names = c.shapes;
  c.columns_mm.resize(3 * n, static_cast<Eigen::Index>(cols.size()));
  for (size_t i = 0; i < order.size(); ++i) {
    c.shapes[i] = names[order[i]];
    c.columns_mm.col(static_cast<Eigen::Index>(i)) = cols[order[i]];
  }
  return c;
}

nlohmann::ordered_json Calibration::ToJson() const {
  nlohmann::ordered_json j;
  j["format"] = "facemo-calibration";
  j["version"] = 1;
  j["subject"] = subject;
  j["markers"] = markers;
  j["rest_mm"] = VectorToJson(rest_mm);
  nlohmann::ordered_json columns = nlohmann::ordered_json::object();
  for (size_t s = 0; s < shapes.size(); ++s)
    columns[shapes[s]] = VectorToJson(columns_mm.col(static_cast<Eigen::Index>(s)));
  j["shapes_mm"] = columns;
  nlohmann::ordered_json poses_j = nlohmann::ordered_json::array();
  for (const auto& p : poses)
    poses_j.push_back({{"name", p.name},
                       {"holds", p.holds},
                       {"frames", p.frames},
                       {"magnitude_mm", std::round(p.magnitude_mm * 1000) / 1000},
                       {"residual_mm", std::round(p.residual_mm * 1000) / 1000},
                       {"hold_spread_mm", std::round(p.hold_spread_mm * 1000) / 1000}});
  j["poses"] = poses_j;
  j["unrecorded"] = unrecorded;
  return j;
}

std::string Calibration::Summary() const {
  double worst = 0;
  for (const auto& p : poses) worst = std::max(worst, p.residual_mm);
  return std::to_string(shapes.size()) + " shapes calibrated from " + std::to_string(poses.size()) +
         " poses; the worst pose leaves " + FormatFixed(worst, 2) + " mm RMS unexplained";
}

void Calibration::Write(const std::filesystem::path& path) const {
  WriteTextFileAtomically(path, ToJson().dump(1) + "\n");
}

Calibration Calibration::Read(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

Calibration Calibration::FromJson(const nlohmann::json& j, const std::string& file) {
  return WithJsonErrors(file, [&] {
    const JsonFields f(j, file);
    if (f.String("format") != "facemo-calibration") f.Fail("format", "\"facemo-calibration\"");
    f.CheckVersion("facemo-calibration", 1);
    Calibration c;
    c.subject = f.String("subject", "");
    for (const auto& m : f.Array("markers")) {
      if (!m.is_string()) f.Fail("markers", "an array of marker labels");
      c.markers.push_back(m.get<std::string>());
    }
    if (c.markers.empty()) f.Fail("markers", "at least one marker");
    const auto size = 3 * static_cast<Eigen::Index>(c.markers.size());
    if (!f.Has("rest_mm")) f.Fail("rest_mm", "the neutral pose, 3 numbers per marker");
    c.rest_mm = VectorFromJson(j.at("rest_mm"), file, "rest_mm", size);
    const JsonFields s = f.Object("shapes_mm");
    std::vector<Eigen::VectorXd> cols;
    for (const auto& [name, v] : s.json().items()) {
      c.shapes.push_back(name);
      cols.push_back(VectorFromJson(v, file, "shapes_mm." + name, size));
    }
    if (cols.empty()) f.Fail("shapes_mm", "at least one calibrated shape");
    c.columns_mm.resize(size, static_cast<Eigen::Index>(cols.size()));
    for (size_t i = 0; i < cols.size(); ++i)
      c.columns_mm.col(static_cast<Eigen::Index>(i)) = cols[i];
    if (f.Has("poses")) {
      for (const auto& p : f.Array("poses")) {
        const JsonFields pf(p, file, "poses[].");
        c.poses.push_back({pf.String("name"), static_cast<int>(pf.Integer("holds", 0)),
                           static_cast<int>(pf.Integer("frames", 0)), pf.Number("magnitude_mm", 0),
                           pf.Number("residual_mm", 0), pf.Number("hold_spread_mm", 0)});
      }
    }
    return c;
  });
}

void LearnRomOptions::Check() const {
  if (take.empty()) throw UsageError("take: expected the ROM take folder");
  if (out.empty()) throw UsageError("-o: expected a folder");
}

namespace {

std::string RomCard(const Calibration& c, const std::string& take) {
  std::ostringstream s;
  s << "# ROM calibration of " << (c.subject.empty() ? "the speaker" : c.subject) << "\n\n"
    << "From the range-of-motion take `" << take << "`: each pose's hold (the middle 60 % of "
    << "its labelled interval, median per coordinate) minus the neutral hold, explained by the "
    << "pose table's shapes by least squares (docs/learn.md, \"ROM calibration\"). "
    << c.shapes.size() << " shapes calibrated over " << c.markers.size() << " markers.\n\n"
    << "| pose | holds | frames | displacement (mm RMS per marker) | left unexplained | hold "
       "spread |\n|---|---|---|---|---|---|\n";
  for (const auto& p : c.poses)
    s << "| " << p.name << " | " << p.holds << " | " << p.frames << " | "
      << FormatFixed(p.magnitude_mm, 2) << " | " << FormatFixed(p.residual_mm, 2) << " | "
      << FormatFixed(p.hold_spread_mm, 2) << " |\n";
  s << "\nShapes calibrated: ";
  for (size_t i = 0; i < c.shapes.size(); ++i) s << (i ? ", " : "") << c.shapes[i];
  s << ".\n\nPoses of the table not recorded (their shapes stay at 0 on every head): ";
  for (size_t i = 0; i < c.unrecorded.size(); ++i) s << (i ? ", " : "") << c.unrecorded[i];
  s << (c.unrecorded.empty() ? "none" : "") << ".\n";
  return s.str();
}

}  // namespace

Calibration RunLearnRom(const LearnRomOptions& o, Progress& progress) {
  o.Check();
  OutputFolder folder(o.out);
  progress.Begin("learn the ROM calibration", 0);
  const Take t = ReadTakeFolder(o.take, {.verify_checksums = true, .read_audio = false});
  std::filesystem::path labels = o.poses;
  if (labels.empty()) {
    const auto it = t.attachments.find("poses");
    if (it == t.attachments.end())
      throw Error(o.take.string() +
                  ": take.json lists no \"poses\" file (the ROM's pose labels): give --poses "
                  "FILE with 'start end pose' lines");
    labels = o.take / it->second;
  }
  const std::vector<RomPose> table = o.table.empty() ? DefaultRomPoses() : ReadRomPoses(o.table);
  Calibration c = LearnCalibration(t.markers, ReadLabelFile(labels), table, labels.string());
  c.subject = t.manifest.subject;
  c.Write(folder.partial() / "calibration.json");
  WriteTextFileAtomically(folder.partial() / "rom-card.md", RomCard(c, o.take.filename().string()));
  progress.End();
  folder.Commit();
  return c;
}

}  // namespace facemo::learn
