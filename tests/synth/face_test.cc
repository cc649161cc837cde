// The face side of synthesis: the default face (committed = generated, valid glTF with no
// warning), the morph-target fit recovering the performer's channels, glTF export of a real head
// from another tool (brunette-t.glb: valid, nothing lost, its 52 ARKit targets animated), and
// the preview renderer.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <set>

#include "core/error.h"
#include "core/face_model.h"
#include "core/gltf_compression.h"
#include "core/numbers.h"
#include "core/subprocess.h"
#include "core/visemes.h"
#include "fixtures/performer/arkit_performance.h"
#include "fixtures/performer/default_face.h"
#include "fixtures/performer/face.h"
#include "fixtures/performer/layout.h"
#include "learn/key_visemes.h"
#include "synth/face_fit.h"
#include "synth/face_outputs.h"
#include "synth/lip_seal.h"
#include "synth/marker_placement.h"
#include "synth/obj_head.h"
#include "synth/preview.h"
#include "synth/quality.h"
#include "synth/retarget_recovery.h"
#include "tests/support/testing.h"

// tinygltf's base64 encoder, which its header declares only inside TINYGLTF_IMPLEMENTATION (the
// library exports it): the data URI of a buffer, as glTF writers make them.
namespace tinygltf {
std::string base64_encode(unsigned char const* bytes, unsigned int length);
}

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
  EXPECT_EQ(g.rest.rows(), 36 + fixtures::kLipLinePoints);  // the markers, the lips' inner edges
  EXPECT_GT(g.triangles.size(), 40u);
  EXPECT_EQ(face.MarkerVertices("DefaultFace").size(), 36u);
  FACEMO_VALIDATE(report, committed);
  EXPECT_EQ((*report)["errors"], 0) << report->dump();
  EXPECT_EQ((*report)["warnings"], 0) << report->dump();
}

// The default face's lips are the performer's inner lip edges (fixtures/performer/face.h),
// found from the head alone: the middle three of the generator's five pairs, resting closed,
// and their gaps under each of the face's mouth targets are the generator's own.
TEST(LipSeal, FindsTheDefaultFacesLipsWithTheGeneratorsGaps) {
  const FaceModel face = FaceModel::Load(kSource / "fixtures/face/default-face.glb");
  std::string why;
  const std::optional<LipSeal> seal = FindLipSeal(face, "", &why);
  ASSERT_TRUE(seal) << why;
  EXPECT_EQ(seal->opener, "mouthOpen");  // the performer's jaw does not part the lips
  const int edge = static_cast<int>(fixtures::MarkerLayout().size());
  const std::vector<std::pair<int, int>> middle = {
      {edge + 1, edge + 6}, {edge + 2, edge + 7}, {edge + 3, edge + 8}};
  EXPECT_EQ(seal->pairs, middle);
  EXPECT_TRUE(seal->rest_closed);
  const std::vector<std::string> names = face.target_names();
  for (const auto& t : fixtures::DefaultFaceTargets()) {
    for (const double weight : {0.4, 1.0}) {
      Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(fixtures::kArticulatorCount);
      Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(fixtures::kExpressionChannelCount);
      const char* articulators[] = {"jaw", "aperture", "protrusion", "width"};
      for (int k = 0; k < fixtures::kArticulatorCount; ++k)
        if (t.channel == articulators[k]) a(k) = weight * t.full_value;
      for (int k = 0; k < fixtures::kExpressionChannelCount; ++k)
        if (t.channel == fixtures::ExpressionChannelName(k)) e(k) = weight * t.full_value;
      const Eigen::MatrixX3d line = fixtures::LipLineInHead(a, e);
      Eigen::MatrixXd w = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(names.size()), 1);
      w(std::find(names.begin(), names.end(), t.name) - names.begin(), 0) = weight;
      const Eigen::VectorXd gaps = seal->Gaps(names, w).col(0);
      for (int p = 0; p < 3; ++p)
        EXPECT_NEAR(gaps(p), (line.row(1 + p) - line.row(6 + p)).norm(), 1e-3) << t.name;
      // Only opening the mouth parts the lips; pressing or rounding them keeps them sealed.
      EXPECT_EQ(seal->Sealed(gaps), t.channel != "aperture" || t.full_value < 0) << t.name;
    }
  }
}

// Heads whose lips cannot be held: without a shape that opens the mouth the lips cannot be found
// (the reason names the mesh); with lips that rest 3 mm apart (the default face's lower inner edge
// lowered) they are found at the wider radius, and as none of its shapes brings them together,
// the synthesis would warn no-lip-closer.
TEST(LipSeal, SaysWhenAHeadsLipsCannotBeFoundOrClosed) {
  const FaceModel face = FaceModel::Load(kSource / "fixtures/face/default-face.glb");
  FaceMeshGeometry g = face.Geometry("DefaultFace");
  FaceMeshGeometry closed_mouth = g;
  for (auto& name : closed_mouth.target_names)
    if (name == "jawOpen" || name == "mouthOpen") name += "_renamed";
  std::string why;
  EXPECT_FALSE(FindLipSeal(closed_mouth, &why));
  EXPECT_NE(why.find("DefaultFace"), std::string::npos) << why;
  EXPECT_NE(why.find("no shape opens the mouth"), std::string::npos) << why;
  FaceMeshGeometry still = g;
  for (size_t t = 0; t < still.target_names.size(); ++t)
    if (still.target_names[t] == "jawOpen" || still.target_names[t] == "mouthOpen")
      still.deltas[t].setZero();
  EXPECT_FALSE(FindLipSeal(still, &why));
  EXPECT_NE(why.find("moves no vertex"), std::string::npos) << why;
  FaceMeshGeometry apart = g;
  const int edge = static_cast<int>(fixtures::MarkerLayout().size());
  for (int k = 5; k < 10; ++k) apart.rest(edge + k, 1) -= 0.003f;  // 3 mm, in metres
  const std::optional<LipSeal> seal = FindLipSeal(apart, &why);
  ASSERT_TRUE(seal) << why;
  EXPECT_FALSE(seal->rest_closed);
  EXPECT_NEAR(seal->rest_gap_mm.maxCoeff(), 3.0, 1e-3);
  EXPECT_FALSE(seal->Closable(apart.target_names));
  EXPECT_TRUE(FindLipSeal(g)->Closable(g.target_names));
}

