#include "synth/render_gl.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace facemo::synth {
namespace {

constexpr const char* kVertexShader = R"(#version 300 es
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
uniform mat4 u_clip_from_mesh;
uniform mat4 u_world_from_mesh;
uniform mat3 u_normal_matrix;
out vec3 v_normal;
out vec3 v_world;
out vec2 v_uv;
void main() {
  v_world = (u_world_from_mesh * vec4(a_position, 1.0)).xyz;
  v_normal = u_normal_matrix * a_normal;
  v_uv = a_uv;
  gl_Position = u_clip_from_mesh * vec4(a_position, 1.0);
}
)";

// Base colour (factor x sRGB texture, linearised by the texture format), Lambert from a key and a
// fill light, a sky/ground ambient, a little Blinn-Phong highlight; gamma-encoded output. Faces
// are lit on the side the camera sees (glTF's single-sided default is not culled: inner surfaces
// of mouths and eyelids are drawn as the file has them).
constexpr const char* kFragmentShader = R"(#version 300 es
precision highp float;
in vec3 v_normal;
in vec3 v_world;
in vec2 v_uv;
uniform vec4 u_base_colour;
uniform sampler2D u_texture;
uniform bool u_textured;
uniform int u_alpha_mode;  // 0 opaque, 1 mask, 2 blend
uniform float u_alpha_cutoff;
uniform vec3 u_eye;
out vec4 colour;
void main() {
  vec4 c = u_base_colour;
  if (u_textured) c *= texture(u_texture, v_uv);
  if (u_alpha_mode == 1 && c.a < u_alpha_cutoff) discard;
  vec3 n = normalize(v_normal);
  vec3 v = normalize(u_eye - v_world);
  if (dot(n, v) < 0.0) n = -n;
  vec3 key = normalize(vec3(0.4, 0.6, 1.0));
  vec3 fill = normalize(vec3(-0.7, 0.1, 0.7));
  float diffuse = 0.85 * max(dot(n, key), 0.0) + 0.3 * max(dot(n, fill), 0.0);
  vec3 ambient = mix(vec3(0.16, 0.14, 0.13), vec3(0.32, 0.34, 0.38), 0.5 + 0.5 * n.y);
  float highlight = 0.10 * pow(max(dot(n, normalize(key + v)), 0.0), 40.0);
  vec3 lit = c.rgb * (ambient + diffuse) + vec3(highlight);
  colour = vec4(pow(clamp(lit, 0.0, 1.0), vec3(1.0 / 2.2)), u_alpha_mode == 2 ? c.a : 1.0);
}
)";

std::string EglError(const std::string& what) {
  char code[16];
  std::snprintf(code, sizeof code, "0x%04x", static_cast<unsigned>(eglGetError()));
  return what + " (EGL error " + code + ")";
}

GLuint Compile(GLenum kind, const char* source) {
  const GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw Error(std::string("preview renderer: the shader does not compile: ") + log);
  }
  return s;
}

// Vertices at the same place share a normal, so that seams of the texture layout do not show.
std::vector<int> WeldMap(const Eigen::MatrixX3f& p) {
  std::map<std::array<float, 3>, int> first;
  std::vector<int> weld(static_cast<size_t>(p.rows()));
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const auto [it, inserted] =
        first.emplace(std::array<float, 3>{p(i, 0), p(i, 1), p(i, 2)}, static_cast<int>(i));
    weld[static_cast<size_t>(i)] = it->second;
  }
  return weld;
}

struct Primitive {
  const FacePrimitive* source = nullptr;
  std::vector<int> rows;  // weight row of each delta, -1: none
  std::vector<int> weld;
  GLuint vao = 0, positions = 0, normals = 0, uvs = 0, indices = 0, texture = 0;
  GLsizei index_count = 0;
  Eigen::Vector4f base_colour = Eigen::Vector4f::Ones();
  int alpha_mode = 0;
  float alpha_cutoff = 0.5f;
  bool moves = false;
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();  // world, for ordering blended primitives
};

}  // namespace

