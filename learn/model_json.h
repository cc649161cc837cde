// JSON pieces shared by the model files of learn/: vectors and a PCA basis, read back with their
// sizes and finiteness checked and errors naming the file and the field.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>

#include "learn/em_pca.h"

namespace facemo::learn {

nlohmann::ordered_json VectorToJson(const Eigen::VectorXd& v);

// `size` numbers (any count when size < 0); throws facemo::Error naming file and field.
Eigen::VectorXd VectorFromJson(const nlohmann::json& j, const std::string& file,
                               const std::string& field, Eigen::Index size);

// {"mean", "components" (one array per component), "variances", "total_variance", "explained",
// "iterations"}.
nlohmann::ordered_json PcaToJson(const Pca& pca);
// `dims`: the data dimension the mean and components must have; 1..dims components.
Pca PcaFromJson(const nlohmann::json& j, const std::string& file, Eigen::Index dims);

}  // namespace facemo::learn
