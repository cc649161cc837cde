#include "learn/rbf.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/numbers.h"
#include "learn/model_json.h"

namespace facemo::learn {
namespace {

double Phi(RbfKernel k, double r, double s) {
  const double u = r / s;
  switch (k) {
    case RbfKernel::kGaussian:
      return std::exp(-u * u);
    case RbfKernel::kMultiquadric:
      return std::sqrt(1 + u * u);
    case RbfKernel::kInverseMultiquadric:
      return 1 / std::sqrt(1 + u * u);
  }
  return 0;
}

Eigen::MatrixXd Distances(const Eigen::MatrixXd& x) {
  const Eigen::Index n = x.cols();
  Eigen::MatrixXd d(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) d(i, j) = (x.col(i) - x.col(j)).norm();
  }
  return d;
}

}  // namespace

const char* RbfKernelName(RbfKernel k) {
  switch (k) {
    case RbfKernel::kGaussian:
      return "gaussian";
    case RbfKernel::kMultiquadric:
      return "multiquadric";
    case RbfKernel::kInverseMultiquadric:
      return "inverse_multiquadric";
  }
  return "?";
}

RbfModel FitRbf(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  const Eigen::Index n = x.cols();
  if (n < 3) throw Error("RBF: expected at least 3 mocap-weight pairs, found " + std::to_string(n));
  if (y.rows() != n) throw Error("RBF: one weight row per pair expected");
  if (!x.allFinite() || !y.allFinite()) throw Error("RBF: NaN or infinite inputs or weights");
  const Eigen::MatrixXd d = Distances(x);
  std::vector<double> off;
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i + 1; j < n; ++j) off.push_back(d(i, j));
  }
  std::nth_element(off.begin(), off.begin() + off.size() / 2, off.end());
  const double median = std::max(off[off.size() / 2], 1e-12);
  const Eigen::VectorXd mean = y.colwise().mean();
  const Eigen::MatrixXd yc = y.rowwise() - mean.transpose();
  RbfModel best;
  best.loo_rmse = 1e300;
  for (RbfKernel k :
       {RbfKernel::kGaussian, RbfKernel::kMultiquadric, RbfKernel::kInverseMultiquadric}) {
    for (double scale : {0.25, 0.5, 1.0, 2.0, 4.0}) {
      const double s = scale * median;
      Eigen::MatrixXd phi(n, n);
      for (Eigen::Index i = 0; i < n; ++i) {
        for (Eigen::Index j = 0; j < n; ++j) phi(i, j) = Phi(k, d(i, j), s);
      }
      for (double lambda : {1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 1e-1}) {
        const Eigen::MatrixXd a = phi + lambda * Eigen::MatrixXd::Identity(n, n);
        const Eigen::FullPivLU<Eigen::MatrixXd> lu(a);
        if (!lu.isInvertible()) continue;
        const Eigen::MatrixXd inv = lu.inverse();
        const Eigen::MatrixXd c = inv * yc;
        if (!c.allFinite()) continue;
        // Rippa: the leave-one-out residual of pair i is c_i / inv_ii.
        double sq = 0;
        for (Eigen::Index i = 0; i < n; ++i) {
          for (Eigen::Index m = 0; m < y.cols(); ++m) {
            const double loo = y(i, m) - c(i, m) / inv(i, i);
            sq += std::pow(std::clamp(loo, 0.0, 1.0) - y(i, m), 2);
          }
        }
        const double rmse = std::sqrt(sq / static_cast<double>(n * y.cols()));
        best.candidates.push_back({k, scale, lambda, rmse});
        if (rmse < best.loo_rmse) {
          best.loo_rmse = rmse;
          best.kernel = k;
          best.scale = s;
          best.lambda = lambda;
          best.coefficients = c;
        }
      }
    }
  }
  if (best.coefficients.size() == 0) throw Error("RBF: no kernel setting gave a solvable system");
  best.centers = x;
  best.output_mean = mean;
  return best;
}

Eigen::VectorXd RbfModel::PredictCoefficients(const Eigen::VectorXd& p) const {
  Eigen::VectorXd out = output_mean;
  for (Eigen::Index i = 0; i < centers.cols(); ++i) {
    out += Phi(kernel, (p - centers.col(i)).norm(), scale) * coefficients.row(i).transpose();
  }
  return out.cwiseMax(0.0).cwiseMin(1.0);
}

Eigen::VectorXd RbfModel::PredictMarkers(const Eigen::VectorXd& markers_mm) const {
  return PredictCoefficients(pca_components.transpose() * (markers_mm - pca_mean));
}

