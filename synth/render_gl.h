// The face drawn by OpenGL ES 3 through EGL with no window (Mesa's surfaceless platform: llvmpipe
// on a machine without a GPU, the GPU's driver where there is one): every mesh of the head with
// its base colour and texture, depth-tested, smooth-shaded (normals from the morphed surface),
// lit by a key and a fill light over a sky/ground ambient, 4x multisampled. The camera looks at
// the face from the front (glTF's +Z), framed on what the morph targets move, as the viewer
// (synth/viewer.h) frames it.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/face_model.h"

namespace facemo::synth {

class FaceRenderer {
 public:
  // weight_names: the rows of the weights Render takes (a primitive's target takes the row of its
  // name). Throws facemo::Error when no EGL display or OpenGL ES 3 context can be made, naming
  // what is missing, or when the scene has nothing to draw.
  FaceRenderer(FaceScene scene, const std::vector<std::string>& weight_names, int width,
               int height);
  ~FaceRenderer();
  FaceRenderer(const FaceRenderer&) = delete;
  FaceRenderer& operator=(const FaceRenderer&) = delete;

  // One frame at the given weights into bgr (height x width x 3, top row first).
  void Render(const Eigen::VectorXd& weights, unsigned char* bgr);
  // GL_RENDERER and GL_VERSION, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), OpenGL ES 3.2 Mesa 22.3.6".
  const std::string& description() const;

  struct Impl;  // the EGL context, GL objects and the scene (render_gl.cc)

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace facemo::synth