// Apple's ARKit reference face, delivered as OBJ meshes (a neutral and 51 shapes): imported as a
// glTF head whose targets are the files' differences from the neutral, exactly; valid for the
// Khronos validator; its lips found by its jawOpen, resting closed. Shapes that do not match the
// neutral, and broken OBJ lines, are refused naming the file and the line.
TEST(ObjImport, ApplesArkitFaceBecomesAValidHeadWithItsShapes) {
  FACEMO_REQUIRE_SHARED(folder, "face/arkit-reference");
  ScratchDir dir;
  ImportObjOptions o;
  o.neutral = folder / "Neutral.obj";
  o.shapes = {folder};
  o.out = dir / "arkit.glb";
  const ImportObjSummary s = RunImportObj(o);
  EXPECT_EQ(s.vertices, 1220);
  EXPECT_EQ(s.targets.size(), 51u);
  EXPECT_TRUE(s.still.empty());
  const FaceModel face = FaceModel::Load(o.out);
  EXPECT_EQ(face.target_names(), s.targets);
  const FaceMeshGeometry g = face.Geometry(face.morph_meshes().front());
  const ObjMesh neutral = ReadObj(folder / "Neutral.obj"), jaw = ReadObj(folder / "jawOpen.obj");
  EXPECT_EQ(g.triangles.size(), neutral.triangles.size());
  const auto t =
      std::find(g.target_names.begin(), g.target_names.end(), "jawOpen") - g.target_names.begin();
  EXPECT_LT((g.rest - neutral.vertices).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(
      (g.deltas[static_cast<size_t>(t)] - (jaw.vertices - neutral.vertices)).cwiseAbs().maxCoeff(),
      1e-6);
  if (const auto report = Validate(o.out)) {
    EXPECT_EQ((*report)["errors"], 0) << report->dump();
    EXPECT_EQ((*report)["warnings"], 0) << report->dump();
  }
  std::string why;
  const std::optional<LipSeal> lips = FindLipSeal(face, "", &why);
  ASSERT_TRUE(lips) << why;
  EXPECT_EQ(lips->opener, "jawOpen");
  EXPECT_GE(lips->pairs.size(), 4u);
  EXPECT_TRUE(lips->rest_closed);
  // Refused: a shape of another vertex count, a face corner past the vertices, an output that
  // exists.
  const fs::path bad = dir / "bad";
  fs::create_directories(bad);
  {
    std::ofstream f(bad / "jawOpen.obj");
    f << "o jawOpen\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  }
  o.shapes = {bad / "jawOpen.obj"};
  o.out = dir / "bad.glb";
  std::string m = facemo::testing::ErrorMessage([&] { RunImportObj(o); });
  EXPECT_NE(m.find("jawOpen.obj"), std::string::npos) << m;
  EXPECT_NE(m.find("1220 vertices"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(o.out));
  {
    std::ofstream f(bad / "corner.obj");
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
  }
  m = facemo::testing::ErrorMessage([&] { ReadObj(bad / "corner.obj"); });
  EXPECT_NE(m.find("corner.obj: line 4"), std::string::npos) << m;
  o.shapes = {folder};
  o.out = dir / "arkit.glb";
  EXPECT_THROW(RunImportObj(o), UsageError);
}

// Two real heads of one maker (Ready Player Me: brunette-t and another person, one topology): the
// lips found by jawOpen alone lie between the lip markers of brunette-t's marker-vertex file (made
// by another procedure, by hand), rest closed, and jawOpen parts every pair by several mm.
TEST(LipSeal, FindsTheLipsOfTwoRealHeadsBetweenTheirLipMarkers) {
  FACEMO_REQUIRE_SHARED(a, "face/brunette-t.glb");
  FACEMO_REQUIRE_SHARED(b, "face/rpm-avatar-2.glb");
  const MarkerVertices file =
      ReadMarkerVertices(kSource / "fixtures/face/brunette-t.marker-vertices.json");
  for (const fs::path& path : {a, b}) {
    SCOPED_TRACE(path.filename().string());
    const FaceMeshGeometry g = FaceModel::Load(path).Geometry(file.mesh);
    std::string why;
    const std::optional<LipSeal> seal = FindLipSeal(g, &why);
    ASSERT_TRUE(seal) << why;
    EXPECT_EQ(seal->opener, "jawOpen");
    EXPECT_GE(seal->pairs.size(), 6u);
    EXPECT_TRUE(seal->rest_closed);
    auto at = [&](int v) { return Eigen::Vector3d(g.rest.row(v).cast<double>().transpose()); };
    auto marker = [&](const char* label) { return at(file.vertices.at(label)); };
    const double right = marker("LCR").x(), left = marker("LCL").x();
    for (const auto& [upper, lower] : seal->pairs) {
      for (const int v : {upper, lower}) {
        EXPECT_LT(at(v).y(), marker("UL").y()) << v;
        EXPECT_GT(at(v).y(), marker("LL").y()) << v;
        EXPECT_GT(at(v).x(), right + 0.25 * (left - right)) << v;  // the middle half
        EXPECT_LT(at(v).x(), left - 0.25 * (left - right)) << v;
      }
    }
    const std::vector<std::string> names = {"jawOpen"};
    const Eigen::MatrixXd rest = Eigen::MatrixXd::Zero(1, 1), open = Eigen::MatrixXd::Ones(1, 1);
    EXPECT_TRUE(seal->Sealed(seal->Gaps(names, rest).col(0)));
    EXPECT_GT(seal->Gaps(names, open).minCoeff(), 5.0);
  }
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
  // Extensions the file requires: an unknown one is named, with what to do, before any buffer is
  // read; one that only adds texture data is read as before (compressed heads: GltfCompression).
  std::string bin;
  nlohmann::json j = GlbJson(kSource / "fixtures/face/default-face.glb", &bin);
  auto with_required = [&](const std::string& ext) {
    nlohmann::json k = j;
    k["extensionsUsed"] = {ext};
    k["extensionsRequired"] = {ext};
    const std::string glb = MakeGlb(k.dump(), bin);
    const fs::path p = dir / (ext + ".glb");
    std::ofstream(p, std::ios::binary) << glb;
    return p;
  };
  const std::string unknown =
      facemo::testing::ErrorMessage([&] { FaceModel::Load(with_required("EXT_made_up")); });
  EXPECT_NE(unknown.find("EXT_made_up, an extension facemo does not know"), std::string::npos)
      << unknown;
  FaceModel transformed = FaceModel::Load(with_required("KHR_texture_transform"));
  EXPECT_EQ(transformed.target_names().size(),
            FaceModel::Load(kSource / "fixtures/face/default-face.glb").target_names().size());
  // ... and written back with it, valid.
  transformed.WriteGlb(dir / "transformed-out.glb");
  EXPECT_EQ(GlbJson(dir / "transformed-out.glb", nullptr)["extensionsRequired"],
            nlohmann::json({"KHR_texture_transform"}));
  const auto written = Validate(dir / "transformed-out.glb");
  if (written) {
    EXPECT_EQ((*written)["errors"], 0) << written->dump();
  }
}

// gltf-transform (npm @gltf-transform/cli, which ./facemo installs in .tools/) compresses a head
// as artists' delivery pipelines do: "meshopt" (EXT_meshopt_compression over
// KHR_mesh_quantization, vertices reordered), "draco" (KHR_draco_mesh_compression; sequential
// encoding when there are morph targets), "quantize", and "copy" (to a .gltf: buffers and images
// in files beside it). False (the test skips) without it.
bool CompressHead(const std::string& verb, const fs::path& in, const fs::path& out) {
  const fs::path cli = kSource / ".tools/node_modules/.bin/gltf-transform";
  if (!ProgramAvailable("node") || !fs::exists(cli)) return false;
  const auto r = RunProcess({cli.string(), verb, in.string(), out.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.exit_code == 0;
}

// A head's textures re-encoded as web pipelines deliver them: webp and avif by gltf-transform's
// own commands, etc1s and uastc (KTX2, Basis Universal) by tests/synth/ktx2_head.mjs.
bool RetextureHead(const std::string& format, const fs::path& in, const fs::path& out) {
  const fs::path modules = kSource / ".tools/node_modules";
  if (!ProgramAvailable("node") || !fs::exists(modules / ".bin/gltf-transform") ||
      !fs::exists(modules / "ktx2-encoder/package.json"))
    return false;
  const auto r = format == "etc1s" || format == "uastc"
                     ? RunProcess({"env", "NODE_PATH=" + modules.string(), "node",
                                   (kSource / "tests/synth/ktx2_head.mjs").string(), in.string(),
                                   out.string(), format})
                     : RunProcess({(modules / ".bin/gltf-transform").string(), format, in.string(),
                                   out.string()});
  EXPECT_EQ(r.exit_code, 0) << format << ": " << r.err;
  return r.exit_code == 0;
}

#define FACEMO_COMPRESS(verb, in, out) \
  if (!CompressHead(verb, in, out))    \
  GTEST_SKIP() << "node or npm @gltf-transform/cli (in .tools/) is not installed"

// How far a decoded head is from the original: every vertex of every morph mesh, placed in the
// scene (world_from_mesh), with its displacements for the same target names. Vertices are matched
// by index when the order is kept, else (meshopt reorders) to the original's nearest vertex in
// position and displacements together (the closed lips' vertices coincide at rest). In units of
// the whole face's bounding-box diagonal and of the largest displacement of the mesh.
struct HeadDifference {
  double position = 0;  // largest vertex distance / diagonal
  double delta = 0;     // largest displacement difference / largest displacement
  bool same_counts = true;
};

HeadDifference Compare(const FaceModel& original, const FaceModel& decoded) {
  HeadDifference out;
  EXPECT_EQ(original.target_names(), decoded.target_names());
  // Each vertex as one row: its position, then its displacement for every target.
  auto place = [](const FaceMeshGeometry& g) {
    const Eigen::Matrix3d m = g.world_from_mesh.block<3, 3>(0, 0);
    Eigen::MatrixXd rows(g.rest.rows(), 3 * static_cast<Eigen::Index>(1 + g.deltas.size()));
    rows.leftCols(3) = (g.rest.cast<double>() * m.transpose()).rowwise() +
                       g.world_from_mesh.block<3, 1>(0, 3).transpose();
    for (size_t t = 0; t < g.deltas.size(); ++t)
      rows.middleCols(3 * static_cast<Eigen::Index>(t + 1), 3) =
          g.deltas[t].cast<double>() * m.transpose();
    return rows;
  };
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& mesh : original.morph_meshes()) {
    const Eigen::MatrixXd a = place(original.Geometry(mesh));
    lo = lo.cwiseMin(a.leftCols(3).colwise().minCoeff().transpose());
    hi = hi.cwiseMax(a.leftCols(3).colwise().maxCoeff().transpose());
  }
  const double diagonal = (hi - lo).norm();
  for (const auto& mesh : original.morph_meshes()) {
    const auto ga = original.Geometry(mesh), gb = decoded.Geometry(mesh);
    if (ga.rest.rows() != gb.rest.rows() || ga.triangles.size() != gb.triangles.size() ||
        ga.target_names != gb.target_names) {
      out.same_counts = false;
      continue;
    }
    const Eigen::MatrixXd a = place(ga), b = place(gb);
    const Eigen::Index deltas = a.cols() - 3;
    const double largest = std::max(1e-12, a.rightCols(deltas).cwiseAbs().maxCoeff());
    const bool same_order =
        (a.leftCols(3) - b.leftCols(3)).rowwise().norm().maxCoeff() < 1e-2 * diagonal;
    for (Eigen::Index i = 0; i < b.rows(); ++i) {
      Eigen::Index j = i;
      if (!same_order) (a.rowwise() - b.row(i)).rowwise().squaredNorm().minCoeff(&j);
      out.position =
          std::max(out.position, (a.row(j).head(3) - b.row(i).head(3)).norm() / diagonal);
      for (Eigen::Index t = 0; t < deltas / 3; ++t)
        out.delta = std::max(
            out.delta,
            (a.row(j).segment(3 + 3 * t, 3) - b.row(i).segment(3 + 3 * t, 3)).norm() / largest);
    }
  }
  return out;
}

// Compressed heads are decoded (meshoptimizer, Draco) and read as the original was, within what
// the encoders' quantisation keeps; animated and written back, the file is valid with no warning
// the compressed input did not have. The bundled face always; the real head when present.
void ExpectCompressedHeadsRead(const fs::path& source, double position_tolerance,
                               double delta_tolerance) {
  ScratchDir dir;
  const FaceModel original = FaceModel::Load(source);
  for (const std::string verb : {"meshopt", "draco", "quantize"}) {
    SCOPED_TRACE(verb);
    const fs::path compressed = dir / (verb + ".glb");
    ASSERT_TRUE(CompressHead(verb, source, compressed));
    FaceModel head = FaceModel::Load(compressed);
    const std::string ext = verb == "meshopt" ? "EXT_meshopt_compression"
                            : verb == "draco" ? "KHR_draco_mesh_compression"
                                              : "";
    EXPECT_EQ(head.decompressed_extensions(),
              ext.empty() ? std::vector<std::string>{} : std::vector<std::string>{ext});
    const HeadDifference d = Compare(original, head);
    EXPECT_TRUE(d.same_counts);
    EXPECT_LE(d.position, position_tolerance);
    EXPECT_LE(d.delta, delta_tolerance);
    std::cout << source.filename().string() << " " << verb << ": largest vertex error "
              << d.position << " of the diagonal, displacement error " << d.delta
              << " of the largest\n";
    const auto& names = head.target_names();
    Eigen::MatrixXf w = Eigen::MatrixXf::Constant(static_cast<Eigen::Index>(names.size()), 3, 0.5f);
    EXPECT_GT(head.AddWeightsAnimation("test", names, {0.f, 0.5f, 1.f}, w), 0);
    head.WriteGlb(dir / (verb + "-out.glb"));
    const FaceModel back = FaceModel::Load(dir / (verb + "-out.glb"));
    EXPECT_TRUE(back.decompressed_extensions().empty());
    EXPECT_EQ(back.animation_count(), original.animation_count() + 1);
    const HeadDifference again = Compare(head, back);
    EXPECT_EQ(again.position, 0.0);
    EXPECT_EQ(again.delta, 0.0);
    const auto before = Validate(compressed);
    if (!before) continue;
    const auto after = Validate(dir / (verb + "-out.glb"));
    EXPECT_EQ((*after)["errors"], 0) << after->dump();
    for (const auto& [code, count] : (*after)["codes"].items())
      EXPECT_TRUE(before->at("codes").contains(code)) << code << ": " << after->dump();
  }
}

// Tolerances: gltf-transform quantises positions and displacements to 14-16 bits of the scene's
// extent (one step is about 3e-5 of the face's diagonal, 25 um on the real head); the largest
// errors measured are 2.5e-4 of the diagonal and 0.8 % of a mesh's largest displacement (three
// steps on the eyes, whose displacements are small). 1e-3 and 2 % leave room for the encoder's
// rounding and stay far below a vertex matched wrongly (a lip vertex taken for its neighbour
// is off by tens of per cent).
TEST(GltfCompression, TheBundledFaceCompressedByGltfTransformReadsAsTheOriginal) {
  ScratchDir probe;
  FACEMO_COMPRESS("quantize", kSource / "fixtures/face/default-face.glb", probe / "probe.glb");
  ExpectCompressedHeadsRead(kSource / "fixtures/face/default-face.glb", 1e-3, 2e-2);
}

TEST(GltfCompression, ARealHeadCompressedByGltfTransformReadsAsTheOriginal) {
  FACEMO_REQUIRE_SHARED(source, "face/brunette-t.glb");
  ScratchDir probe;
  FACEMO_COMPRESS("quantize", kSource / "fixtures/face/default-face.glb", probe / "probe.glb");
  ExpectCompressedHeadsRead(source, 1e-3, 2e-2);
}

// A real head (brunette-t, its textures first shrunk to 128 pixels so that encoding them costs
// seconds) with its textures in WebP, AVIF and KTX2 (ETC1S and UASTC), as gltf-transform writes
// them: each is read (no texture extension refuses a head), animated and written back valid with
// the extension still required and no validator message the input lacked; the preview decodes
// WebP (drawn as the PNG original is) and draws AVIF and KTX2 in their base colour, saying so.
TEST(TextureFormats, WebpAvifAndKtx2HeadsAreReadAnimatedAndWrittenValid) {
  FACEMO_REQUIRE_SHARED(source, "face/brunette-t.glb");
  ScratchDir dir;
  const fs::path small = dir / "small.glb";
  const fs::path modules = kSource / ".tools/node_modules";
  if (!ProgramAvailable("node") || !fs::exists(modules / ".bin/gltf-transform") ||
      !fs::exists(modules / "ktx2-encoder/package.json"))
    GTEST_SKIP() << "node, npm @gltf-transform/cli or ktx2-encoder (in .tools/) is not installed "
                    "(./facemo installs them)";
  ASSERT_EQ(RunProcess({(kSource / ".tools/node_modules/.bin/gltf-transform").string(), "resize",
                        source.string(), small.string(), "--width", "128", "--height", "128"})
                .exit_code,
            0);
  const FaceModel png = FaceModel::Load(small);
  const std::vector<std::string> names = png.target_names();
  Eigen::VectorXd weights = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  weights(std::find(names.begin(), names.end(), "jawOpen") - names.begin()) = 0.6;
  auto draw = [&](const FaceModel& face, std::string* description) {
    PreviewRenderer r(face, names, 160, "gl");
    *description = r.description();
    cv::Mat image(160, 160, CV_8UC3);
    r.Render(weights, image.data);
    return image;
  };
  std::string png_description;
  const cv::Mat png_image = draw(png, &png_description);
  if (png_description.rfind("OpenGL ES", 0) != 0)
    GTEST_SKIP() << "no OpenGL ES: " << png_description;
  const std::map<std::string, std::pair<std::string, std::string>> formats = {
      {"webp", {"EXT_texture_webp", "image/webp"}},
      {"avif", {"EXT_texture_avif", "image/avif"}},
      {"etc1s", {"KHR_texture_basisu", "image/ktx2"}},
      {"uastc", {"KHR_texture_basisu", "image/ktx2"}}};
  for (const auto& [format, expected] : formats) {
    SCOPED_TRACE(format);
    const auto& [extension, mime] = expected;
    const fs::path head = dir / (format + ".glb");
    ASSERT_TRUE(RetextureHead(format, small, head));
    FaceModel face = FaceModel::Load(head);
    const auto required = face.extensions_required();
    EXPECT_NE(std::find(required.begin(), required.end(), extension), required.end());
    bool found = false;
    for (const auto& m : face.Scene().materials) found |= m.image_mime == mime;
    EXPECT_TRUE(found) << "no material's base colour texture reads as " << mime;
    // Animated and written back: the extension still required, nothing new for the validator.
    Eigen::MatrixXf w = Eigen::MatrixXf::Constant(static_cast<Eigen::Index>(names.size()), 2, 0.3f);
    EXPECT_GT(face.AddWeightsAnimation("test", names, {0.f, 1.f}, w), 0);
    face.WriteGlb(dir / (format + "-out.glb"));
    const FaceModel back = FaceModel::Load(dir / (format + "-out.glb"));
    EXPECT_EQ(back.extensions_required(), required);
    EXPECT_EQ(back.animation_count(), 1);
    if (const auto before = Validate(head)) {
      const auto after = Validate(dir / (format + "-out.glb"));
      EXPECT_EQ((*after)["errors"], 0) << after->dump();
      for (const auto& [code, count] : (*after)["codes"].items())
        EXPECT_TRUE(before->at("codes").contains(code)) << code << ": " << after->dump();
    }
    // The preview: WebP decoded (within its lossy coding of the PNG), the others in their base
    // colour, which the description says.
    std::string description;
    const cv::Mat image = draw(face, &description);
    const double difference = cv::norm(image, png_image, cv::NORM_L1) / (160.0 * 160.0 * 3.0);
    std::printf("%s: mean difference from the PNG head's frame %.2f of 255; %s\n", format.c_str(),
                difference, description.c_str());
    if (format == "webp") {
      EXPECT_EQ(description.find("cannot decode"), std::string::npos) << description;
      EXPECT_LT(difference, 2.0);  // lossy WebP of 128-pixel textures: 0.85 here
    } else {
      EXPECT_NE(description.find("cannot decode (9 " + mime + ")"), std::string::npos)
          << description;
      EXPECT_GT(difference, 1.0);  // the base colour is not the texture
    }
  }
  // A texture extension's image whose bytes are not what it declares: refused, named.
  std::string bin;
  nlohmann::json j = GlbJson(dir / "webp.glb", &bin);
  ASSERT_TRUE(j.contains("images") && !j["images"].empty());
  const size_t view = j["images"][0]["bufferView"];
  const size_t at = j["bufferViews"][view].value("byteOffset", size_t{0});
  for (size_t k = 0; k < 16; ++k) bin[at + k] = 'x';
  std::ofstream(dir / "broken.glb", std::ios::binary) << MakeGlb(j.dump(), bin);
  const std::string m = facemo::testing::ErrorMessage([&] { FaceModel::Load(dir / "broken.glb"); });
  EXPECT_NE(m.find("broken.glb"), std::string::npos) << m;
  EXPECT_NE(m.find("images[0]"), std::string::npos) << m;
  EXPECT_NE(m.find("image/webp"), std::string::npos) << m;
}

// Broken compressed data is named by its field and what the decoder said; nothing is guessed.
TEST(GltfCompression, BrokenCompressedDataNamesTheFieldAndTheDecoder) {
  ScratchDir dir;
  const fs::path face = kSource / "fixtures/face/default-face.glb";
  FACEMO_COMPRESS("meshopt", face, dir / "meshopt.glb");
  ASSERT_TRUE(CompressHead("draco", face, dir / "draco.glb"));
  auto rewrite = [&](const fs::path& in, const std::string& name, auto&& change) {
    std::string bin;
    nlohmann::json j = GlbJson(in, &bin);
    change(j, bin);
    const std::string glb = MakeGlb(j.dump(), bin);
    std::ofstream(dir / name, std::ios::binary) << glb;
    return facemo::testing::ErrorMessage([&] { FaceModel::Load(dir / name); });
  };
  auto first_meshopt_view = [](const nlohmann::json& j) {
    for (size_t i = 0; i < j["bufferViews"].size(); ++i)
      if (j["bufferViews"][i].contains("extensions")) return i;
    return size_t{0};
  };
  // Compressed bytes overwritten: meshoptimizer refuses them.
  std::string m =
      rewrite(dir / "meshopt.glb", "garbled.glb", [&](nlohmann::json& j, std::string& bin) {
        const auto& ext =
            j["bufferViews"][first_meshopt_view(j)]["extensions"]["EXT_meshopt_compression"];
        const size_t at = ext.value("byteOffset", size_t{0});
        for (size_t k = 0; k < ext["byteLength"].get<size_t>(); ++k) bin[at + k] = '\xff';
      });
  EXPECT_NE(m.find("garbled.glb"), std::string::npos) << m;
  EXPECT_NE(m.find("EXT_meshopt_compression"), std::string::npos) << m;
  EXPECT_NE(m.find("a stream it refuses"), std::string::npos) << m;
  // A decoded size no compressed stream can hold: refused before anything is allocated.
  m = rewrite(dir / "meshopt.glb", "huge.glb", [&](nlohmann::json& j, std::string&) {
    auto& view = j["bufferViews"][first_meshopt_view(j)];
    const size_t stride = view["extensions"]["EXT_meshopt_compression"]["byteStride"];
    view["byteLength"] = size_t{1} << 40;
    view["extensions"]["EXT_meshopt_compression"]["count"] = (size_t{1} << 40) / stride;
  });
  EXPECT_NE(m.find("byteLength"), std::string::npos) << m;
  EXPECT_NE(m.find("256 times the compressed bytes"), std::string::npos) << m;
  // A compressed range outside its buffer.
  m = rewrite(dir / "meshopt.glb", "outside.glb", [&](nlohmann::json& j, std::string&) {
    j["bufferViews"][first_meshopt_view(j)]["extensions"]["EXT_meshopt_compression"]["byteOffset"] =
        1 << 30;
  });
  EXPECT_NE(m.find("a range inside buffers[0]"), std::string::npos) << m;
  // A Draco stream overwritten: Draco refuses it.
  m = rewrite(dir / "draco.glb", "draco-garbled.glb", [&](nlohmann::json& j, std::string& bin) {
    const size_t view =
        j["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"];
    const size_t at = j["bufferViews"][view].value("byteOffset", size_t{0});
    for (size_t k = 0; k < 64; ++k) bin[at + k] = static_cast<char>(k * 37);
  });
  EXPECT_NE(m.find("KHR_draco_mesh_compression"), std::string::npos) << m;
  EXPECT_NE(m.find("one Draco refuses"), std::string::npos) << m;
  // Morph targets whose vertex count is not the decoded one.
  m = rewrite(dir / "draco.glb", "draco-targets.glb", [&](nlohmann::json& j, std::string&) {
    const size_t acc = j["meshes"][0]["primitives"][0]["targets"][0]["POSITION"];
    j["accessors"][acc]["count"] = j["accessors"][acc]["count"].get<size_t>() - 1;
  });
  EXPECT_NE(m.find("targets[0].POSITION"), std::string::npos) << m;
  EXPECT_NE(m.find("keeps the vertex order"), std::string::npos) << m;
}

// The performer's layout (the rest shape the default face and brunette-t's file were made from),
// as markers and a rest vector.
std::pair<std::vector<std::string>, Eigen::VectorXd> LayoutRest() {
  const auto& layout = fixtures::MarkerLayout();
  std::vector<std::string> labels;
  Eigen::VectorXd rest(3 * static_cast<Eigen::Index>(layout.size()));
  for (size_t k = 0; k < layout.size(); ++k) {
    labels.push_back(layout[k].label);
    rest.segment<3>(3 * static_cast<Eigen::Index>(k)) = layout[k].neutral_mm;
  }
  return {labels, rest};
}

// The landmarks a user gives (nose tip, eye corners, mouth corners, chin), read from a file's
// vertices.
std::map<std::string, Landmark> LandmarksOf(const std::map<std::string, int>& vertices) {
  std::map<std::string, Landmark> out;
  for (const char* label :
       {"NOSE_TIP", "EYE_IN_L", "EYE_IN_R", "EYE_OUT_L", "EYE_OUT_R", "LCL", "LCR", "CHIN"})
    out[label] = vertices.at(label);
  return out;
}

// How far each placed marker's vertex is from the reference file's vertex for it, mm (the
// mesh's units times `to_mm`), sorted.
std::vector<double> PlacementErrors(const FaceMeshGeometry& g, const std::map<std::string, int>& a,
                                    const std::map<std::string, int>& b, double to_mm) {
  std::vector<double> out;
  for (const auto& [label, v] : b) {
    EXPECT_TRUE(a.count(label)) << label;
    if (!a.count(label)) continue;
    out.push_back((g.rest.row(a.at(label)) - g.rest.row(v)).norm() * to_mm);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The default face carries its marker vertices (made from the layout itself): from eight of them
// as landmarks the other 28 are found exactly.
TEST(MarkerPlacement, RecoversTheDefaultFacesMarkersFromEightLandmarks) {
  const FaceModel face = FaceModel::Load(kSource / "fixtures/face/default-face.glb");
  const auto g = face.Geometry("DefaultFace");
  const auto truth = face.MarkerVertices("DefaultFace");
  const auto [labels, rest] = LayoutRest();
  const auto s = PlaceMarkers(g, labels, rest, LandmarksOf(truth), 5.0, "default-face.glb");
  EXPECT_EQ(s.map.vertices, truth);
  EXPECT_LT(s.similarity_rms_mm, 0.5);
  for (const auto& m : s.markers) EXPECT_LT(m.surface_mm, 1.0) << m.label;
}

// A head exported with an empty jawOpen and a whole-face preset (the VRoid pattern: the default
// face with jawOpen's displacements zeroed and a target "Fcl_ALL_Joy" added): facemo-info names
// the empty target; placement still puts the upper-lip markers above the mouth slit and the lower
// below, and no marker far from the mouth "rides the jaw"; the solve leaves both out, the empty one
// with a still-targets warning naming it, the preset in the report's note.
TEST(EmptyAndPresetTargets, AreNamedAndLeftOutOfPlacementAndTheSolve) {
  ScratchDir dir;
  std::string bin;
  nlohmann::json j = GlbJson(kSource / "fixtures/face/default-face.glb", &bin);
  auto& names = j["meshes"][0]["extras"]["targetNames"];
  auto& targets = j["meshes"][0]["primitives"][0]["targets"];
  auto index_of = [&](const std::string& n) {
    for (size_t k = 0; k < names.size(); ++k)
      if (names[k] == n) return k;
    return names.size();
  };
  {
    const auto& a = j["accessors"][targets[index_of("jawOpen")]["POSITION"].get<size_t>()];
    const auto& v = j["bufferViews"][a["bufferView"].get<size_t>()];
    const size_t at = v.value("byteOffset", size_t{0}) + a.value("byteOffset", size_t{0});
    std::fill(bin.begin() + static_cast<std::ptrdiff_t>(at),
              bin.begin() + static_cast<std::ptrdiff_t>(at + 12 * a["count"].get<size_t>()), '\0');
    j["accessors"][targets[index_of("jawOpen")]["POSITION"].get<size_t>()]["min"] = {0, 0, 0};
    j["accessors"][targets[index_of("jawOpen")]["POSITION"].get<size_t>()]["max"] = {0, 0, 0};
  }
  targets.push_back(targets[index_of("mouthSmile")]);
  names.push_back("Fcl_ALL_Joy");
  j["meshes"][0]["weights"].push_back(0.0);
  const fs::path head = dir / "vroid-like.glb";
  std::ofstream(head, std::ios::binary) << MakeGlb(j.dump(), bin);
  const FaceModel face = FaceModel::Load(head);
  EXPECT_EQ(face.StillTargets(), std::vector<std::string>{"jawOpen"});
  const auto info = facemo::testing::RunFacemo("info", {head.string()});
  EXPECT_NE(info.out.find("1 targets move no vertex (exported empty): jawOpen"), std::string::npos)
      << info.out;
  // Placement from the landmarks: the markers found again, the lips on their sides of the slit.
  const auto g = face.Geometry("DefaultFace");
  const auto truth = face.MarkerVertices("DefaultFace");
  const auto [labels, rest] = LayoutRest();
  const auto placed = PlaceMarkers(g, labels, rest, LandmarksOf(truth), 5.0, "vroid-like.glb");
  EXPECT_EQ(placed.map.vertices, truth);
  for (const auto& m : placed.markers) {
    const bool lower = m.label == "LL" || m.label == "LLL" || m.label == "LLR";
    const bool far =
        m.label == "NOSE_TIP" || m.label == "FOREHEAD" || m.label.rfind("BROW", 0) == 0;
    if (lower) EXPECT_TRUE(m.rides_jaw) << m.label;
    if (far || m.label == "UL" || m.label == "ULL" || m.label == "ULR")
      EXPECT_FALSE(m.rides_jaw) << m.label;
  }
  // The solve: a few frames of the performer's face opening and smiling.
  Eigen::MatrixXd motion(rest.size(), 3);
  for (int f = 0; f < 3; ++f) {
    Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(fixtures::kArticulatorCount);
    Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(fixtures::kExpressionChannelCount);
    a(fixtures::kAperture) = 4.0 * f, e(fixtures::kCornerUp) = 0.4 * f;
    const Eigen::MatrixX3d p = fixtures::FaceInHead(a, e, 0.0);
    for (Eigen::Index k = 0; k < p.rows(); ++k) motion.block<3, 1>(3 * k, f) = p.row(k).transpose();
  }
  std::vector<QualityWarning> warnings;
  const FaceWeights fw =
      MapToFace({head.string(), "", "", ""}, face, labels, rest, motion, 120.0, {}, warnings);
  for (const char* left_out : {"jawOpen", "Fcl_ALL_Joy"})
    EXPECT_EQ(std::find(fw.names.begin(), fw.names.end(), left_out), fw.names.end()) << left_out;
  bool named = false;
  for (const auto& w : warnings)
    named |= w.code == "still-targets" && w.message.find("jawOpen") != std::string::npos;
  EXPECT_TRUE(named);
  EXPECT_NE(fw.note.find("whole-face presets or hide shapes"), std::string::npos) << fw.note;
  EXPECT_NE(fw.note.find("Fcl_ALL_Joy"), std::string::npos) << fw.note;
}

// Markers only on skin: the default face with an "EyeWhite" primitive of the same mesh laid over
// its skin (the same vertices, listed first: the nearest vertex to every marker is then the
// layer's, as an eye's or a mouth interior's vertices can be): placed from landmarks on the skin,
// every marker lands on the skin's primitive, at the skin's vertices; a landmark given on the
// layer is reported off the skin, and the markers stay on it.
TEST(MarkerPlacement, PutsMarkersOnlyOnTheSkinTheLandmarksAreOn) {
  ScratchDir dir;
  std::string bin;
  nlohmann::json j = GlbJson(kSource / "fixtures/face/default-face.glb", &bin);
  nlohmann::json layer = j["meshes"][0]["primitives"][0];
  j["materials"].push_back({{"name", "EyeWhite"}});
  layer["material"] = j["materials"].size() - 1;
  j["meshes"][0]["primitives"].insert(j["meshes"][0]["primitives"].begin(), layer);
  const fs::path head = dir / "layered.glb";
  std::ofstream(head, std::ios::binary) << MakeGlb(j.dump(), bin);
  const FaceModel face = FaceModel::Load(head);
  const auto g = face.Geometry("DefaultFace");
  const int n = static_cast<int>(g.rest.rows() / 2);  // the skin's vertices are n .. 2n - 1
  std::map<std::string, int> truth;
  for (const auto& [label, v] : face.MarkerVertices("DefaultFace")) truth[label] = v + n;
  const auto [labels, rest] = LayoutRest();
  const auto s = PlaceMarkers(g, labels, rest, LandmarksOf(truth), 5.0, "layered.glb");
  EXPECT_EQ(s.skin_primitives, std::vector<int>{1});
  EXPECT_TRUE(s.off_skin.empty());
  EXPECT_EQ(s.map.vertices, truth);
  for (const auto& m : s.markers) {
    EXPECT_EQ(m.primitive, 1) << m.label;
    EXPECT_EQ(m.material, "skin") << m.label;
  }
  // A landmark on the layer: named; the other markers stay on the skin.
  auto landmarks = LandmarksOf(truth);
  landmarks["CHIN"] = truth.at("CHIN") - n;
  const auto off = PlaceMarkers(g, labels, rest, landmarks, 5.0, "layered.glb");
  ASSERT_EQ(off.off_skin.size(), 1u);
  EXPECT_NE(off.off_skin[0].find("CHIN on primitive 0 (material EyeWhite)"), std::string::npos)
      << off.off_skin[0];
  for (const auto& m : off.markers)
    if (m.label != "CHIN") EXPECT_EQ(m.primitive, 1) << m.label;
}

// brunette-t's file was made once by a scratch procedure (eye-mesh centroids, a mouth line); the
// command recovers it from eight of its vertices as landmarks. A few mm: markers between the
// landmarks follow the spline, not the scratch procedure's choices, and the head's vertices are
// 3-6 mm apart around the brows and cheeks.
TEST(MarkerPlacement, RecoversTheRealHeadsFileFromItsLandmarksWithinAFewMm) {
  FACEMO_REQUIRE_SHARED(source, "face/brunette-t.glb");
  const FaceModel face = FaceModel::Load(source);
  const auto file = ReadMarkerVertices(kSource / "fixtures/face/brunette-t.marker-vertices.json");
  const auto g = face.Geometry(file.mesh);
  const auto [labels, rest] = LayoutRest();
  const auto s = PlaceMarkers(g, labels, rest, LandmarksOf(file.vertices), 5.0, "brunette-t");
  const auto errors = PlacementErrors(g, s.map.vertices, file.vertices, 1000.0);
  ASSERT_EQ(errors.size(), 36u);
  const double median = errors[errors.size() / 2], p90 = Percentile(errors, 0.9);
  std::cout << "brunette-t: placed markers from the file's: median " << median << " mm, 90th "
            << p90 << " mm, largest " << errors.back() << " mm\n";
  EXPECT_LE(median, 1.0);
  EXPECT_LE(p90, 6.0);
  EXPECT_LE(errors.back(), 15.0);  // JAW, the marker farthest outside the landmarks
  // Markers on the lower lip and chin ride the jaw, the upper lip and the nose do not.
  for (const auto& m : s.markers) {
    if (m.label == "LL" || m.label == "LLL" || m.label == "CHIN") {
      EXPECT_TRUE(m.rides_jaw) << m.label;
    }
    if (m.label == "UL" || m.label == "ULL" || m.label == "NOSE_TIP") {
      EXPECT_FALSE(m.rides_jaw) << m.label;
    }
  }
  // What the file is for: the retargeting solve recovers a known performance (3 s, a seed the
  // strengths were not chosen on) as well with the placed file as with the scratch one.
  MarkerVertices placed = s.map;
  placed.targets = file.targets;
  const auto perf = fixtures::GenerateArkitPerformance(3.0, 120.0, 23);
  const RecoveryResult scratch =
      EvaluateRecovery(g, file, perf.names, perf.weights, 120.0, 0.25, 23, FitOptions{});
  const RecoveryResult mine =
      EvaluateRecovery(g, placed, perf.names, perf.weights, 120.0, 0.25, 23, FitOptions{});
  std::cout << "weight RMSE: scratch file " << scratch.weight_rmse << ", placed "
            << mine.weight_rmse << "; jawOpen r " << scratch.jaw_open_corr << ", "
            << mine.jaw_open_corr << "\n";
  EXPECT_LE(mine.weight_rmse, 0.05);
  EXPECT_LE(mine.weight_rmse, scratch.weight_rmse + 0.01);
  EXPECT_GE(mine.jaw_open_corr, 0.9);
}

// The bundled face as a VRM head, as VRoid Studio and UniVRM write them: VRM 1.0 expressions bind
// nodes' morph targets with weights 0..1; VRM 0.x blend shape groups bind meshes' with weights
// 0..100 and keep the target names in the primitive's extras. Five expressions: the viseme aa
// (jawOpen and half of mouthOpen), oh (mouthPucker), happy (mouthSmile, 0.6 cheekSquint), blink
// (binary) and a custom browsUp.
fs::path WriteVrmFace(const fs::path& dir, int version) {
  std::string bin;
  nlohmann::json j = GlbJson(kSource / "fixtures/face/default-face.glb", &bin);
  const nlohmann::json names = j["meshes"][0]["extras"]["targetNames"];
  auto target = [&](const std::string& name) {
    for (size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return static_cast<int>(i);
    ADD_FAILURE() << name;
    return 0;
  };
  int node = 0;
  for (size_t i = 0; i < j["nodes"].size(); ++i)
    if (j["nodes"][i].value("mesh", -1) == 0) node = static_cast<int>(i);
  const std::vector<
      std::tuple<std::string, std::string, std::vector<std::pair<std::string, double>>, bool>>
      groups = {{"aa", "a", {{"jawOpen", 1.0}, {"mouthOpen", 0.5}}, false},
                {"oh", "o", {{"mouthPucker", 1.0}}, false},
                {"happy", "joy", {{"mouthSmile", 1.0}, {"cheekSquint", 0.6}}, false},
                {"blink", "blink", {{"eyeBlink", 1.0}}, true},
                {"browsUp", "unknown", {{"browInnerUp", 1.0}, {"browOuterUp", 1.0}}, false}};
  const nlohmann::json meta = {{"name", "facemo default face"},
                               {"version", "1"},
                               {"authors", {"facemo tests"}},
                               {"licenseUrl", "https://vrm.dev/licenses/1.0/"}};
  if (version == 1) {
    nlohmann::json preset = nlohmann::json::object(), custom = nlohmann::json::object();
    for (const auto& [name, v0, binds, binary] : groups) {
      nlohmann::json e = {{"isBinary", binary}, {"morphTargetBinds", nlohmann::json::array()}};
      for (const auto& [t, w] : binds)
        e["morphTargetBinds"].push_back({{"node", node}, {"index", target(t)}, {"weight", w}});
      (v0 == "unknown" ? custom : preset)[name] = e;
    }
    j["extensions"]["VRMC_vrm"] = {{"specVersion", "1.0"},
                                   {"meta", meta},
                                   {"humanoid", {{"humanBones", {{"head", {{"node", node}}}}}}},
                                   {"expressions", {{"preset", preset}, {"custom", custom}}}};
    j["extensionsUsed"] = {"VRMC_vrm"};
  } else {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& [name, v0, binds, binary] : groups) {
      nlohmann::json g = {{"name", name},
                          {"presetName", v0},
                          {"isBinary", binary},
                          {"binds", nlohmann::json::array()},
                          {"materialValues", nlohmann::json::array()}};
      for (const auto& [t, w] : binds)
        g["binds"].push_back({{"mesh", 0}, {"index", target(t)}, {"weight", 100 * w}});
      list.push_back(g);
    }
    j["extensions"]["VRM"] = {{"specVersion", "0.0"},
                              {"meta", {{"title", "facemo default face"}}},
                              {"blendShapeMaster", {{"blendShapeGroups", list}}}};
    j["extensionsUsed"] = {"VRM"};
    // UniVRM keeps the names on the primitive.
    j["meshes"][0]["primitives"][0]["extras"]["targetNames"] = names;
    j["meshes"][0].erase("extras");
  }
  const fs::path out = dir / ("face-vrm" + std::to_string(version) + ".vrm");
  std::ofstream(out, std::ios::binary) << MakeGlb(j.dump(), bin);
  return out;
}

// facemo-face place end to end: the file it writes is what synthesis reads; bad input exits 1
// naming what is wrong and leaves no file.
TEST(FaceTool, PlaceWritesAMarkerVertexFileAndRefusesBadInput) {
  ScratchDir dir;
  const auto [labels, rest] = LayoutRest();
  learn::KeyVisemes keys;
  keys.markers = labels;
  keys.table = DefaultVisemeTable();
  keys.neutral_mean_mm = rest;
  keys.visemes["sil"].mean_mm = rest;
  keys.visemes["sil"].samples = 1;
  keys.Write(dir / "key-visemes.json");
  const fs::path face = kSource / "fixtures/face/default-face.glb";
  const auto truth = FaceModel::Load(face).MarkerVertices("DefaultFace");
  std::vector<std::string> args = {"place", "--face", face.string(), "--visemes",
                                   (dir / "key-visemes.json").string()};
  for (const auto& [label, where] : LandmarksOf(truth))
    args.push_back("--landmark=" + label + "=" + std::to_string(std::get<int>(where)));
  auto with = [&](std::vector<std::string> more, const std::string& out) {
    std::vector<std::string> a = args;
    a.insert(a.end(), more.begin(), more.end());
    a.push_back("-o");
    a.push_back((dir / out).string());
    return facemo::testing::RunFacemo("face", a);
  };
  const auto ok = with({}, "placed.json");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.err.find("36 markers on mesh DefaultFace"), std::string::npos) << ok.err;
  const auto map = ReadMarkerVertices(dir / "placed.json");
  EXPECT_EQ(map.vertices, truth);
  EXPECT_EQ(map.mesh, "DefaultFace");
  EXPECT_EQ(map.targets, FaceModel::Load(face).target_names());  // no viseme_* to leave out
  // On a VRM head the file names its expressions, which synthesis then fits and animates.
  std::vector<std::string> vrm_args = args;
  vrm_args[2] = WriteVrmFace(dir.path(), 1).string();
  vrm_args.insert(vrm_args.end(), {"-o", (dir / "vrm.json").string()});
  const auto vrm = facemo::testing::RunFacemo("face", vrm_args);
  ASSERT_EQ(vrm.exit_code, 0) << vrm.err;
  EXPECT_EQ(ReadMarkerVertices(dir / "vrm.json").targets,
            (std::vector<std::string>{"aa", "blink", "happy", "oh", "browsUp"}));
  const auto again = with({}, "placed.json");
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_NE(again.err.find("nothing is overwritten"), std::string::npos) << again.err;
  const struct {
    std::vector<std::string> more;
    int exit_code;
    std::string message;
  } bad[] = {
      {{"--landmark", "NOSE_TIP=99999"}, 1, "vertex 99999 is not in mesh DefaultFace"},
      {{"--landmark", "NOSE_TIP=5,5,5"}, 1, "off the surface of mesh DefaultFace"},
      {{"--landmark", "NOSE=3"}, 1, "landmark NOSE is not a marker of the key visemes"},
      {{"--landmark", "NOSE_TIP=" + std::to_string(truth.at("CHIN"))}, 1, "are the same point"},
      {{"--landmark", "NOSE_TIP=three"}, 2, "expected a vertex index"},
      {{"--mesh", "Teeth"}, 1, "--mesh Teeth is not a mesh with morph targets"},
      {{"--targets", "smile"}, 1, "--targets smile is not a morph target"},
  };
  for (const auto& c : bad) {
    // The first NOSE_TIP wins in the list; the bad one replaces it here.
    std::vector<std::string> a;
    for (const auto& x : args)
      if (x.rfind("--landmark=NOSE_TIP=", 0) != 0) a.push_back(x);
    a.insert(a.end(), c.more.begin(), c.more.end());
    if (c.more[0] != "--landmark")
      a.push_back("--landmark=NOSE_TIP=" + std::to_string(truth.at("NOSE_TIP")));
    a.push_back("-o");
    a.push_back((dir / "bad.json").string());
    const auto r = facemo::testing::RunFacemo("face", a);
    EXPECT_EQ(r.exit_code, c.exit_code) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "bad.json")) << c.message;
  }
  const auto few = facemo::testing::RunFacemo(
      "face",
      {"place", "--face", face.string(), "--visemes", (dir / "key-visemes.json").string(),
       "--landmark", "NOSE_TIP=1", "--landmark", "CHIN=2", "-o", (dir / "few.json").string()});
  EXPECT_EQ(few.exit_code, 2) << few.err;
  EXPECT_NE(few.err.find("at least 4 landmarks"), std::string::npos) << few.err;
  std::ofstream(dir / "plain.gltf")
      << R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}]})";
  std::vector<std::string> plain = args;
  plain[2] = (dir / "plain.gltf").string();
  plain.insert(plain.end(), {"-o", (dir / "plain.json").string()});
  const auto no_targets = facemo::testing::RunFacemo("face", plain);
  EXPECT_EQ(no_targets.exit_code, 1) << no_targets.err;
  EXPECT_NE(no_targets.err.find("plain.gltf"), std::string::npos) << no_targets.err;
  EXPECT_FALSE(fs::exists(dir / "plain.json"));
}