struct FaceRenderer::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  int width = 0, height = 0;
  // The program's uniforms, looked up once.
  struct {
    GLint clip_from_mesh, world_from_mesh, normal_matrix, eye, texture, base_colour, alpha_mode,
        alpha_cutoff, textured;
  } uniform{};
  GLuint program = 0, msaa_fbo = 0, msaa_colour = 0, msaa_depth = 0, resolve_fbo = 0,
         resolve_colour = 0;
  std::vector<Primitive> primitives;
  std::vector<GLuint> textures;
  Eigen::Matrix4f clip_from_world = Eigen::Matrix4f::Identity();
  Eigen::Vector3f eye = Eigen::Vector3f::Zero();
  std::string description;
  std::vector<std::string> undecoded;  // the mime types of textures drawn in their base colour
  std::vector<unsigned char> rgba;

  FaceScene scene;  // the primitives point into it

  ~Impl() {
    if (display == EGL_NO_DISPLAY) return;
    if (context != EGL_NO_CONTEXT &&
        eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
      for (auto& p : primitives) {
        const GLuint buffers[] = {p.positions, p.normals, p.uvs, p.indices};
        glDeleteBuffers(4, buffers);
        glDeleteVertexArrays(1, &p.vao);
      }
      glDeleteTextures(static_cast<GLsizei>(textures.size()), textures.data());
      glDeleteFramebuffers(1, &msaa_fbo);
      glDeleteFramebuffers(1, &resolve_fbo);
      const GLuint rbs[] = {msaa_colour, msaa_depth, resolve_colour};
      glDeleteRenderbuffers(3, rbs);
      if (program) glDeleteProgram(program);
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(display, context);
    }
    // No eglTerminate: the display is the process's one, shared by every renderer alive (EGL
    // does not count initialisations), and the process's end releases it.
  }

  void MakeCurrent() {
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
      throw Error(EglError("preview renderer: cannot make the OpenGL ES context current"));
  }
};

namespace {

EGLDisplay OpenDisplay() {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  const std::string extensions = client ? client : "";
  EGLDisplay d = EGL_NO_DISPLAY;
  // Mesa's surfaceless platform needs no X server, Wayland or DRM device.
  if (extensions.find("EGL_MESA_platform_surfaceless") != std::string::npos)
    d = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (d == EGL_NO_DISPLAY) d = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (d == EGL_NO_DISPLAY) throw Error(EglError("preview renderer: no EGL display"));
  EGLint major = 0, minor = 0;
  if (!eglInitialize(d, &major, &minor))
    throw Error(
        EglError("preview renderer: cannot initialise EGL (is Mesa's libegl-mesa0 "
                 "installed?)"));
  return d;
}

Eigen::Matrix4f LookAtFromFront(const Eigen::Vector3f& eye, const Eigen::Vector3f& target) {
  const Eigen::Vector3f f = (target - eye).normalized();
  const Eigen::Vector3f r = f.cross(Eigen::Vector3f::UnitY()).normalized();
  const Eigen::Vector3f u = r.cross(f);
  Eigen::Matrix4f v = Eigen::Matrix4f::Identity();
  v.block<1, 3>(0, 0) = r.transpose();
  v.block<1, 3>(1, 0) = u.transpose();
  v.block<1, 3>(2, 0) = -f.transpose();
  v(0, 3) = -r.dot(eye);
  v(1, 3) = -u.dot(eye);
  v(2, 3) = f.dot(eye);
  return v;
}

Eigen::Matrix4f Perspective(float fov_y_rad, float aspect, float near, float far) {
  const float t = 1.0f / std::tan(fov_y_rad / 2);
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = t / aspect;
  p(1, 1) = t;
  p(2, 2) = (far + near) / (near - far);
  p(2, 3) = 2 * far * near / (near - far);
  p(3, 2) = -1;
  return p;
}

void ComputeNormals(const Eigen::MatrixX3f& p, const FacePrimitive& f, const std::vector<int>& weld,
                    Eigen::MatrixX3f& n) {
  n.setZero(p.rows(), 3);
  for (const auto& t : f.triangles) {
    const Eigen::Vector3f a = p.row(t[0]), b = p.row(t[1]), c = p.row(t[2]);
    const Eigen::Vector3f area = (b - a).cross(c - a);  // length: twice the area
    for (int k = 0; k < 3; ++k) n.row(weld[static_cast<size_t>(t[k])]) += area.transpose();
  }
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const int w = weld[static_cast<size_t>(i)];
    if (w != i) n.row(i) = n.row(w);
  }
  n.rowwise().normalize();
}

}  // namespace

