#include "learn/key_visemes.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/phonesets.h"

namespace facemo::learn {

const KeyViseme* KeyVisemes::ForPhone(const std::string& phone) const {
  const std::string cls = table.ClassOf(phone);
  auto it = visemes.find(cls);
  return it == visemes.end() ? nullptr : &it->second;
}

KeyVisemes ExtractKeyVisemes(const std::vector<FaceTake>& takes, const VisemeTable& table) {
  if (takes.empty()) throw Error("key visemes: no neutral takes");
  KeyVisemes kv;
  kv.markers = takes.front().markers;
  kv.table = table;
  struct Sample {
    const FaceTake* take;
    int64_t frame;
  };
  std::map<std::string, std::vector<Sample>> by_class;
  std::map<std::string, std::vector<std::string>> phones_seen;
  kv.neutral_mean_mm = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(3 * kv.markers.size()));
  int64_t valid_frames = 0;
  for (const auto& t : takes) {
    for (Eigen::Index f = 0; f < t.frames.cols(); ++f) {
      if (t.valid[static_cast<size_t>(f)] && t.markers == kv.markers) {
        kv.neutral_mean_mm += t.frames.col(f);
        ++valid_frames;
      }
    }
  }
  if (valid_frames == 0) throw Error("key visemes: no neutral frame has every marker");
  kv.neutral_mean_mm /= static_cast<double>(valid_frames);
  for (const auto& t : takes) {
    if (t.markers != kv.markers) throw Error(t.name + ": its markers differ from the first take's");
    for (const auto& p : t.phones) {
      const std::string cls = table.ClassOf(p.label);
      if (cls.empty()) continue;
      // The recorded frame nearest the phone's middle (a key shape is a real pose).
      const int64_t f = std::llround((p.start_s + p.end_s) / 2 * t.rate_hz);
      if (f < 0 || f >= t.frames.cols() || !t.valid[static_cast<size_t>(f)]) continue;
      by_class[cls].push_back({&t, f});
      auto& seen = phones_seen[cls];
      if (std::find(seen.begin(), seen.end(), p.label) == seen.end()) seen.push_back(p.label);
    }
  }
  for (const auto& cls : table.classes) {
    auto it = by_class.find(cls);
    if (it == by_class.end()) {
      kv.unseen.push_back(cls);
      continue;
    }
    KeyViseme v;
    v.phones = phones_seen[cls];
    v.samples = static_cast<int>(it->second.size());
    v.mean_mm = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(3 * kv.markers.size()));
    for (const auto& s : it->second) v.mean_mm += s.take->frames.col(s.frame);
    v.mean_mm /= v.samples;
    double best = 1e300, sq = 0;
    for (const auto& s : it->second) {
      const double d = (s.take->frames.col(s.frame) - v.mean_mm).squaredNorm();
      sq += d;
      if (d < best) best = d, v.medoid_take = s.take->name, v.medoid_frame = s.frame;
    }
    v.spread_mm = std::sqrt(sq / (v.samples * static_cast<double>(kv.markers.size())));
    kv.visemes[cls] = std::move(v);
  }
  // Durations: pauses inside a sentence are "sil"; the leading and trailing silences of a take
  // are how long the recording ran, not speech timing, and are left out.
  std::map<std::string, std::vector<double>> durations;
  for (const auto& t : takes) {
    for (size_t i = 0; i < t.phones.size(); ++i) {
      const auto& p = t.phones[i];
      const bool sil = IsPauseLabel(p.label);
      if (sil && (i == 0 || i + 1 == t.phones.size())) continue;
      durations[sil ? "sil" : p.label].push_back(p.end_s - p.start_s);
    }
  }
  for (const auto& [phone, d] : durations) {
    KeyVisemes::Duration s;
    s.count = static_cast<int>(d.size());
    for (double x : d) s.mean_s += x / s.count;
    for (double x : d) s.sd_s += (x - s.mean_s) * (x - s.mean_s) / s.count;
    s.sd_s = std::sqrt(s.sd_s);
    kv.durations[phone] = s;
  }
  return kv;
}