TEST(VrmHeads, ExpressionsAreReadAnimatedAndWrittenValid) {
  ScratchDir dir;
  const FaceModel plain = FaceModel::Load(kSource / "fixtures/face/default-face.glb");
  const auto base = plain.Geometry("DefaultFace");
  auto delta = [&](const std::string& name) {
    const auto i = std::find(base.target_names.begin(), base.target_names.end(), name) -
                   base.target_names.begin();
    return base.deltas[static_cast<size_t>(i)];
  };
  for (int version : {0, 1}) {
    SCOPED_TRACE("VRM " + std::to_string(version));
    const fs::path vrm = WriteVrmFace(dir.path(), version);
    FaceModel face = FaceModel::Load(vrm);
    EXPECT_EQ(face.expressions_source(), version == 1 ? "VRM 1.0" : "VRM 0.x");
    std::set<std::string> names;
    for (const auto& e : face.expressions()) names.insert(e.name);
    EXPECT_EQ(names, (std::set<std::string>{"aa", "oh", "happy", "blink", "browsUp"}));
    EXPECT_EQ(face.target_names(), plain.target_names());  // VRM 0.x: from the primitive
    const auto info = facemo::testing::RunFacemo("info", {vrm.string()});
    EXPECT_EQ(info.exit_code, 0) << info.err;
    EXPECT_NE(info.out.find(std::string("expressions  ") + (version == 1 ? "VRM 1.0" : "VRM 0.x") +
                            ", 5 (binds): "),
              std::string::npos)
        << info.out;
    EXPECT_NE(info.out.find("aa (2)"), std::string::npos) << info.out;
    // The expressions follow the targets as deltas: each the weighted sum of its binds'.
    const auto g = face.Geometry("DefaultFace");
    EXPECT_EQ(g.own_targets, base.target_names.size());
    ASSERT_EQ(g.target_names.size(), base.target_names.size() + 5);
    const auto aa = std::find(g.target_names.begin(), g.target_names.end(), "aa");
    ASSERT_NE(aa, g.target_names.end());
    const Eigen::MatrixX3f want = delta("jawOpen") + 0.5f * delta("mouthOpen");
    EXPECT_LT((g.deltas[static_cast<size_t>(aa - g.target_names.begin())] - want).norm(), 1e-6f);
    // Animated by expression: the written weights are the binds' (aa 0.6: jawOpen 0.6 and
    // mouthOpen 0.3; happy 0.5: mouthSmile 0.5, cheekSquint 0.3).
    Eigen::MatrixXf w(2, 2);
    w << 0.6f, 0.6f, 0.5f, 0.5f;
    EXPECT_EQ(face.AddWeightsAnimation("speech", {"aa", "happy"}, {0.f, 1.f}, w), 2);
    const fs::path out = dir / ("out" + std::to_string(version) + ".vrm");
    face.WriteGlb(out);
    std::string bin;
    const nlohmann::json j = GlbJson(out, &bin);
    EXPECT_TRUE(j["extensions"].contains(version == 1 ? "VRMC_vrm" : "VRM"));
    const auto& sampler = j["animations"].back()["samplers"][0];
    const auto& acc = j["accessors"][sampler["output"].get<size_t>()];
    const auto& view = j["bufferViews"][acc["bufferView"].get<size_t>()];
    std::vector<float> values(acc["count"].get<size_t>());
    std::memcpy(
        values.data(),
        bin.data() + view.value("byteOffset", size_t{0}) + acc.value("byteOffset", size_t{0}),
        values.size() * 4);
    const size_t n = base.target_names.size();
    auto at = [&](const std::string& t) {
      return values[static_cast<size_t>(
          std::find(base.target_names.begin(), base.target_names.end(), t) -
          base.target_names.begin())];
    };
    EXPECT_EQ(values.size(), 2 * n);
    EXPECT_FLOAT_EQ(at("jawOpen"), 0.6f);
    EXPECT_FLOAT_EQ(at("mouthOpen"), 0.3f);
    EXPECT_FLOAT_EQ(at("mouthSmile"), 0.5f);
    EXPECT_FLOAT_EQ(at("cheekSquint"), 0.3f);
    EXPECT_FLOAT_EQ(at("eyeBlink"), 0.0f);
    const auto before = Validate(vrm);
    if (!before) continue;
    const auto after = Validate(out);
    EXPECT_EQ((*after)["errors"], 0) << after->dump();
    EXPECT_EQ((*before)["codes"], (*after)["codes"]) << before->dump() << after->dump();
  }
}