namespace {

// An OpenGL ES 3 context on Mesa's surfaceless EGL display (no window, no X server).
void CreateContext(FaceRenderer::Impl& s) {
  s.display = OpenDisplay();
  const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(s.display, config_attributes, &config, 1, &configs);
  if (!eglBindAPI(EGL_OPENGL_ES_API)) throw Error(EglError("preview renderer: no OpenGL ES"));
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_NONE};
  s.context = eglCreateContext(s.display, configs > 0 ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT,
                               context_attributes);
  if (s.context == EGL_NO_CONTEXT)
    throw Error(EglError("preview renderer: cannot create an OpenGL ES 3 context"));
  s.MakeCurrent();
  s.description = std::string(reinterpret_cast<const char*>(glGetString(GL_RENDERER))) + ", " +
                  reinterpret_cast<const char*>(glGetString(GL_VERSION));
}

void CreateProgram(FaceRenderer::Impl& s) {
  s.program = glCreateProgram();
  glAttachShader(s.program, Compile(GL_VERTEX_SHADER, kVertexShader));
  glAttachShader(s.program, Compile(GL_FRAGMENT_SHADER, kFragmentShader));
  glLinkProgram(s.program);
  GLint linked = 0;
  glGetProgramiv(s.program, GL_LINK_STATUS, &linked);
  if (!linked) throw Error("preview renderer: the shaders do not link");
  auto& u = s.uniform;
  u.clip_from_mesh = glGetUniformLocation(s.program, "u_clip_from_mesh");
  u.world_from_mesh = glGetUniformLocation(s.program, "u_world_from_mesh");
  u.normal_matrix = glGetUniformLocation(s.program, "u_normal_matrix");
  u.eye = glGetUniformLocation(s.program, "u_eye");
  u.texture = glGetUniformLocation(s.program, "u_texture");
  u.base_colour = glGetUniformLocation(s.program, "u_base_colour");
  u.alpha_mode = glGetUniformLocation(s.program, "u_alpha_mode");
  u.alpha_cutoff = glGetUniformLocation(s.program, "u_alpha_cutoff");
  u.textured = glGetUniformLocation(s.program, "u_textured");
}

// Render targets: 4x multisampled colour and depth, resolved into a plain colour buffer.
void CreateTargets(FaceRenderer::Impl& s, int width, int height) {
  GLint max_samples = 0;
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  const GLsizei samples = std::min<GLint>(4, max_samples);
  glGenRenderbuffers(1, &s.msaa_colour);
  glBindRenderbuffer(GL_RENDERBUFFER, s.msaa_colour);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
  glGenRenderbuffers(1, &s.msaa_depth);
  glBindRenderbuffer(GL_RENDERBUFFER, s.msaa_depth);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width, height);
  glGenFramebuffers(1, &s.msaa_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, s.msaa_fbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, s.msaa_colour);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, s.msaa_depth);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw Error("preview renderer: the multisampled framebuffer is incomplete");
  glGenRenderbuffers(1, &s.resolve_colour);
  glBindRenderbuffer(GL_RENDERBUFFER, s.resolve_colour);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glGenFramebuffers(1, &s.resolve_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, s.resolve_fbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                            s.resolve_colour);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw Error("preview renderer: the resolve framebuffer is incomplete");
}

