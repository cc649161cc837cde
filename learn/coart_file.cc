#include "learn/coart_file.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"

namespace facemo::learn {

Eigen::MatrixXd CoartFile::SynthesizeLearned(const std::vector<TimedLabel>& phones,
                                             const std::vector<double>& times) const {
  if (kind == CoartKind::kTrajectory && trajectory) return trajectory->Synthesize(phones, times);
  if (kind == CoartKind::kWindow && window) return window->Synthesize(phones, times);
  if (kind == CoartKind::kFusion && fusion) return fusion->Synthesize(phones, times);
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