// The fit drives a VRM head by its expressions: markers made by aa 0.6 and happy 0.4 are fitted
// back by those two, which is what VRM runtimes then play.
TEST(VrmHeads, TheFitRecoversExpressionWeights) {
  ScratchDir dir;
  const FaceModel face = FaceModel::Load(WriteVrmFace(dir.path(), 1));
  const auto g = face.Geometry("DefaultFace");
  const auto vertices = face.MarkerVertices("DefaultFace");
  const auto [labels, rest] = LayoutRest();
  MarkerVertices map;
  map.mesh = "DefaultFace";
  map.vertices = vertices;
  map.targets = {"aa", "oh", "happy", "blink", "browsUp"};
  FitOptions plain;
  plain.priors = false;
  const FaceFit fit = PrepareFaceFit(g, map, labels, rest, plain);
  auto column = [&](const std::string& name) {
    return static_cast<size_t>(std::find(g.target_names.begin(), g.target_names.end(), name) -
                               g.target_names.begin());
  };
  // The markers: the vertices under them at aa 0.6 + happy 0.4, in the layout's frame (mm).
  const Eigen::MatrixX3f moved =
      g.rest + 0.6f * g.deltas[column("aa")] + 0.4f * g.deltas[column("happy")];
  // The default face is the layout in metres: markers = vertex * 1000.
  Eigen::MatrixXd markers(rest.size(), 1);
  markers.col(0) = rest;
  for (const auto& [label, v] : vertices) {
    const auto k = std::find(labels.begin(), labels.end(), label) - labels.begin();
    markers.block<3, 1>(3 * k, 0) =
        rest.segment<3>(3 * k) + 1000.0 * (moved.row(v) - g.rest.row(v)).transpose().cast<double>();
  }
  const Eigen::MatrixXd w = FitFaceWeights(fit, markers, 120.0);
  auto solved = [&](const std::string& name) {
    return w(std::find(fit.targets.begin(), fit.targets.end(), name) - fit.targets.begin(), 0);
  };
  EXPECT_NEAR(solved("aa"), 0.6, 0.02);
  EXPECT_NEAR(solved("happy"), 0.4, 0.02);
  EXPECT_NEAR(solved("oh"), 0.0, 0.02);
  // A bind to a target the mesh does not have names its field.
  std::string bin;
  nlohmann::json j = GlbJson(WriteVrmFace(dir.path(), 1), &bin);
  j["extensions"]["VRMC_vrm"]["expressions"]["preset"]["aa"]["morphTargetBinds"][0]["index"] = 99;
  std::ofstream(dir / "bad.vrm", std::ios::binary) << MakeGlb(j.dump(), bin);
  const std::string m = facemo::testing::ErrorMessage([&] { FaceModel::Load(dir / "bad.vrm"); });
  EXPECT_NE(m.find("bad.vrm"), std::string::npos) << m;
  EXPECT_NE(m.find("expressions.preset.aa.morphTargetBinds[0].index"), std::string::npos) << m;
}