// Textures, one per material that has a decodable one.
void UploadTextures(FaceRenderer::Impl& s) {
  const FaceScene& scene = s.scene;
  std::vector<GLuint>& textures = s.textures;
  textures.assign(scene.materials.size(), 0);
  for (size_t m = 0; m < scene.materials.size(); ++m) {
    const auto& bytes = scene.materials[m].image;
    if (bytes.empty()) continue;
    cv::Mat image = cv::imdecode(
        cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<uint8_t*>(bytes.data())),
        cv::IMREAD_UNCHANGED);
    if (image.empty() || image.depth() != CV_8U) {  // KTX2, AVIF or 16-bit: base colour only
      s.undecoded.push_back(scene.materials[m].image_mime.empty() ? "an unknown image format"
                                                                  : scene.materials[m].image_mime);
      continue;
    }
    cv::Mat rgba;
    if (image.channels() == 1) cv::cvtColor(image, rgba, cv::COLOR_GRAY2RGBA);
    if (image.channels() == 3) cv::cvtColor(image, rgba, cv::COLOR_BGR2RGBA);
    if (image.channels() == 4) cv::cvtColor(image, rgba, cv::COLOR_BGRA2RGBA);
    if (rgba.empty()) continue;
    glGenTextures(1, &textures[m]);
    glBindTexture(GL_TEXTURE_2D, textures[m]);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    // glTF's texture coordinates start at the image's top-left: rows go in as stored.
    glTexImage2D(GL_TEXTURE_2D, 0, GL_SRGB8_ALPHA8, rgba.cols, rgba.rows, 0, GL_RGBA,
                 GL_UNSIGNED_BYTE, rgba.data);
    glGenerateMipmap(GL_TEXTURE_2D);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  }
}

// Geometry, and the camera: framed on the region the morph targets move (world).
void UploadGeometry(FaceRenderer::Impl& s, const std::vector<std::string>& weight_names, int width,
                    int height) {
  const FaceScene& scene = s.scene;
  const std::vector<GLuint>& textures = s.textures;
  Eigen::AlignedBox3f moving, everything;
  for (const auto& f : scene.primitives) {
    if (f.triangles.empty()) continue;
    Primitive p;
    p.source = &f;
    const Eigen::Matrix4f world = f.world_from_mesh.cast<float>();
    for (const auto& name : f.target_names) {
      const auto it = std::find(weight_names.begin(), weight_names.end(), name);
      p.rows.push_back(it == weight_names.end() ? -1 : static_cast<int>(it - weight_names.begin()));
    }
    p.weld = WeldMap(f.positions);
    Eigen::MatrixX3f w = (f.positions * world.block<3, 3>(0, 0).transpose()).rowwise() +
                         world.block<3, 1>(0, 3).transpose();
    for (Eigen::Index i = 0; i < w.rows(); ++i) {
      everything.extend(w.row(i).transpose());
      bool moved = false;
      for (const auto& d : f.deltas) moved = moved || d.row(i).squaredNorm() > 1e-12f;
      if (moved) moving.extend(w.row(i).transpose());
      p.moves = p.moves || moved;
    }
    p.centre = w.colwise().mean().transpose();
    if (f.material >= 0) {
      const FaceMaterial& m = scene.materials[static_cast<size_t>(f.material)];
      p.base_colour = m.base_colour;
      p.alpha_mode = m.alpha == FaceMaterial::Alpha::kMask    ? 1
                     : m.alpha == FaceMaterial::Alpha::kBlend ? 2
                                                              : 0;
      p.alpha_cutoff = m.alpha_cutoff;
      if (f.uv.rows() == f.positions.rows()) p.texture = textures[static_cast<size_t>(f.material)];
    }
    glGenVertexArrays(1, &p.vao);
    glBindVertexArray(p.vao);
    glGenBuffers(1, &p.positions);
    glBindBuffer(GL_ARRAY_BUFFER, p.positions);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
    glEnableVertexAttribArray(0);
    glGenBuffers(1, &p.normals);
    glBindBuffer(GL_ARRAY_BUFFER, p.normals);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
    glEnableVertexAttribArray(1);
    if (f.uv.rows() == f.positions.rows()) {
      const Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> uv = f.uv;
      glGenBuffers(1, &p.uvs);
      glBindBuffer(GL_ARRAY_BUFFER, p.uvs);
      glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(uv.size() * sizeof(float)), uv.data(),
                   GL_STATIC_DRAW);
      glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
      glEnableVertexAttribArray(2);
    } else {
      glVertexAttrib2f(2, 0, 0);
    }
    std::vector<GLuint> idx;
    for (const auto& t : f.triangles)
      for (int k = 0; k < 3; ++k) idx.push_back(static_cast<GLuint>(t[k]));
    glGenBuffers(1, &p.indices);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, p.indices);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(idx.size() * sizeof(GLuint)),
                 idx.data(), GL_STATIC_DRAW);
    p.index_count = static_cast<GLsizei>(idx.size());
    glBindVertexArray(0);
    s.primitives.push_back(std::move(p));
  }
  if (s.primitives.empty()) throw Error("preview renderer: the face has no triangles to draw");
  float margin = 1.4f;
  if (moving.isEmpty()) {
    moving = everything;
    margin = 1.15f;
  }
  const Eigen::Vector3f centre = moving.center(), size = moving.sizes();
  const float fov = 25.0f * static_cast<float>(M_PI) / 180.0f;
  const float aspect = static_cast<float>(width) / static_cast<float>(height);
  const float radius = 0.5f * std::max(size.x() / aspect, size.y()) * margin;
  const float distance = radius / std::tan(fov / 2);
  s.eye = Eigen::Vector3f(centre.x(), centre.y(), moving.max().z() + distance);
  s.clip_from_world =
      Perspective(fov, aspect, distance / 100, distance * 100) * LookAtFromFront(s.eye, centre);
}

}  // namespace

