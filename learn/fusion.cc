#include "learn/fusion.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/numbers.h"
#include "learn/model_json.h"

namespace facemo::learn {

FusionModel FuseModels(const std::vector<LipTake>& takes, TrajectoryModel trajectory,
                       WindowModel window, double kappa) {
  if (!(kappa > 0 && kappa <= 1e6))
    ThrowFieldError("fusion options", "kappa", "in (0, 1e6]", FormatFixed(kappa, 6));
  if (trajectory.dimensions != window.dimensions)
    throw Error("fusion model: the trajectory and window models have different coordinates");
  FusionModel m;
  m.kappa = kappa;
  const Eigen::Index d = trajectory.dimensions;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(d);
  double n = 0;
  for (const auto& t : takes) {
    const Eigen::MatrixXd y = window.Synthesize(t.phones, FrameTimes(t));
    for (Eigen::Index f = 0; f < t.frames.cols(); ++f) {
      if (!t.valid[static_cast<size_t>(f)]) continue;
      sum += (trajectory.basis.transpose() * (y.col(f) - t.frames.col(f))).cwiseAbs2();
      ++n;
    }
  }
  if (n == 0) throw Error("fusion model: no valid frame to measure the window model's residual");
  m.window_variance = (kappa * sum / n).cwiseMax(1e-9);
  m.trajectory = std::move(trajectory);
  m.window = std::move(window);
  return m;
}

FusionModel LearnFusionModel(const std::vector<LipTake>& takes, const TrajectoryOptions& trajectory,
                             const WindowOptions& window, double kappa) {
  return FuseModels(takes, LearnTrajectoryModel(takes, trajectory), LearnWindowModel(takes, window),
                    kappa);
}

Eigen::MatrixXd FusionModel::Synthesize(const std::vector<TimedLabel>& phones,
                                        const std::vector<double>& times,
                                        const std::vector<ContactPin>* pins) const {
  const Eigen::MatrixXd prior = window.Synthesize(phones, times);
  return trajectory.Synthesize(phones, times, &prior, &window_variance, pins);
}

nlohmann::json FusionModel::ToJson() const {
  return {{"kappa", kappa},
          {"window_variance", VectorToJson(window_variance)},
          {"trajectory", trajectory.ToJson()},
          {"window", window.ToJson()}};
}

FusionModel FusionModel::FromJson(const nlohmann::json& j, const std::string& source) {
  return WithJsonErrors(source, [&] {
    const JsonFields f(j, source);
    FusionModel m;
    m.kappa = f.Number("kappa");
    if (!(m.kappa > 0 && m.kappa <= 1e6))
      ThrowFieldError(source, "kappa", "in (0, 1e6]", FormatFixed(m.kappa, 6));
    m.trajectory =
        TrajectoryModel::FromJson(f.Object("trajectory").json(), source + ": trajectory");
    m.window = WindowModel::FromJson(f.Object("window").json(), source + ": window");
    if (m.window.dimensions != m.trajectory.dimensions)
      ThrowFieldError(source, "window.dimensions", std::to_string(m.trajectory.dimensions),
                      std::to_string(m.window.dimensions));
    m.window_variance = VectorFromJson(f.Array("window_variance"), source, "window_variance",
                                       m.trajectory.dimensions);
    if (!(m.window_variance.minCoeff() > 0))
      ThrowFieldError(source, "window_variance", "positive variances", "a value <= 0");
    return m;
  });
}

}  // namespace facemo::learn