namespace {

// `weights` gives weights.csv's stream once pairs.json has been checked (so that its errors come
// first, as a user fixes them in that order).
PairsData PairsUnchecked(const nlohmann::json& j, const std::function<std::istream&()>& weights,
                         const std::filesystem::path& folder) {
  const auto path = folder / "pairs.json";
  JsonFields f(j, path.string());
  f.CheckVersion("facemo-pairs", 1);
  PairsData p;
  for (const auto& m : f.Array("markers")) p.markers.push_back(m.get<std::string>());
  for (const auto& b : f.Array("blendshapes")) p.blendshapes.push_back(b.get<std::string>());
  const size_t d = 3 * p.markers.size();
  const JsonFields pca = f.Object("pca");
  const auto mean = pca.json().at("mean_mm").get<std::vector<double>>();
  if (mean.size() != d)
    ThrowFieldError(path.string(), "pca.mean_mm", std::to_string(d) + " numbers",
                    std::to_string(mean.size()));
  p.pca_mean = Eigen::Map<const Eigen::VectorXd>(mean.data(), static_cast<Eigen::Index>(d));
  const auto& comps = pca.Array("components");
  p.pca_components.resize(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(comps.size()));
  for (size_t c = 0; c < comps.size(); ++c) {
    const auto v = comps[c].get<std::vector<double>>();
    if (v.size() != d)
      ThrowFieldError(path.string(), "pca.components", std::to_string(d) + " numbers each",
                      std::to_string(v.size()));
    p.pca_components.col(static_cast<Eigen::Index>(c)) =
        Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(d));
  }
  std::map<std::string, Eigen::VectorXd> input_of;
  for (const auto& pair : f.Array("pairs")) {
    const auto id = pair.at("id").get<std::string>();
    const auto v = pair.at("pca").get<std::vector<double>>();
    if (v.size() != comps.size())
      ThrowFieldError(path.string(), "pairs." + id + ".pca",
                      std::to_string(comps.size()) + " numbers", std::to_string(v.size()));
    input_of[id] = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  }
  // weights.csv: pair_id,image,<blendshape>...
  const auto csv = folder / "weights.csv";
  std::istream& in = weights();
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) header.push_back(cell);
  }
  if (header.size() != p.blendshapes.size() + 2 || header[0] != "pair_id") {
    ThrowFieldError(csv.string(), "header",
                    "pair_id,image and the " + std::to_string(p.blendshapes.size()) +
                        " blendshapes of pairs.json",
                    line.substr(0, 80));
  }
  std::vector<Eigen::VectorXd> inputs, outputs;
  size_t row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    const std::string where = "row " + std::to_string(row);
    if (cells.size() != header.size())
      ThrowFieldError(csv.string(), where, std::to_string(header.size()) + " cells",
                      std::to_string(cells.size()));
    auto it = input_of.find(cells[0]);
    if (it == input_of.end())
      ThrowFieldError(csv.string(), where + " pair_id", "a pair of pairs.json", cells[0]);
    Eigen::VectorXd w(static_cast<Eigen::Index>(p.blendshapes.size()));
    for (size_t c = 0; c < p.blendshapes.size(); ++c) {
      double v = 0;
      if (!ParseNumber(cells[c + 2], v) || !(v >= 0 && v <= 1)) {
        ThrowFieldError(csv.string(), where + " column " + header[c + 2],
                        "a weight in 0..1 (the artist's)", "'" + cells[c + 2] + "'");
      }
      w(static_cast<Eigen::Index>(c)) = v;
    }
    p.ids.push_back(cells[0]);
    inputs.push_back(it->second);
    outputs.push_back(w);
  }
  if (inputs.empty()) throw Error(csv.string() + ": no weight rows");
  p.inputs.resize(static_cast<Eigen::Index>(comps.size()),
                  static_cast<Eigen::Index>(inputs.size()));
  p.outputs.resize(static_cast<Eigen::Index>(inputs.size()),
                   static_cast<Eigen::Index>(p.blendshapes.size()));
  for (size_t i = 0; i < inputs.size(); ++i) {
    p.inputs.col(static_cast<Eigen::Index>(i)) = inputs[i];
    p.outputs.row(static_cast<Eigen::Index>(i)) = outputs[i].transpose();
  }
  return p;
}

}  // namespace

PairsData ReadPairs(const std::filesystem::path& folder) {
  const auto j = ReadJsonFile(folder / "pairs.json");
  std::ifstream in;
  auto open = [&]() -> std::istream& {
    const auto csv = folder / "weights.csv";
    in.open(csv, std::ios::binary);
    if (!in) throw Error(csv.string() + ": cannot open the artist's weights");
    return in;
  };
  return WithJsonErrors(folder / "pairs.json", [&] { return PairsUnchecked(j, open, folder); });
}

PairsData ReadPairs(const nlohmann::json& pairs_json, std::istream& weights_csv,
                    const std::filesystem::path& folder) {
  auto given = [&]() -> std::istream& { return weights_csv; };
  return WithJsonErrors(folder / "pairs.json",
                        [&] { return PairsUnchecked(pairs_json, given, folder); });
}