FaceRenderer::FaceRenderer(FaceScene scene_in, const std::vector<std::string>& weight_names,
                           int width, int height)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.scene = std::move(scene_in);
  if (width < 16 || height < 16 || width > 8192 || height > 8192)
    throw Error("preview renderer: a frame of " + std::to_string(width) + " x " +
                std::to_string(height) + " (expected 16 to 8192 pixels a side)");
  s.width = width;
  s.height = height;
  CreateContext(s);
  CreateProgram(s);
  CreateTargets(s, width, height);
  UploadTextures(s);
  if (!s.undecoded.empty()) {
    std::map<std::string, int> count;
    for (const auto& mime : s.undecoded) ++count[mime];
    std::string list;
    for (const auto& [mime, n] : count)
      list += (list.empty() ? "" : ", ") + std::to_string(n) + " " + mime;
    s.description += "; textures it cannot decode (" + list + ") drawn in their base colour";
  }
  UploadGeometry(s, weight_names, width, height);
  s.rgba.resize(static_cast<size_t>(width) * static_cast<size_t>(height) * 4);
  // Every primitive's first positions and normals (the still ones keep them).
  Render(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(weight_names.size())), nullptr);
}

FaceRenderer::~FaceRenderer() = default;

const std::string& FaceRenderer::description() const { return impl_->description; }

