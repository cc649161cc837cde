// The preview's OpenGL ES renderer (synth/render_gl.h) on a scene built to know what every pixel
// must show: a blue backdrop drawn after a textured card in front of it (so only a depth test
// keeps the card in front), the card's texture red on its left half and green on its right, and a
// morph target that moves the card down out of the middle. Then the bundled face and a real head
// (brunette-t) through both renderers, frames differing where the mouth moves.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "core/face_model.h"
#include "synth/frames.h"
#include "synth/preview.h"
#include "tests/support/testing.h"

namespace facemo::synth {
namespace {

namespace fs = std::filesystem;
const fs::path kSource = FACEMO_SOURCE_DIR;

int AppendUvAccessor(tinygltf::Model& m, const std::vector<float>& uv) {
  auto& data = m.buffers[0].data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = uv.size() * sizeof(float);
  view.target = TINYGLTF_TARGET_ARRAY_BUFFER;
  const auto* bytes = reinterpret_cast<const unsigned char*>(uv.data());
  data.insert(data.end(), bytes, bytes + view.byteLength);
  m.bufferViews.push_back(view);
  tinygltf::Accessor a;
  a.bufferView = static_cast<int>(m.bufferViews.size() - 1);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = uv.size() / 2;
  a.type = TINYGLTF_TYPE_VEC2;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

// A square of half-size h at depth z, as two triangles, with a morph target moving it by dy.
int AppendCard(tinygltf::Model& m, const std::string& name, double h, double z, double dy,
               int material, bool textured) {
  Eigen::MatrixXf p(4, 3);
  p << -h, -h, z, h, -h, z, h, h, z, -h, h, z;
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = AppendFloatAccessor(m, p, TINYGLTF_TARGET_ARRAY_BUFFER);
  // glTF's texture coordinates: u to the right, v down from the image's top.
  if (textured) prim.attributes["TEXCOORD_0"] = AppendUvAccessor(m, {0, 1, 1, 1, 1, 0, 0, 0});
  prim.indices = AppendIndexAccessor(m, {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)});
  prim.material = material;
  tinygltf::Mesh mesh;
  mesh.name = name;
  if (dy != 0) {
    Eigen::MatrixXf d = Eigen::MatrixXf::Zero(4, 3);
    d.col(1).setConstant(static_cast<float>(dy));
    prim.targets.push_back({{"POSITION", AppendFloatAccessor(m, d, TINYGLTF_TARGET_ARRAY_BUFFER)}});
    mesh.weights = {0.0};
    tinygltf::Value::Array names = {tinygltf::Value(std::string("jawOpen"))};
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    mesh.extras = tinygltf::Value(extras);
  }
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  tinygltf::Node node;
  node.name = name;
  node.mesh = static_cast<int>(m.meshes.size() - 1);
  m.nodes.push_back(node);
  return static_cast<int>(m.nodes.size() - 1);
}

FaceModel CardScene() {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.buffers.emplace_back();
  // The texture: 2 x 1 pixels, red then green (PNG, as heads carry them).
  cv::Mat texture(1, 2, CV_8UC3);
  texture.at<cv::Vec3b>(0, 0) = {0, 0, 255};  // BGR
  texture.at<cv::Vec3b>(0, 1) = {0, 255, 0};
  std::vector<uchar> png;
  cv::imencode(".png", texture, png);
  tinygltf::Image image;
  image.mimeType = "image/png";
  image.image.assign(png.begin(), png.end());
  m.images.push_back(image);
  tinygltf::Texture tex;
  tex.source = 0;
  m.textures.push_back(tex);
  tinygltf::Material card, backdrop;
  card.pbrMetallicRoughness.baseColorTexture.index = 0;
  backdrop.pbrMetallicRoughness.baseColorFactor = {0.0, 0.0, 1.0, 1.0};
  m.materials = {card, backdrop};
  tinygltf::Scene scene;
  scene.nodes = {AppendCard(m, "card", 0.5, 0.5, -1.0, 0, true),
                 AppendCard(m, "backdrop", 3.0, 0.0, 0.0, 1, false)};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  return FaceModel::FromModel(std::move(m), "cards.glb");
}

cv::Vec3b Pixel(const std::vector<unsigned char>& bgr, int size, double x, double y) {
  const int c = static_cast<int>(x * size), r = static_cast<int>(y * size);
  const unsigned char* p = &bgr[static_cast<size_t>((r * size + c) * 3)];
  return {p[0], p[1], p[2]};
}

// Dominant channel: one clearly above the other two (lighting scales all three together).
bool Is(const cv::Vec3b& bgr, int channel) {
  for (int k = 0; k < 3; ++k)
    if (k != channel && !(bgr[channel] > 2 * bgr[k] + 20)) return false;
  return true;
}

#define FACEMO_REQUIRE_GL(renderer)                                                            \
  if ((renderer).description().rfind("OpenGL ES", 0) != 0)                                     \
  GTEST_SKIP() << "no OpenGL ES context here (Mesa's libegl-mesa0 and libgl1-mesa-dri, which " \
                  "./facemo installs): "                                                       \
               << (renderer).description()

TEST(GlRenderer, DepthTestedTexturedAndMorphed) {
  const FaceModel scene = CardScene();
  const std::vector<std::string> names = {"jawOpen"};
  const int size = 128;
  PreviewRenderer gl(scene, names, size, "gl");
  FACEMO_REQUIRE_GL(gl);
  std::vector<unsigned char> rest(size * size * 3), moved(size * size * 3), again(size * size * 3);
  gl.Render(Eigen::VectorXd::Zero(1), rest.data());
  gl.Render(Eigen::VectorXd::Zero(1), again.data());
  EXPECT_EQ(rest, again);  // deterministic
  // The camera frames what moves (the card) with 40 % room: the card spans the middle 70 %.
  EXPECT_TRUE(Is(Pixel(rest, size, 0.3, 0.5), 2)) << Pixel(rest, size, 0.3, 0.5);      // red half
  EXPECT_TRUE(Is(Pixel(rest, size, 0.7, 0.5), 1)) << Pixel(rest, size, 0.7, 0.5);      // green half
  EXPECT_TRUE(Is(Pixel(rest, size, 0.05, 0.05), 0)) << Pixel(rest, size, 0.05, 0.05);  // backdrop
  // jawOpen 1 moves the card down by its own height: the middle shows the backdrop, the card's
  // lower part has gone below the frame, its upper part is in the lower half.
  gl.Render(Eigen::VectorXd::Ones(1), moved.data());
  EXPECT_TRUE(Is(Pixel(moved, size, 0.3, 0.3), 0)) << Pixel(moved, size, 0.3, 0.3);
  EXPECT_TRUE(Is(Pixel(moved, size, 0.3, 0.9), 2)) << Pixel(moved, size, 0.3, 0.9);
  // The sketch renderer draws the morphable meshes only, without texture: no backdrop, no red.
  PreviewRenderer sketch(scene, names, size, "sketch");
  std::vector<unsigned char> flat(size * size * 3);
  sketch.Render(Eigen::VectorXd::Zero(1), flat.data());
  EXPECT_FALSE(Is(Pixel(flat, size, 0.3, 0.5), 2)) << Pixel(flat, size, 0.3, 0.5);
  EXPECT_THROW(PreviewRenderer(scene, names, size, "raytrace"), UsageError);
}

// How many pixels differ (any channel by more than 24) between two frames.
double ChangedFraction(const std::vector<unsigned char>& a, const std::vector<unsigned char>& b) {
  size_t changed = 0;
  for (size_t i = 0; i < a.size(); i += 3) {
    int d = 0;
    for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(int(a[i + k]) - int(b[i + k])));
    changed += d > 24;
  }
  return static_cast<double>(changed) / static_cast<double>(a.size() / 3);
}

TEST(GlRenderer, RealHeadWithItsTexturesOpensItsMouth) {
  FACEMO_REQUIRE_SHARED(path, "face/brunette-t.glb");
  const FaceModel face = FaceModel::Load(path);
  const auto& names = face.target_names();
  const int size = 256;
  PreviewRenderer gl(face, names, size, "gl");
  FACEMO_REQUIRE_GL(gl);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  std::vector<unsigned char> rest(size * size * 3), open(size * size * 3);
  gl.Render(w, rest.data());
  w(std::find(names.begin(), names.end(), "jawOpen") - names.begin()) = 1.0;
  gl.Render(w, open.data());
  // The jaw moves a few percent of the frame, nothing else does.
  const double changed = ChangedFraction(rest, open);
  EXPECT_GT(changed, 0.005);
  EXPECT_LT(changed, 0.2);
  // Its textures, eyes, hair and clothes are drawn: more distinct colours than the sketch's flat
  // shading of fixed mesh colours gives.
  auto colours = [](const std::vector<unsigned char>& img) {
    std::set<int> c;
    for (size_t i = 0; i < img.size(); i += 3)
      c.insert((img[i] >> 3) << 10 | (img[i + 1] >> 3) << 5 | (img[i + 2] >> 3));
    return c.size();
  };
  PreviewRenderer sketch(face, names, size, "sketch");
  std::vector<unsigned char> flat(size * size * 3);
  sketch.Render(w, flat.data());
  std::cerr << "distinct colours: gl " << colours(open) << ", sketch " << colours(flat) << "\n";
  EXPECT_GT(colours(open), 2 * colours(flat));
}

TEST(WeightsCsv, ReadsWhatSynthWritesAndInterpolates) {
  facemo::testing::ScratchDir dir;
  {
    std::ofstream(dir / "w.csv") << "time_s,jawOpen,mouthSmileLeft\r\n0.000000,0.00000,0.50000\r\n"
                                    "0.100000,0.40000,0.25000\r\n\r\n";
  }
  const WeightCurves w = ReadWeightsCsv(dir / "w.csv");
  EXPECT_EQ(w.names, (std::vector<std::string>{"jawOpen", "mouthSmileLeft"}));
  ASSERT_EQ(w.times_s.size(), 2u);
  EXPECT_NEAR(w.At(0.025)(0), 0.1, 1e-12);
  EXPECT_NEAR(w.At(0.025)(1), 0.4375, 1e-12);
  EXPECT_EQ(w.At(-1)(0), 0.0);  // held at the ends
  EXPECT_EQ(w.At(5)(1), 0.25);
}

}  // namespace
}  // namespace facemo::synth
