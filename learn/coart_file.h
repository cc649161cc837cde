// coart.json (docs/formats/coart-model.md), version 2: the paper's co-articulation model
// (always, the reproduction, and the fallback of markers the learned model lacks) and the model
// facemo-learn coart chose by cross-validation on the session's neutral takes ("kind": deng2006,
// trajectory, window or fusion), learned on every marker of the takes so that synthesis can drive
// the whole face with it. Version 1 files hold the paper's model alone and read as kind deng2006.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "learn/coart_select.h"
#include "learn/coarticulation.h"
#include "learn/contact.h"
#include "learn/fusion.h"
#include "learn/trajectory.h"
#include "learn/window.h"

namespace facemo::learn {

struct CoartFile {
  CoarticulationModel deng2006;
  CoartKind kind = CoartKind::kDeng2006;
  // The learned model of `kind` (none for deng2006) and the markers it predicts, in its order.
  std::optional<TrajectoryModel> trajectory;
  std::optional<WindowModel> window;
  std::optional<FusionModel> fusion;
  std::vector<std::string> markers;
  // The speaker's lip contacts (learn/contact.h) on the paper's lip markers (deng2006.lip_markers),
  // met by every synthesis; absent in files written before them or when the lips lack UL or LL.
  std::optional<ContactModel> contacts;
  // How the kind was chosen: the cross-validation's folds and each candidate's held-out RMSE
  // (on the lip markers), or "given" when the user chose the kind.
  std::string selection_folds;
  std::map<std::string, CandidateScore> selection;

  // Marker trajectories (3 x markers) x times of the learned model; throws facemo::Error when
  // kind is deng2006.
  // With the contacts met inside the generation when the file has them.
  Eigen::MatrixXd SynthesizeLearned(const std::vector<TimedLabel>& phones,
                                    const std::vector<double>& times) const;

  void Write(const std::filesystem::path& path) const;  // atomic
  static CoartFile Read(const std::filesystem::path& path);
  static CoartFile FromJson(const nlohmann::json& j, const std::string& source);
};

}  // namespace facemo::learn
