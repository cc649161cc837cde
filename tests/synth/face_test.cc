// The face side of synthesis: the default face (committed = generated, valid glTF with no
// warning), the morph-target fit recovering the performer's channels, glTF export of a real head
// from another tool (brunette-t.glb: valid, nothing lost, its 52 ARKit targets animated), and
// the preview renderer.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/error.h"
#include "core/face_model.h"
#include "core/subprocess.h"
#include "fixtures/performer/arkit_performance.h"
#include "fixtures/performer/default_face.h"
#include "fixtures/performer/face.h"
#include "fixtures/performer/layout.h"
#include "synth/face_fit.h"
#include "synth/preview.h"
#include "synth/quality.h"
#include "synth/retarget_recovery.h"
#include "tests/support/testing.h"

namespace facemo::synth {
namespace {

using facemo::testing::ScratchDir;
namespace fs = std::filesystem;

const fs::path kSource = FACEMO_SOURCE_DIR;

// The validator's summary, or nullopt (the test skips) when node or the package is missing.
std::optional<nlohmann::json> Validate(const fs::path& file) {
  const fs::path modules = kSource / ".tools/node_modules";
  if (!ProgramAvailable("node") || !fs::exists(modules / "gltf-validator")) return std::nullopt;
  const auto r = RunProcess({"node", (kSource / "tests/synth/validate_gltf.js").string(),
                             modules.string(), file.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

#define FACEMO_VALIDATE(var, file) \
  const auto var = Validate(file); \
  if (!var) GTEST_SKIP() << "node or npm gltf-validator (in .tools/) is not installed"

TEST(DefaultFace, CommittedFileIsTheGeneratorsAndValidatesWithoutWarnings) {
  ScratchDir dir;
  fixtures::WriteDefaultFace(dir / "face.glb");
  const fs::path committed = kSource / "fixtures/face/default-face.glb";
  EXPECT_TRUE(facemo::testing::ReadFileBytes(committed) ==
              facemo::testing::ReadFileBytes(dir / "face.glb"))
      << "regenerate: facemo-fixture --default-face fixtures/face/default-face.glb";
  const FaceModel face = FaceModel::Load(committed);
  EXPECT_EQ(face.target_names().size(), fixtures::DefaultFaceTargets().size());
  const auto g = face.Geometry("DefaultFace");
  EXPECT_EQ(g.rest.rows(), 36);
  EXPECT_GT(g.triangles.size(), 40u);
  EXPECT_EQ(face.MarkerVertices("DefaultFace").size(), 36u);
  FACEMO_VALIDATE(report, committed);
  EXPECT_EQ((*report)["errors"], 0) << report->dump();
  EXPECT_EQ((*report)["warnings"], 0) << report->dump();
}

// Markers made by the performer's own face model from known channel values: fitting the default
// face (whose targets are those channels) must give the values back.
TEST(FaceFit, RecoversThePerformersChannelsFromItsMarkers) {
  const FaceModel face = FaceModel::Load(kSource / "fixtures/face/default-face.glb");
  const auto g = face.Geometry("DefaultFace");
  MarkerVertices map{"DefaultFace", face.MarkerVertices("DefaultFace"), {}};
  std::vector<std::string> labels;
  for (const auto& m : fixtures::MarkerLayout()) labels.push_back(m.label);
  const auto zero_a = Eigen::RowVectorXd::Zero(fixtures::kArticulatorCount);
  const auto zero_e = Eigen::RowVectorXd::Zero(fixtures::kExpressionChannelCount);
  const Eigen::MatrixX3d rest = fixtures::FaceInHead(zero_a, zero_e, 0.0);
  Eigen::VectorXd rest_v(3 * rest.rows());
  for (Eigen::Index i = 0; i < rest.rows(); ++i) rest_v.segment<3>(3 * i) = rest.row(i);
  // The markers in another frame than the face's (rotated, shifted): the fit aligns them.
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(5, -20, 7);
  auto place = [&](const Eigen::VectorXd& v) {
    Eigen::VectorXd out(v.size());
    for (Eigen::Index i = 0; i < v.size() / 3; ++i)
      out.segment<3>(3 * i) = rot * v.segment<3>(3 * i) + shift;
    return out;
  };
  const FaceFit fit = PrepareFaceFit(g, map, labels, place(rest_v));
  EXPECT_LT(fit.alignment_rms_mm, 1e-3);
  ASSERT_EQ(fit.targets.size(), fixtures::DefaultFaceTargets().size());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.1);
  const int frames = 200;
  Eigen::MatrixXd truth(fit.targets.size(), frames), markers(3 * labels.size(), frames),
      noisy(3 * labels.size(), frames);
  for (int f = 0; f < frames; ++f) {
    Eigen::RowVectorXd a = zero_a, e = zero_e;
    double blink = 0;
    for (size_t t = 0; t < fit.targets.size(); ++t) {
      const auto& spec = fixtures::DefaultFaceTargets()[t];
      // One side of each two-sided channel per frame.
      const bool negative = spec.full_value < 0;
      const bool active =
          spec.channel == "aperture" || spec.channel == "protrusion" || spec.channel == "width"
              ? (f % 2 == 1) == negative
              : true;
      const double w = active ? u(rng) * 0.9 : 0.0;
      truth(static_cast<Eigen::Index>(t), f) = w;
      const double value = w * spec.full_value;
      static const char* const art[] = {"jaw", "aperture", "protrusion", "width"};
      for (int k = 0; k < fixtures::kArticulatorCount; ++k)
        if (spec.channel == art[k] && active) a(k) = value;
      for (int k = 0; k < fixtures::kExpressionChannelCount; ++k)
        if (spec.channel == fixtures::ExpressionChannelName(k)) e(k) = value;
      if (spec.channel == "blink") blink = value;
    }
    const Eigen::MatrixX3d p = fixtures::FaceInHead(a, e, blink);
    Eigen::VectorXd v(3 * p.rows());
    for (Eigen::Index i = 0; i < p.rows(); ++i) v.segment<3>(3 * i) = p.row(i);
    markers.col(f) = place(v);
    for (Eigen::Index i = 0; i < v.size(); ++i) noisy(i, f) = markers(i, f) + noise(rng);
  }
  // Independent random weights each frame: the priors (smoothness above all) assume motion, so
  // this test of the basis and the bounds is made without them.
  FaceFit plain = fit;
  plain.options.priors = false;
  FitStats st;
  const Eigen::MatrixXd w = FitFaceWeights(plain, markers, 120, &st);
  EXPECT_GE(w.minCoeff(), 0.0);
  EXPECT_LE(w.maxCoeff(), 1.0);
  // Exact markers: only the ridge (1e-5 of the mean squared column norm) biases the weights.
  for (Eigen::Index t = 0; t < w.rows(); ++t)
    EXPECT_LT((w.row(t) - truth.row(t)).cwiseAbs().maxCoeff(), 0.01)
        << fit.targets[static_cast<size_t>(t)];
  EXPECT_LT(st.rms_residual_mm, 0.02);
  // 0.1 mm noise per coordinate (the performer's level): the weights' RMS error is what least
  // squares predicts for that noise, sigma sqrt(mean diag(cov)) with cov = H^-1 A'A H^-1 and
  // H = A'A + ridge (mouthPucker and mouthRetract are exactly opposite: the ridge decides), or
  // less (the bounds help).
  const Eigen::MatrixXd wn = FitFaceWeights(plain, noisy, 120, &st);
  const Eigen::MatrixXd ata = fit.basis_mm.transpose() * fit.basis_mm;
  const Eigen::MatrixXd hinv =
      (ata + fit.ridge * Eigen::MatrixXd::Identity(ata.rows(), ata.cols())).inverse();
  const Eigen::MatrixXd cov = hinv * ata * hinv;
  const double predicted = 0.1 * std::sqrt(cov.diagonal().mean());
  const double measured = std::sqrt((wn - truth).squaredNorm() / static_cast<double>(truth.size()));
  EXPECT_LT(measured, 1.1 * predicted) << "predicted " << predicted;
  EXPECT_LT(measured, 0.06);
  EXPECT_NEAR(st.rms_residual_mm, 0.1, 0.03);
  // Too few marked vertices carry a synthesised marker.
  MarkerVertices few{"DefaultFace", {{"UL", 0}, {"LL", 1}, {"X", 3}}, {}};
  EXPECT_THROW(PrepareFaceFit(g, few, labels, rest_v), Error);
}

// The retargeting solve on a real ARKit head: brunette-t animated by a known performance
// (fixtures/performer/arkit_performance.h: speech visemes, the four expressions, blinks, a
// sideways jaw), the vertices under its 36 markers as markers in mm with 0.25 mm of noise per
// coordinate (synth/retarget_recovery.h), solved with the priors and without them (the
// per-frame bounded least squares).
TEST(Retarget, RecoversAKnownArkitPerformanceOnARealHead) {
  FACEMO_REQUIRE_SHARED(head, "face/brunette-t.glb");
  const FaceModel face = FaceModel::Load(head);
  const MarkerVertices map =
      ReadMarkerVertices(kSource / "fixtures/face/brunette-t.marker-vertices.json");
  const FaceMeshGeometry g = face.Geometry(map.mesh);
  // The truth itself: in [0, 1], antagonists never together (the generator's promise).
  const auto truth = fixtures::GenerateArkitPerformance(8.0, 120.0, 21);
  EXPECT_GE(truth.weights.minCoeff(), 0.0);
  EXPECT_LE(truth.weights.maxCoeff(), 1.0);
  for (const auto& [a, b] : AntagonisticPairs(truth.names)) {
    const auto ia = std::find(truth.names.begin(), truth.names.end(), a) - truth.names.begin();
    const auto ib = std::find(truth.names.begin(), truth.names.end(), b) - truth.names.begin();
    EXPECT_EQ(truth.weights.row(ia).cwiseMin(truth.weights.row(ib)).maxCoeff(), 0.0) << a << b;
  }
  // Seeds other than those the strengths were chosen on (facemo-bench-retarget uses 1-3).
  for (uint64_t seed : {21, 22}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto perf = fixtures::GenerateArkitPerformance(8.0, 120.0, seed);
    FitOptions plain_options;
    plain_options.priors = false;
    const RecoveryResult with =
        EvaluateRecovery(g, map, perf.names, perf.weights, 120.0, 0.25, seed, FitOptions{});
    const RecoveryResult plain =
        EvaluateRecovery(g, map, perf.names, perf.weights, 120.0, 0.25, seed, plain_options);
    EXPECT_LE(with.weight_rmse, 0.05) << "the plain fit: " << plain.weight_rmse;
    EXPECT_LE(with.both_active, 0.1) << "the plain fit: " << plain.both_active;
    EXPECT_GE(with.jaw_open_corr, 0.9) << "the plain fit: " << plain.jaw_open_corr;
    EXPECT_LT(with.weight_rmse, plain.weight_rmse);  // the priors are what makes the difference
    // The markers are still met: within the noise's 0.25 mm plus what the priors trade for it.
    EXPECT_LT(with.marker_rmse_mm, 0.4);
    std::printf(
        "seed %d: weight RMSE %.4f (plain %.4f), antagonists both %.3f (plain %.3f), "
        "jawOpen r %.3f (plain %.3f), marker RMSE %.3f mm (plain %.3f), %.0f frames/s\n",
        static_cast<int>(seed), with.weight_rmse, plain.weight_rmse, with.both_active,
        plain.both_active, with.jaw_open_corr, plain.jaw_open_corr, with.marker_rmse_mm,
        plain.marker_rmse_mm, static_cast<double>(with.frames) / with.seconds);
  }
}

nlohmann::json GlbJson(const fs::path& path, std::string* bin) {
  const std::string b = facemo::testing::ReadFileBytes(path);
  uint32_t json_len = 0, bin_len = 0;
  std::memcpy(&json_len, b.data() + 12, 4);
  const size_t bin_at = 20 + json_len;
  if (bin && b.size() >= bin_at + 8) {
    std::memcpy(&bin_len, b.data() + bin_at, 4);
    *bin = b.substr(bin_at + 8, bin_len);
  }
  return nlohmann::json::parse(b.substr(20, json_len));
}

// Defaults a writer may add or drop ("byteOffset": 0, ...) do not count as a change.
nlohmann::json WithoutDefaults(nlohmann::json j) {
  if (j.is_object()) {
    for (const char* k : {"byteOffset", "normalized", "mode", "byteStride"}) {
      if (j.contains(k) && ((j[k].is_number() && j[k] == (std::string(k) == "mode" ? 4 : 0)) ||
                            (j[k].is_boolean() && !j[k])))
        j.erase(k);
    }
    for (auto& [k, v] : j.items()) v = WithoutDefaults(v);
  } else if (j.is_array()) {
    for (auto& v : j) v = WithoutDefaults(v);
  }
  return j;
}

TEST(GltfExport, RealHeadAnimatesItsArkitTargetsAndLosesNothing) {
  FACEMO_REQUIRE_SHARED(source, "face/brunette-t.glb");
  ScratchDir dir;
  FaceModel face = FaceModel::Load(source);
  EXPECT_EQ(face.target_names().size(), 67u);  // 15 visemes + 52 ARKit
  const auto map = ReadMarkerVertices(kSource / "fixtures/face/brunette-t.marker-vertices.json");
  EXPECT_EQ(map.targets.size(), 52u);
  std::vector<std::string> names = map.targets;
  const int frames = 90;
  std::vector<float> times;
  Eigen::MatrixXf w(static_cast<Eigen::Index>(names.size()), frames);
  for (int k = 0; k < frames; ++k) {
    times.push_back(static_cast<float>(k / 30.0));
    for (Eigen::Index r = 0; r < w.rows(); ++r)
      w(r, k) = static_cast<float>(0.5 + 0.5 * std::sin(0.1 * k + r));
  }
  EXPECT_EQ(face.AddWeightsAnimation("test", names, times, w), 52);
  face.WriteGlb(dir / "out.glb");
  std::string bin_in, bin_out;
  const auto in = GlbJson(source, &bin_in), out = GlbJson(dir / "out.glb", &bin_out);
  // Everything the head had is there, unchanged; the animation data is appended.
  for (const auto& [key, value] : in.items()) {
    ASSERT_TRUE(out.contains(key)) << key;
    if (key == "buffers") continue;
    if (value.is_array()) {
      ASSERT_GE(out[key].size(), value.size()) << key;
      for (size_t i = 0; i < value.size(); ++i)
        EXPECT_EQ(WithoutDefaults(value[i]), WithoutDefaults(out[key][i]))
            << key << "[" << i << "]";
    } else {
      EXPECT_EQ(WithoutDefaults(value), WithoutDefaults(out[key])) << key;
    }
  }
  ASSERT_GE(bin_out.size(), bin_in.size());
  EXPECT_TRUE(bin_out.compare(0, bin_in.size(), bin_in) == 0)
      << "the original binary chunk changed";
  ASSERT_EQ(out["animations"].size(), 1u);
  EXPECT_EQ(out["animations"][0]["channels"].size(), 4u);  // head, teeth, both eyes
  for (const auto& c : out["animations"][0]["channels"]) EXPECT_EQ(c["target"]["path"], "weights");
  // Read back: the animation is there and the geometry unchanged.
  const FaceModel back = FaceModel::Load(dir / "out.glb");
  EXPECT_EQ(back.animation_count(), 1);
  EXPECT_TRUE(back.Geometry("Wolf3D_Head").rest.isApprox(face.Geometry("Wolf3D_Head").rest));
  // The validator: 0 errors, and no warning the head did not already have.
  FACEMO_VALIDATE(before, source);
  const auto after = Validate(dir / "out.glb");
  EXPECT_EQ((*after)["errors"], 0) << after->dump();
  EXPECT_EQ((*before)["codes"], (*after)["codes"]) << before->dump() << "\n" << after->dump();
}

TEST(GltfExport, BadFacesNameTheProblem) {
  ScratchDir dir;
  EXPECT_THROW(FaceModel::Load(dir / "missing.glb"), Error);
  std::ofstream(dir / "junk.glb") << "glTF but not really";
  try {
    FaceModel::Load(dir / "junk.glb");
    ADD_FAILURE() << "junk accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.glb"), std::string::npos) << e.what();
  }
  // A valid glTF without morph targets.
  std::ofstream(dir / "plain.gltf")
      << R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}]})";
  try {
    FaceModel::Load(dir / "plain.gltf");
    ADD_FAILURE() << "a face without morph targets accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("targetNames"), std::string::npos) << e.what();
  }
  // Extensions the file requires: compressed geometry is named, with what to do, before any
  // buffer is read; an unknown one too; one that only adds texture data is read as before.
  std::string bin;
  nlohmann::json j = GlbJson(kSource / "fixtures/face/default-face.glb", &bin);
  auto with_required = [&](const std::string& ext) {
    nlohmann::json k = j;
    k["extensionsUsed"] = {ext};
    k["extensionsRequired"] = {ext};
    std::string text = k.dump();
    text.append((4 - text.size() % 4) % 4, ' ');
    std::string glb = "glTF";
    auto u32 = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
    u32(2);
    u32(static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
    u32(static_cast<uint32_t>(text.size()));
    glb += "JSON" + text;
    u32(static_cast<uint32_t>(bin.size()));
    glb += std::string("BIN\0", 4) + bin;
    const fs::path p = dir / (ext + ".glb");
    std::ofstream(p, std::ios::binary) << glb;
    return p;
  };
  for (const char* ext : {"EXT_meshopt_compression", "KHR_draco_mesh_compression"}) {
    const std::string message =
        facemo::testing::ErrorMessage([&] { FaceModel::Load(with_required(ext)); });
    EXPECT_NE(message.find(std::string("extensionsRequired: ") + ext + " (compressed geometry)"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("without mesh compression"), std::string::npos) << message;
  }
  const std::string unknown =
      facemo::testing::ErrorMessage([&] { FaceModel::Load(with_required("EXT_made_up")); });
  EXPECT_NE(unknown.find("EXT_made_up, an extension facemo does not know"), std::string::npos)
      << unknown;
  EXPECT_EQ(FaceModel::Load(with_required("KHR_texture_transform")).target_names().size(),
            FaceModel::Load(kSource / "fixtures/face/default-face.glb").target_names().size());
}

TEST(Preview, RenderedFaceMovesWithItsWeights) {
  const FaceModel face = FaceModel::Load(kSource / "fixtures/face/default-face.glb");
  const std::vector<FaceMeshGeometry> meshes = {face.Geometry("DefaultFace")};
  const auto& names = face.target_names();
  const int size = 240;
  std::vector<unsigned char> rest(size * size * 3), open(size * size * 3), again(size * size * 3);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  RenderFace(meshes, names, w, size, rest.data());
  RenderFace(meshes, names, w, size, again.data());
  EXPECT_EQ(rest, again);  // deterministic
  const auto jaw = std::find(names.begin(), names.end(), "jawOpen") - names.begin();
  w(jaw) = 1.0;
  RenderFace(meshes, names, w, size, open.data());
  // The open jaw covers more of the frame below the mouth: count skin pixels in the lower half.
  auto skin_below = [&](const std::vector<unsigned char>& img) {
    int n = 0;
    for (int y = size * 3 / 4; y < size; ++y)
      for (int x = 0; x < size; ++x) n += img[(y * size + x) * 3 + 2] > 100;
    return n;
  };
  EXPECT_GT(skin_below(open), skin_below(rest) + 50);
}

}  // namespace
}  // namespace facemo::synth