void RbfModel::Write(const std::filesystem::path& path) const {
  nlohmann::ordered_json j;
  j["format"] = "facemo-rbf-model";
  j["version"] = 1;
  j["markers"] = markers;
  j["blendshapes"] = blendshapes;
  j["pca"] = {{"mean_mm", VectorToJson(pca_mean)}, {"components", nlohmann::ordered_json::array()}};
  for (Eigen::Index c = 0; c < pca_components.cols(); ++c) {
    j["pca"]["components"].push_back(VectorToJson(pca_components.col(c)));
  }
  j["kernel"] = RbfKernelName(kernel);
  j["scale"] = scale;
  j["lambda"] = lambda;
  j["loo_rmse"] = loo_rmse;
  j["output_mean"] = VectorToJson(output_mean);
  j["centers"] = nlohmann::ordered_json::array();
  for (Eigen::Index i = 0; i < centers.cols(); ++i) {
    j["centers"].push_back(VectorToJson(centers.col(i)));
  }
  j["coefficients"] = nlohmann::ordered_json::array();
  for (Eigen::Index i = 0; i < coefficients.rows(); ++i) {
    j["coefficients"].push_back(VectorToJson(coefficients.row(i).transpose()));
  }
  j["candidates"] = nlohmann::ordered_json::array();
  for (const auto& c : candidates) {
    j["candidates"].push_back({{"kernel", RbfKernelName(c.kernel)},
                               {"scale_median", c.scale},
                               {"lambda", c.lambda},
                               {"loo_rmse", c.loo_rmse}});
  }
  WriteTextFileAtomically(path, j.dump(1) + "\n");
}

RbfModel RbfModel::Read(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

RbfModel RbfModel::FromJson(const nlohmann::json& j, const std::string& source) {
  const std::filesystem::path path = source;
  return WithJsonErrors(path, [&] {
    JsonFields f(j, path.string());
    f.CheckVersion("facemo-rbf-model", 1);
    return WithContext(path.string(), [&] {
      RbfModel m;
      for (const auto& x : f.Array("markers")) m.markers.push_back(x.get<std::string>());
      for (const auto& x : f.Array("blendshapes")) m.blendshapes.push_back(x.get<std::string>());
      const Eigen::Index d = static_cast<Eigen::Index>(3 * m.markers.size());
      auto vec = [&](const nlohmann::json& a, const std::string& what, Eigen::Index size) {
        return VectorFromJson(a, path.string(), what, size);
      };
      const JsonFields pca = f.Object("pca");
      m.pca_mean = vec(pca.json().at("mean_mm"), "pca.mean_mm", d);
      const auto& comps = pca.Array("components");
      const Eigen::Index k = static_cast<Eigen::Index>(comps.size());
      m.pca_components.resize(d, k);
      for (Eigen::Index c = 0; c < k; ++c)
        m.pca_components.col(c) = vec(comps[static_cast<size_t>(c)], "pca.components", d);
      const std::string kernel = f.String("kernel");
      bool known = false;
      for (RbfKernel kk :
           {RbfKernel::kGaussian, RbfKernel::kMultiquadric, RbfKernel::kInverseMultiquadric}) {
        if (kernel == RbfKernelName(kk)) m.kernel = kk, known = true;
      }
      if (!known)
        ThrowFieldError(path.string(), "kernel", "gaussian, multiquadric or inverse_multiquadric",
                        kernel);
      m.scale = f.Number("scale");
      if (!(m.scale > 0)) ThrowFieldError(path.string(), "scale", "> 0", std::to_string(m.scale));
      m.lambda = f.Number("lambda");
      m.loo_rmse = f.Number("loo_rmse", 0);
      const Eigen::Index outputs = static_cast<Eigen::Index>(m.blendshapes.size());
      m.output_mean = vec(j.at("output_mean"), "output_mean", outputs);
      const auto& centers = f.Array("centers");
      const auto& coef = f.Array("coefficients");
      if (centers.size() != coef.size() || centers.empty()) {
        ThrowFieldError(path.string(), "centers", "as many as coefficients rows",
                        std::to_string(centers.size()));
      }
      const Eigen::Index n = static_cast<Eigen::Index>(centers.size());
      m.centers.resize(k, n);
      m.coefficients.resize(n, outputs);
      for (Eigen::Index i = 0; i < n; ++i) {
        m.centers.col(i) = vec(centers[static_cast<size_t>(i)], "centers", k);
        m.coefficients.row(i) =
            vec(coef[static_cast<size_t>(i)], "coefficients", outputs).transpose();
      }
      return m;
    });
  });
}

}  // namespace facemo::learn