// A head as a .gltf with its buffer and textures in files beside it (gltf-transform copy), and
// with its buffer in a data URI: read, animated and written as one GLB that holds everything
// (buffers merged, every texture a buffer view with its bytes unchanged), valid with no validator
// message the input did not have.
void ExpectGltfWrittenAsOneGlb(const fs::path& head) {
  ScratchDir dir;
  const fs::path gltf = dir / "split/head.gltf";
  fs::create_directories(gltf.parent_path());
  ASSERT_TRUE(CompressHead("copy", head, gltf));
  std::set<std::string> textures;
  for (const auto& e : fs::directory_iterator(gltf.parent_path()))
    if (e.path().extension() == ".png" || e.path().extension() == ".jpg")
      textures.insert(facemo::testing::ReadFileBytes(e.path()));
  const FaceModel original = FaceModel::Load(head);
  FaceModel face = FaceModel::Load(gltf);
  const auto names = face.target_names();
  Eigen::MatrixXf w = Eigen::MatrixXf::Constant(static_cast<Eigen::Index>(names.size()), 2, 0.3f);
  EXPECT_GT(face.AddWeightsAnimation("test", names, {0.f, 1.f}, w), 0);
  face.WriteGlb(dir / "out.glb");
  std::string bin;
  const nlohmann::json j = GlbJson(dir / "out.glb", &bin);
  EXPECT_EQ(j["buffers"].size(), 1u);
  EXPECT_FALSE(j["buffers"][0].contains("uri"));
  std::set<std::string> embedded;
  for (const auto& image : j.value("images", nlohmann::json::array())) {
    EXPECT_FALSE(image.contains("uri")) << image.dump();
    const auto& v = j["bufferViews"][image["bufferView"].get<size_t>()];
    embedded.insert(bin.substr(v.value("byteOffset", size_t{0}), v["byteLength"].get<size_t>()));
  }
  EXPECT_EQ(embedded, textures);
  const FaceModel back = FaceModel::Load(dir / "out.glb");
  for (const auto& mesh : original.morph_meshes())
    EXPECT_TRUE(back.Geometry(mesh).rest.isApprox(original.Geometry(mesh).rest)) << mesh;
  // The buffer as a data URI in the .gltf itself.
  nlohmann::json inline_gltf = nlohmann::json::parse(facemo::testing::ReadFileBytes(gltf));
  const std::string data = facemo::testing::ReadFileBytes(
      gltf.parent_path() / inline_gltf["buffers"][0]["uri"].get<std::string>());
  inline_gltf["buffers"][0]["uri"] =
      "data:application/octet-stream;base64," +
      tinygltf::base64_encode(reinterpret_cast<const unsigned char*>(data.data()),
                              static_cast<unsigned int>(data.size()));
  std::ofstream(gltf.parent_path() / "inline.gltf") << inline_gltf.dump();
  FaceModel from_uri = FaceModel::Load(gltf.parent_path() / "inline.gltf");
  from_uri.WriteGlb(dir / "inline.glb");
  EXPECT_TRUE(FaceModel::Load(dir / "inline.glb")
                  .Geometry(original.morph_meshes()[0])
                  .rest.isApprox(original.Geometry(original.morph_meshes()[0]).rest));
  const auto before = Validate(gltf);
  if (!before) return;
  for (const char* out : {"out.glb", "inline.glb"}) {
    const auto after = Validate(dir / out);
    EXPECT_EQ((*after)["errors"], 0) << out << after->dump();
    for (const auto& [code, count] : (*after)["codes"].items())
      EXPECT_TRUE(before->at("codes").contains(code)) << out << " " << code << after->dump();
  }
}

TEST(GltfExport, TheBundledFaceAsGltfWithAnExternalBufferIsWrittenAsOneValidGlb) {
  ScratchDir probe;
  FACEMO_COMPRESS("copy", kSource / "fixtures/face/default-face.glb", probe / "probe.gltf");
  ExpectGltfWrittenAsOneGlb(kSource / "fixtures/face/default-face.glb");
}

TEST(GltfExport, ARealHeadAsGltfWithExternalTexturesIsWrittenAsOneValidGlb) {
  FACEMO_REQUIRE_SHARED(source, "face/brunette-t.glb");
  ScratchDir probe;
  FACEMO_COMPRESS("copy", kSource / "fixtures/face/default-face.glb", probe / "probe.gltf");
  ExpectGltfWrittenAsOneGlb(source);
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
