#include "learn/model_json.h"

#include <vector>

#include "core/error.h"

namespace facemo::learn {

nlohmann::ordered_json VectorToJson(const Eigen::VectorXd& v) {
  return nlohmann::ordered_json(std::vector<double>(v.data(), v.data() + v.size()));
}

Eigen::VectorXd VectorFromJson(const nlohmann::json& j, const std::string& file,
                               const std::string& field, Eigen::Index size) {
  if (!j.is_array() || (size >= 0 && static_cast<Eigen::Index>(j.size()) != size)) {
    ThrowFieldError(file, field, "an array of " + std::to_string(size) + " numbers",
                    j.dump().substr(0, 40));
  }
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number()) ThrowFieldError(file, field, "numbers", j[i].dump().substr(0, 20));
    v(static_cast<Eigen::Index>(i)) = j[i].get<double>();
  }
  if (!v.allFinite()) ThrowFieldError(file, field, "finite numbers", "NaN or infinity");
  return v;
}

nlohmann::ordered_json PcaToJson(const Pca& pca) {
  nlohmann::ordered_json p;
  p["mean"] = VectorToJson(pca.mean);
  p["components"] = nlohmann::ordered_json::array();
  for (Eigen::Index c = 0; c < pca.components.cols(); ++c) {
    p["components"].push_back(VectorToJson(pca.components.col(c)));
  }
  p["variances"] = VectorToJson(pca.variances);
  p["total_variance"] = pca.total_variance;
  p["explained"] = pca.explained();
  p["iterations"] = pca.iterations;
  return p;
}

Pca PcaFromJson(const nlohmann::json& j, const std::string& file, Eigen::Index dims) {
  if (!j.is_object()) ThrowFieldError(file, "pca", "an object", j.dump().substr(0, 40));
  Pca pca;
  pca.mean = VectorFromJson(j.value("mean", nlohmann::json()), file, "pca.mean", dims);
  const auto comps = j.value("components", nlohmann::json());
  if (!comps.is_array() || comps.empty() || static_cast<Eigen::Index>(comps.size()) > dims) {
    ThrowFieldError(file, "pca.components", "1 to " + std::to_string(dims) + " components",
                    comps.is_array() ? std::to_string(comps.size()) : "none");
  }
  const Eigen::Index k = static_cast<Eigen::Index>(comps.size());
  pca.components.resize(dims, k);
  for (Eigen::Index c = 0; c < k; ++c) {
    pca.components.col(c) =
        VectorFromJson(comps[static_cast<size_t>(c)], file, "pca.components", dims);
  }
  pca.variances = VectorFromJson(j.value("variances", nlohmann::json()), file, "pca.variances", k);
  const auto total = j.value("total_variance", nlohmann::json());
  if (!total.is_number()) ThrowFieldError(file, "pca.total_variance", "a number", total.dump());
  pca.total_variance = total.get<double>();
  pca.iterations = j.value("iterations", 0);
  return pca;
}

}  // namespace facemo::learn
