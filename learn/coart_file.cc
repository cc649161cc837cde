#include "learn/coart_file.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"

namespace facemo::learn {

Eigen::MatrixXd CoartFile::SynthesizeLearned(const std::vector<TimedLabel>& phones,
                                             const std::vector<double>& times) const {
  const std::optional<ContactModel> c = contacts ? contacts->OnSensors(markers) : std::nullopt;
  const std::vector<ContactPin> pins = c ? c->Pins(phones, times) : std::vector<ContactPin>{};
  const double reach = c ? c->options.reach_s : ContactOptions{}.reach_s;
  if (kind == CoartKind::kTrajectory && trajectory)
    return SynthesizePinned(*trajectory, phones, times, pins, reach);
  if (kind == CoartKind::kWindow && window)
    return SynthesizePinned(*window, phones, times, pins, reach);
  if (kind == CoartKind::kFusion && fusion)
    return SynthesizePinned(*fusion, phones, times, pins, reach);
  throw Error(std::string("coart.json: no learned model of kind ") + CoartKindName(kind));
}

void CoartFile::Write(const std::filesystem::path& path) const {
  nlohmann::ordered_json j = deng2006.ToJson();
  j["version"] = 2;
  j["kind"] = CoartKindName(kind);
  nlohmann::ordered_json rmse = nlohmann::ordered_json::object(), velocity = rmse, score = rmse;
  for (const auto& [name, e] : selection) {
    rmse[name] = e.rmse_mm, velocity[name] = e.velocity_rmse_mm_s, score[name] = e.score_mm;
  }
  j["selection"] = {{"folds", selection_folds},
                    {"cv_rmse_mm", rmse},
                    {"cv_velocity_rmse_mm_s", velocity},
                    {"cv_score_mm", score}};
  if (contacts) j["contacts"] = contacts->ToJson();
  if (kind != CoartKind::kDeng2006) {
    j["learned"] = {{"markers", markers},
                    {"model", kind == CoartKind::kTrajectory ? trajectory.value().ToJson()
                              : kind == CoartKind::kWindow   ? window.value().ToJson()
                                                             : fusion.value().ToJson()}};
  }
  WriteTextFileAtomically(path, j.dump(1) + "\n");
}

CoartFile CoartFile::Read(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

CoartFile CoartFile::FromJson(const nlohmann::json& j, const std::string& source) {
  CoartFile c;
  c.deng2006 = CoarticulationModel::FromJson(j, source);
  return WithJsonErrors(source, [&] {
    const JsonFields f(j, source);
    if (f.Integer("version") < 2) return c;  // the paper's model alone
    const std::string kind = f.String("kind");
    const auto k = CoartKindFromName(kind);
    if (!k) ThrowFieldError(source, "kind", "deng2006, trajectory, window or fusion", kind);
    c.kind = *k;
    if (j.contains("selection")) {
      const JsonFields s = f.Object("selection");
      c.selection_folds = s.String("folds", "");
      // Each table optional (files before the velocity had the RMSE alone).
      const std::pair<const char*, double CandidateScore::*> tables[] = {
          {"cv_rmse_mm", &CandidateScore::rmse_mm},
          {"cv_velocity_rmse_mm_s", &CandidateScore::velocity_rmse_mm_s},
          {"cv_score_mm", &CandidateScore::score_mm}};
      for (const auto& [table, field] : tables) {
        if (!s.Has(table)) continue;
        for (const auto& [name, e] : s.Object(table).json().items())
          if (e.is_number()) c.selection[name].*field = e.get<double>();
      }
    }
    if (j.contains("contacts")) {
      c.contacts = ContactModel::FromJson(j.at("contacts"), source + ": contacts");
      if (c.contacts->dimensions != static_cast<int>(3 * c.deng2006.lip_markers.size()))
        ThrowFieldError(
            source, "contacts.dimensions",
            "3 x the lip markers (" + std::to_string(3 * c.deng2006.lip_markers.size()) + ")",
            std::to_string(c.contacts->dimensions));
    }
    if (c.kind == CoartKind::kDeng2006) return c;
    const JsonFields learned = f.Object("learned");
    for (const auto& m : learned.Array("markers")) {
      if (!m.is_string()) ThrowFieldError(source, "learned.markers", "marker labels", m.dump());
      c.markers.push_back(m.get<std::string>());
    }
    const nlohmann::json& model = learned.Object("model").json();
    const std::string inner = source + ": learned.model";
    int dimensions = 0;
    if (c.kind == CoartKind::kTrajectory) {
      c.trajectory = TrajectoryModel::FromJson(model, inner);
      dimensions = c.trajectory->dimensions;
    } else if (c.kind == CoartKind::kFusion) {
      c.fusion = FusionModel::FromJson(model, inner);
      dimensions = c.fusion->trajectory.dimensions;
    } else {
      c.window = WindowModel::FromJson(model, inner);
      dimensions = c.window->dimensions;
    }
    if (dimensions != static_cast<int>(3 * c.markers.size()))
      ThrowFieldError(source, "learned.markers",
                      std::to_string(dimensions / 3) + " markers (the model's coordinates / 3)",
                      std::to_string(c.markers.size()));
    return c;
  });
}

}  // namespace facemo::learn