void KeyVisemes::Write(const std::filesystem::path& path) const {
  nlohmann::ordered_json j;
  j["format"] = "facemo-key-visemes";
  j["version"] = 1;
  j["markers"] = markers;
  j["table"] = FormatVisemeTable(table);
  j["neutral_mean_mm"] =
      std::vector<double>(neutral_mean_mm.data(), neutral_mean_mm.data() + neutral_mean_mm.size());
  nlohmann::ordered_json v = nlohmann::ordered_json::object();
  for (const auto& [cls, k] : visemes) {
    v[cls] = {
        {"phones", k.phones},
        {"samples", k.samples},
        {"mean_mm", std::vector<double>(k.mean_mm.data(), k.mean_mm.data() + k.mean_mm.size())},
        {"medoid", {{"take", k.medoid_take}, {"frame_index", k.medoid_frame}}},
        {"spread_mm", k.spread_mm}};
  }
  j["visemes"] = v;
  j["unseen"] = unseen;
  nlohmann::ordered_json dur = nlohmann::ordered_json::object();
  for (const auto& [phone, d] : durations)
    dur[phone] = {{"mean_s", d.mean_s}, {"sd_s", d.sd_s}, {"count", d.count}};
  j["durations"] = dur;
  WriteTextFileAtomically(path, j.dump(1) + "\n");
}

KeyVisemes KeyVisemes::Read(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

KeyVisemes KeyVisemes::FromJson(const nlohmann::json& j, const std::string& source) {
  const std::filesystem::path path = source;
  return WithJsonErrors(path, [&] {
    JsonFields f(j, path.string());
    f.CheckVersion("facemo-key-visemes", 1);
    KeyVisemes kv;
    for (const auto& m : f.Array("markers")) kv.markers.push_back(m.get<std::string>());
    kv.table = ParseVisemeTable(f.String("table"), path.string() + ": table");
    const size_t d = 3 * kv.markers.size();
    const auto neutral = f.Array("neutral_mean_mm").get<std::vector<double>>();
    if (neutral.size() != d) {
      ThrowFieldError(path.string(), "neutral_mean_mm", std::to_string(d) + " numbers",
                      std::to_string(neutral.size()));
    }
    kv.neutral_mean_mm =
        Eigen::Map<const Eigen::VectorXd>(neutral.data(), static_cast<Eigen::Index>(d));
    if (!kv.neutral_mean_mm.allFinite()) {
      ThrowFieldError(path.string(), "neutral_mean_mm", "finite numbers", "NaN");
    }
    for (const auto& [cls, v] : f.Object("visemes").json().items()) {
      KeyViseme k;
      k.phones = v.at("phones").get<std::vector<std::string>>();
      k.samples = v.at("samples").get<int>();
      const auto mean = v.at("mean_mm").get<std::vector<double>>();
      if (mean.size() != d) {
        ThrowFieldError(path.string(), "visemes." + cls + ".mean_mm",
                        std::to_string(d) + " numbers", std::to_string(mean.size()));
      }
      k.mean_mm = Eigen::Map<const Eigen::VectorXd>(mean.data(), static_cast<Eigen::Index>(d));
      if (!k.mean_mm.allFinite()) {
        ThrowFieldError(path.string(), "visemes." + cls + ".mean_mm", "finite numbers", "NaN");
      }
      k.medoid_take = v.at("medoid").at("take").get<std::string>();
      k.medoid_frame = v.at("medoid").at("frame_index").get<int64_t>();
      k.spread_mm = v.at("spread_mm").get<double>();
      kv.visemes[cls] = std::move(k);
    }
    for (const auto& u : f.Array("unseen")) kv.unseen.push_back(u.get<std::string>());
    if (f.Has("durations")) {
      const JsonFields durations = f.Object("durations");
      for (const auto& [phone, v] : durations.json().items()) {
        const JsonFields entry = durations.Object(phone);
        Duration x;
        x.mean_s = entry.Number("mean_s");
        x.sd_s = entry.Number("sd_s", 0.0);
        x.count = static_cast<int>(entry.Integer("count", 1));
        if (!(x.mean_s > 0 && x.mean_s < 10)) entry.Fail("mean_s", "a duration in (0, 10) s");
        kv.durations[phone] = x;
      }
    }
    return kv;
  });
}

}  // namespace facemo::learn