void FaceRenderer::Render(const Eigen::VectorXd& weights, unsigned char* bgr) {
  Impl& s = *impl_;
  s.MakeCurrent();
  const bool first = bgr == nullptr;
  // Surfaces that move: positions and normals again.
  for (auto& p : s.primitives) {
    if (!first && !p.moves) continue;
    const FacePrimitive& f = *p.source;
    Eigen::MatrixX3f pos = f.positions;
    for (size_t t = 0; t < f.deltas.size(); ++t) {
      const int r = p.rows[t];
      if (r >= 0 && r < weights.size() && weights(r) != 0.0)
        pos += static_cast<float>(weights(r)) * f.deltas[t];
    }
    Eigen::MatrixX3f nrm;
    ComputeNormals(pos, f, p.weld, nrm);
    const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> pr = pos, nr = nrm;
    const auto bytes = static_cast<GLsizeiptr>(pr.size() * sizeof(float));
    glBindBuffer(GL_ARRAY_BUFFER, p.positions);
    glBufferData(GL_ARRAY_BUFFER, bytes, pr.data(), p.moves ? GL_STREAM_DRAW : GL_STATIC_DRAW);
    glBindBuffer(GL_ARRAY_BUFFER, p.normals);
    glBufferData(GL_ARRAY_BUFFER, bytes, nr.data(), p.moves ? GL_STREAM_DRAW : GL_STATIC_DRAW);
  }
  if (first) return;

  glBindFramebuffer(GL_FRAMEBUFFER, s.msaa_fbo);
  glViewport(0, 0, s.width, s.height);
  glClearColor(0.118f, 0.133f, 0.157f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glUseProgram(s.program);
  const auto& u = s.uniform;
  glUniform3fv(u.eye, 1, s.eye.data());
  glUniform1i(u.texture, 0);
  // Opaque and masked first, then blended ones back to front without writing depth.
  std::vector<const Primitive*> order;
  for (const auto& p : s.primitives) order.push_back(&p);
  std::stable_sort(order.begin(), order.end(), [&](const Primitive* a, const Primitive* b) {
    if ((a->alpha_mode == 2) != (b->alpha_mode == 2)) return b->alpha_mode == 2;
    return a->alpha_mode == 2 && a->centre.z() < b->centre.z();
  });
  for (const Primitive* p : order) {
    const Eigen::Matrix4f world = p->source->world_from_mesh.cast<float>();
    const Eigen::Matrix4f clip = s.clip_from_world * world;
    const Eigen::Matrix3f normal = world.block<3, 3>(0, 0).inverse().transpose();
    glUniformMatrix4fv(u.clip_from_mesh, 1, GL_FALSE, clip.data());
    glUniformMatrix4fv(u.world_from_mesh, 1, GL_FALSE, world.data());
    glUniformMatrix3fv(u.normal_matrix, 1, GL_FALSE, normal.data());
    glUniform4fv(u.base_colour, 1, p->base_colour.data());
    glUniform1i(u.alpha_mode, p->alpha_mode);
    glUniform1f(u.alpha_cutoff, p->alpha_cutoff);
    glUniform1i(u.textured, p->texture != 0);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, p->texture);
    if (p->alpha_mode == 2) {
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      glDepthMask(GL_FALSE);
    } else {
      glDisable(GL_BLEND);
      glDepthMask(GL_TRUE);
    }
    glBindVertexArray(p->vao);
    glDrawElements(GL_TRIANGLES, p->index_count, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
  glDepthMask(GL_TRUE);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, s.msaa_fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, s.resolve_fbo);
  glBlitFramebuffer(0, 0, s.width, s.height, 0, 0, s.width, s.height, GL_COLOR_BUFFER_BIT,
                    GL_NEAREST);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, s.resolve_fbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, s.width, s.height, GL_RGBA, GL_UNSIGNED_BYTE, s.rgba.data());
  if (glGetError() != GL_NO_ERROR) throw Error("preview renderer: OpenGL ES reported an error");
  // OpenGL's rows start at the bottom.
  for (int y = 0; y < s.height; ++y) {
    const unsigned char* src = s.rgba.data() + static_cast<size_t>(s.height - 1 - y) * s.width * 4;
    unsigned char* dst = bgr + static_cast<size_t>(y) * s.width * 3;
    for (int x = 0; x < s.width; ++x) {
      dst[3 * x] = src[4 * x + 2];
      dst[3 * x + 1] = src[4 * x + 1];
      dst[3 * x + 2] = src[4 * x];
    }
  }
}

}  // namespace facemo::synth
