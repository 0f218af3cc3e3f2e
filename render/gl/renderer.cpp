#include "render/gl/renderer.h"

// libOSMesa on Debian 12 (Mesa 22.3) exports every core entry point up to GL 4.6 and dispatches
// them to the current context, so prototypes plus linking libOSMesa is enough; no loader table.
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "common/errors.h"
#include "render/common/mesh_normals.h"
#include "render/gl/gl_program.h"
#include "render/gl/shaders.h"

namespace sluice::render {

using gl::linkProgram;

namespace {

constexpr int kWantedSamples = 4;

// Vertex and index arrays are uploaded straight from the std::vector storage.
static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float));
static_assert(sizeof(std::array<std::uint32_t, 3>) == 3 * sizeof(std::uint32_t));

std::string glErrorName(GLenum e) {
  switch (e) {
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    default:
      return "GL error " + std::to_string(e);
  }
}

void checkGl(const char* where) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) throw Error(std::string("renderer: ") + where + ": " + glErrorName(e));
}

/// Right-handed look-at (gluLookAt).
Eigen::Matrix4f lookAt(const Camera& camera) {
  const Eigen::Vector3f forward = camera.target - camera.position;
  if (!(forward.norm() > 0.0f) || !forward.allFinite()) {
    throw InputError("renderer: camera position and target must differ and be finite");
  }
  const Eigen::Vector3f f = forward.normalized();
  const Eigen::Vector3f sideRaw = f.cross(camera.up);
  if (!(sideRaw.norm() > 1e-6f * std::max(camera.up.norm(), 1e-30f))) {
    throw InputError("renderer: camera up vector is parallel to the viewing direction");
  }
  const Eigen::Vector3f s = sideRaw.normalized();
  const Eigen::Vector3f u = s.cross(f);
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(camera.position);
  m(1, 3) = -u.dot(camera.position);
  m(2, 3) = f.dot(camera.position);
  return m;
}

/// OpenGL perspective projection (gluPerspective).
Eigen::Matrix4f perspective(float fovYDegrees, float aspect, float zNear, float zFar) {
  if (!(fovYDegrees > 0.0f && fovYDegrees < 180.0f)) {
    throw InputError("renderer: camera field of view must be in (0, 180) degrees, got " +
                     std::to_string(fovYDegrees));
  }
  const float f = 1.0f / std::tan(0.5f * fovYDegrees * static_cast<float>(M_PI) / 180.0f);
  Eigen::Matrix4f m = Eigen::Matrix4f::Zero();
  m(0, 0) = f / aspect;
  m(1, 1) = f;
  m(2, 2) = (zFar + zNear) / (zNear - zFar);
  m(2, 3) = 2.0f * zFar * zNear / (zNear - zFar);
  m(3, 2) = -1.0f;
  return m;
}

/// Axis-aligned bounds accumulated from everything drawn, to place the depth range tightly
/// (24-bit depth over a far/near ratio of at most 1e4).
struct Bounds {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
  void add(const Eigen::Vector3f& p) {
    if (!p.allFinite()) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool valid() const { return (lo.array() <= hi.array()).all(); }
};

Eigen::Matrix4f viewProjection(const View& view, const Bounds& bounds) {
  float zNear = 0.01f;
  float zFar = 100.0f;
  if (bounds.valid()) {
    const Eigen::Vector3f centre = 0.5f * (bounds.lo + bounds.hi);
    const float radius = 0.5f * (bounds.hi - bounds.lo).norm() * 1.02f + 1e-4f;
    const float distance = (view.camera.position - centre).norm();
    zFar = distance + radius;
    zNear = std::max(distance - radius, zFar * 1e-4f);
  }
  const float aspect = static_cast<float>(view.width) / static_cast<float>(view.height);
  return perspective(view.camera.fovYDegrees, aspect, zNear, zFar) * lookAt(view.camera);
}

/// Unbinds the context when a call returns or throws, so the next call may come from another
/// thread (a context must not be current in two threads) and two Renderers never see each
/// other's state.
struct ReleaseContext {
  ReleaseContext() = default;
  ReleaseContext(const ReleaseContext&) = delete;
  ReleaseContext& operator=(const ReleaseContext&) = delete;
  ~ReleaseContext() { OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0); }
};

}  // namespace

struct Renderer::Impl {
  OSMesaContext mContext = nullptr;
  /// OSMesa needs a client colour buffer to make the context current; every frame is drawn into
  /// the framebuffer objects below, so this stays tiny.
  std::vector<GLubyte> mOsmesaBuffer = std::vector<GLubyte>(16 * 16 * 4, 0);
  std::string mRendererString;
  int mSamples = 0;
  int mTargetWidth = 0;
  int mTargetHeight = 0;

  GLuint mDrawFbo = 0;
  GLuint mDrawColor = 0;
  GLuint mDrawDepth = 0;
  GLuint mResolveFbo = 0;
  GLuint mResolveColor = 0;

  GLuint mSkyProgram = 0;
  GLuint mLitProgram = 0;
  GLuint mFlatProgram = 0;
  GLuint mDiscProgram = 0;

  GLuint mEmptyVao = 0;
  GLuint mLitVao = 0;
  GLuint mLitVbo = 0;
  GLuint mLitEbo = 0;
  GLuint mFlatVao = 0;
  GLuint mFlatVbo = 0;
  GLuint mDiscVao = 0;
  GLuint mDiscCornerVbo = 0;
  GLuint mDiscInstanceVbo = 0;

  std::vector<float> mScratch;  ///< interleaved vertex upload, reused across frames
  std::vector<std::uint8_t> mReadback;

  void makeCurrent() {
    if (!OSMesaMakeCurrent(mContext, mOsmesaBuffer.data(), GL_UNSIGNED_BYTE, 16, 16)) {
      throw Error("renderer: OSMesaMakeCurrent failed");
    }
  }

  void createContext() {
    const int coreAttribs[] = {OSMESA_FORMAT,
                               OSMESA_RGBA,
                               OSMESA_DEPTH_BITS,
                               0,
                               OSMESA_PROFILE,
                               OSMESA_CORE_PROFILE,
                               OSMESA_CONTEXT_MAJOR_VERSION,
                               3,
                               OSMESA_CONTEXT_MINOR_VERSION,
                               3,
                               0};
    mContext = OSMesaCreateContextAttribs(coreAttribs, nullptr);
    if (mContext == nullptr) {
      throw Error(
          "renderer: OSMesaCreateContextAttribs could not create an OpenGL 3.3 core context "
          "(is libosmesa6 the gallium/llvmpipe build?)");
    }
    makeCurrent();
    const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    mRendererString = std::string(renderer ? renderer : "unknown renderer") + "; OpenGL " +
                      (version ? version : "unknown version");
    GLint maxSamples = 0;
    glGetIntegerv(GL_MAX_SAMPLES, &maxSamples);
    mSamples = maxSamples >= kWantedSamples ? kWantedSamples : 0;
    checkGl("context setup");
  }

  void createTargets(int width, int height) {
    destroyTargets();
    glGenRenderbuffers(1, &mDrawColor);
    glBindRenderbuffer(GL_RENDERBUFFER, mDrawColor);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, mSamples, GL_RGBA8, width, height);
    glGenRenderbuffers(1, &mDrawDepth);
    glBindRenderbuffer(GL_RENDERBUFFER, mDrawDepth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, mSamples, GL_DEPTH_COMPONENT24, width,
                                     height);
    glGenFramebuffers(1, &mDrawFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mDrawFbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, mDrawColor);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, mDrawDepth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw Error("renderer: multisampled framebuffer incomplete");
    }
    glGenRenderbuffers(1, &mResolveColor);
    glBindRenderbuffer(GL_RENDERBUFFER, mResolveColor);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glGenFramebuffers(1, &mResolveFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mResolveFbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, mResolveColor);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw Error("renderer: resolve framebuffer incomplete");
    }
    mTargetWidth = width;
    mTargetHeight = height;
    checkGl("framebuffer setup");
  }

  void destroyTargets() {
    if (mDrawFbo) glDeleteFramebuffers(1, &mDrawFbo);
    if (mResolveFbo) glDeleteFramebuffers(1, &mResolveFbo);
    const GLuint buffers[] = {mDrawColor, mDrawDepth, mResolveColor};
    for (GLuint b : buffers) {
      if (b) glDeleteRenderbuffers(1, &b);
    }
    mDrawFbo = mResolveFbo = mDrawColor = mDrawDepth = mResolveColor = 0;
  }

  void createPrograms() {
    mSkyProgram = linkProgram(shaders::kSkyVertex, shaders::kSkyFragment, "sky");
    mLitProgram = linkProgram(shaders::kLitVertex, shaders::kLitFragment, "lit");
    mFlatProgram = linkProgram(shaders::kFlatVertex, shaders::kFlatFragment, "flat");
    mDiscProgram = linkProgram(shaders::kDiscVertex, shaders::kDiscFragment, "disc");

    glGenVertexArrays(1, &mEmptyVao);

    glGenVertexArrays(1, &mLitVao);
    glBindVertexArray(mLitVao);
    glGenBuffers(1, &mLitVbo);
    glGenBuffers(1, &mLitEbo);
    glBindBuffer(GL_ARRAY_BUFFER, mLitVbo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mLitEbo);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                          reinterpret_cast<void*>(3 * sizeof(float)));

    glGenVertexArrays(1, &mFlatVao);
    glBindVertexArray(mFlatVao);
    glGenBuffers(1, &mFlatVbo);
    glBindBuffer(GL_ARRAY_BUFFER, mFlatVbo);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);

    glGenVertexArrays(1, &mDiscVao);
    glBindVertexArray(mDiscVao);
    glGenBuffers(1, &mDiscCornerVbo);
    glBindBuffer(GL_ARRAY_BUFFER, mDiscCornerVbo);
    const float corners[] = {-1.0f, -1.0f, 1.0f, -1.0f, -1.0f, 1.0f, 1.0f, 1.0f};
    glBufferData(GL_ARRAY_BUFFER, sizeof(corners), corners, GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
    glGenBuffers(1, &mDiscInstanceVbo);
    glBindBuffer(GL_ARRAY_BUFFER, mDiscInstanceVbo);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
    glVertexAttribDivisor(1, 1);

    glBindVertexArray(0);
    checkGl("program setup");
  }

  /// Binds the multisampled target at the view's size and clears it. A view of another size
  /// than the last one reallocates the targets (the programs are kept).
  void beginFrame(const View& view) {
    if (view.width <= 0 || view.height <= 0) {
      throw InputError("renderer: image size must be positive, got " + std::to_string(view.width) +
                       "x" + std::to_string(view.height));
    }
    makeCurrent();
    if (view.width != mTargetWidth || view.height != mTargetHeight) {
      createTargets(view.width, view.height);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, mDrawFbo);
    glViewport(0, 0, view.width, view.height);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glDepthMask(GL_TRUE);
    glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    if (mSamples > 0) glEnable(GL_MULTISAMPLE);
  }

  void drawSky(const View& view) {
    glDisable(GL_DEPTH_TEST);
    glDepthMask(GL_FALSE);
    glUseProgram(mSkyProgram);
    glUniform3fv(glGetUniformLocation(mSkyProgram, "uHorizon"), 1, view.skyHorizonColor.data());
    glUniform3fv(glGetUniformLocation(mSkyProgram, "uZenith"), 1, view.skyZenithColor.data());
    glUniform1f(glGetUniformLocation(mSkyProgram, "uHeight"), static_cast<float>(view.height));
    glBindVertexArray(mEmptyVao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDepthMask(GL_TRUE);
  }

  void drawFlat(const std::vector<float>& xyz, GLenum mode, const Eigen::Matrix4f& viewProj,
                const Eigen::Vector4f& color) {
    if (xyz.empty()) return;
    glUseProgram(mFlatProgram);
    glUniformMatrix4fv(glGetUniformLocation(mFlatProgram, "uViewProj"), 1, GL_FALSE,
                       viewProj.data());
    glUniform4fv(glGetUniformLocation(mFlatProgram, "uColor"), 1, color.data());
    glBindVertexArray(mFlatVao);
    glBindBuffer(GL_ARRAY_BUFFER, mFlatVbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(xyz.size() * sizeof(float)), xyz.data(),
                 GL_STREAM_DRAW);
    glDrawArrays(mode, 0, static_cast<GLsizei>(xyz.size() / 3));
  }

  void setLitUniforms(const View& view, const Eigen::Matrix4f& viewProj) {
    glUseProgram(mLitProgram);
    const auto loc = [this](const char* name) { return glGetUniformLocation(mLitProgram, name); };
    glUniformMatrix4fv(loc("uViewProj"), 1, GL_FALSE, viewProj.data());
    glUniform3fv(loc("uEye"), 1, view.camera.position.data());
    Eigen::Vector3f toLight = -view.light.direction;
    toLight =
        toLight.norm() > 0.0f ? Eigen::Vector3f(toLight.normalized()) : Eigen::Vector3f::UnitY();
    glUniform3fv(loc("uToLight"), 1, toLight.data());
    const Eigen::Vector3f lightColor = view.light.color * view.light.intensity;
    glUniform3fv(loc("uLightColor"), 1, lightColor.data());
    glUniform3fv(loc("uWater"), 1, view.waterColor.data());
    glUniform3fv(loc("uHorizon"), 1, view.skyHorizonColor.data());
    glUniform3fv(loc("uZenith"), 1, view.skyZenithColor.data());
    const Eigen::Vector3f extent = view.containerMax - view.containerMin;
    // Ten squares across the larger horizontal side: enough to read motion, few enough not to
    // alias at 640 px.
    const float cell = std::max(std::max(extent.x(), extent.z()) / 10.0f, 1e-6f);
    const Eigen::Vector2f origin(view.containerMin.x(), view.containerMin.z());
    glUniform2fv(loc("uCheckerOrigin"), 1, origin.data());
    glUniform1f(loc("uCheckerSize"), cell);
  }

  void drawLit(const std::vector<float>& interleaved, const std::uint32_t* indices,
               std::size_t indexCount, int mode) {
    glUseProgram(mLitProgram);
    glUniform1i(glGetUniformLocation(mLitProgram, "uMode"), mode);
    glBindVertexArray(mLitVao);
    glBindBuffer(GL_ARRAY_BUFFER, mLitVbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)),
                 interleaved.data(), GL_STREAM_DRAW);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mLitEbo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER,
                 static_cast<GLsizeiptr>(indexCount * sizeof(std::uint32_t)), indices,
                 GL_STREAM_DRAW);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(indexCount), GL_UNSIGNED_INT, nullptr);
  }

  /// Resolves the samples, reads the pixels back and flips them to top row first.
  Image endFrame(const View& view) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, mDrawFbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, mResolveFbo);
    glBlitFramebuffer(0, 0, view.width, view.height, 0, 0, view.width, view.height,
                      GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, mResolveFbo);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    const std::size_t w = static_cast<std::size_t>(view.width);
    const std::size_t h = static_cast<std::size_t>(view.height);
    mReadback.resize(w * h * 4);
    glReadPixels(0, 0, view.width, view.height, GL_RGBA, GL_UNSIGNED_BYTE, mReadback.data());
    checkGl("frame");
    Image image(view.width, view.height);
    for (std::size_t y = 0; y < h; ++y) {
      const std::uint8_t* src = &mReadback[(h - 1 - y) * w * 4];
      std::uint8_t* dst = &image.rgb[y * w * 3];
      for (std::size_t x = 0; x < w; ++x) {
        dst[3 * x + 0] = src[4 * x + 0];
        dst[3 * x + 1] = src[4 * x + 1];
        dst[3 * x + 2] = src[4 * x + 2];
      }
    }
    return image;
  }

  ~Impl() {
    // Destroying the context frees every object it owns.
    if (mContext != nullptr) OSMesaDestroyContext(mContext);
  }
};

namespace {

/// The 12 edges of the box as GL_LINES.
std::vector<float> boxEdges(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  std::vector<float> out;
  const auto corner = [&](int i) {
    return Eigen::Vector3f((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                           (i & 4) ? hi.z() : lo.z());
  };
  for (int i = 0; i < 8; ++i) {
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (i & bit) continue;
      const Eigen::Vector3f a = corner(i);
      const Eigen::Vector3f b = corner(i | bit);
      out.insert(out.end(), {a.x(), a.y(), a.z(), b.x(), b.y(), b.z()});
    }
  }
  return out;
}

/// The four side walls as GL_TRIANGLES (no top: the camera usually looks in from above).
std::vector<float> boxSideWalls(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  std::vector<float> out;
  const auto quad = [&out](const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                           const Eigen::Vector3f& c, const Eigen::Vector3f& d) {
    for (const Eigen::Vector3f* p : {&a, &b, &c, &a, &c, &d}) {
      out.insert(out.end(), {p->x(), p->y(), p->z()});
    }
  };
  const float y0 = lo.y(), y1 = hi.y();
  quad({lo.x(), y0, lo.z()}, {hi.x(), y0, lo.z()}, {hi.x(), y1, lo.z()}, {lo.x(), y1, lo.z()});
  quad({lo.x(), y0, hi.z()}, {hi.x(), y0, hi.z()}, {hi.x(), y1, hi.z()}, {lo.x(), y1, hi.z()});
  quad({lo.x(), y0, lo.z()}, {lo.x(), y0, hi.z()}, {lo.x(), y1, hi.z()}, {lo.x(), y1, lo.z()});
  quad({hi.x(), y0, lo.z()}, {hi.x(), y0, hi.z()}, {hi.x(), y1, hi.z()}, {hi.x(), y1, lo.z()});
  return out;
}

/// Axis-aligned rectangle in the plane z as two GL_TRIANGLES.
void appendRect(std::vector<float>& out, float x0, float y0, float x1, float y1, float z) {
  out.insert(out.end(), {x0, y0, z, x1, y0, z, x1, y1, z, x0, y0, z, x1, y1, z, x0, y1, z});
}

}  // namespace

Renderer::Renderer(int width, int height) : mImpl(std::make_unique<Impl>()) {
  if (width <= 0 || height <= 0) {
    throw InputError("renderer: image size must be positive, got " + std::to_string(width) + "x" +
                     std::to_string(height));
  }
  const ReleaseContext release;
  mImpl->createContext();
  mImpl->createPrograms();
  mImpl->createTargets(width, height);
}

Renderer::~Renderer() = default;

std::string Renderer::rendererString() const {
  return mImpl->mRendererString;
}

Image Renderer::renderMesh(const Mesh& mesh, const View& view) {
  Impl& r = *mImpl;
  const std::size_t vertexCount = mesh.vertices.size();
  for (const auto& t : mesh.triangles) {
    if (t[0] >= vertexCount || t[1] >= vertexCount || t[2] >= vertexCount) {
      throw Error("renderer: mesh triangle index out of range (" + std::to_string(vertexCount) +
                  " vertices)");
    }
  }
  const bool haveNormals = mesh.normals.size() == vertexCount;
  const std::vector<Eigen::Vector3f> computed =
      haveNormals || mesh.empty() ? std::vector<Eigen::Vector3f>{} : areaWeightedNormals(mesh);
  const std::vector<Eigen::Vector3f>& normals = haveNormals ? mesh.normals : computed;

  Bounds bounds;
  if (!mesh.empty()) {
    for (const auto& v : mesh.vertices)
      bounds.add(v);
  }
  if (view.drawContainer) {
    bounds.add(view.containerMin);
    bounds.add(view.containerMax);
  }
  const Eigen::Matrix4f viewProj = viewProjection(view, bounds);

  const ReleaseContext release;
  r.beginFrame(view);
  r.drawSky(view);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  r.setLitUniforms(view, viewProj);

  const Eigen::Vector3f& lo = view.containerMin;
  const Eigen::Vector3f& hi = view.containerMax;
  if (view.drawContainer) {
    // Pushed back so the water's contact line and the floor edges win the depth test.
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 1.0f);
    const float y = lo.y();
    r.mScratch = {lo.x(), y, lo.z(), 0, 1, 0, hi.x(), y, lo.z(), 0, 1, 0,
                  hi.x(), y, hi.z(), 0, 1, 0, lo.x(), y, hi.z(), 0, 1, 0};
    const std::uint32_t floorIndices[] = {0, 1, 2, 0, 2, 3};
    r.drawLit(r.mScratch, floorIndices, 6, 1);
    glDisable(GL_POLYGON_OFFSET_FILL);
  }

  if (!mesh.empty()) {
    r.mScratch.resize(vertexCount * 6);
    for (std::size_t i = 0; i < vertexCount; ++i) {
      float* dst = &r.mScratch[6 * i];
      std::memcpy(dst, mesh.vertices[i].data(), 3 * sizeof(float));
      std::memcpy(dst + 3, normals[i].data(), 3 * sizeof(float));
    }
    r.drawLit(r.mScratch, mesh.triangles.front().data(), mesh.triangles.size() * 3, 0);
  }

  if (view.drawContainer) {
    r.drawFlat(boxEdges(lo, hi), GL_LINES, viewProj, Eigen::Vector4f(0.05f, 0.06f, 0.08f, 1.0f));
    // Faint glass: every wall has the same colour and alpha, so the blend result does not
    // depend on the order the walls overlap in.
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    // Water lying against a wall shares its plane: pushed back, the wall loses that depth test
    // everywhere instead of z-fighting into stripes.
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 1.0f);
    r.drawFlat(boxSideWalls(lo, hi), GL_TRIANGLES, viewProj,
               Eigen::Vector4f(0.85f, 0.92f, 1.0f, 0.06f));
    glDisable(GL_POLYGON_OFFSET_FILL);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }
  return r.endFrame(view);
}

Image Renderer::renderDiscs(const std::vector<Eigen::Vector3f>& centres, float radius,
                            const View& view) {
  if (!(radius > 0.0f) || !std::isfinite(radius)) {
    throw InputError("renderer: disc radius must be positive, got " + std::to_string(radius));
  }
  Impl& r = *mImpl;
  Bounds bounds;
  for (const auto& c : centres)
    bounds.add(c);
  if (view.drawContainer) {
    bounds.add(view.containerMin);
    bounds.add(view.containerMax);
  }
  const Eigen::Matrix4f viewProj = viewProjection(view, bounds);

  const ReleaseContext release;
  r.beginFrame(view);
  r.drawSky(view);
  // Everything lies in (or near) one plane facing the camera: painter's order, no depth test.
  glDisable(GL_DEPTH_TEST);

  const Eigen::Vector3f& lo = view.containerMin;
  const Eigen::Vector3f& hi = view.containerMax;
  const float z = 0.5f * (lo.z() + hi.z());
  const float wall = std::max(0.015f * std::max(hi.x() - lo.x(), hi.y() - lo.y()), radius);
  if (view.drawContainer) {
    std::vector<float> panel;
    appendRect(panel, lo.x(), lo.y(), hi.x(), hi.y(), z);
    r.drawFlat(panel, GL_TRIANGLES, viewProj, Eigen::Vector4f(0.90f, 0.92f, 0.94f, 1.0f));
  }

  if (!centres.empty()) {
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glUseProgram(r.mDiscProgram);
    const auto loc = [&r](const char* name) { return glGetUniformLocation(r.mDiscProgram, name); };
    glUniformMatrix4fv(loc("uViewProj"), 1, GL_FALSE, viewProj.data());
    glUniform1f(loc("uRadius"), radius);
    glUniform3fv(loc("uWater"), 1, view.waterColor.data());
    glUniform1f(loc("uFloorY"), lo.y());
    glUniform1f(loc("uTopY"), hi.y());
    glBindVertexArray(r.mDiscVao);
    glBindBuffer(GL_ARRAY_BUFFER, r.mDiscInstanceVbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(centres.size() * 3 * sizeof(float)),
                 centres.front().data(), GL_STREAM_DRAW);
    glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(centres.size()));
    glDisable(GL_BLEND);
  }

  if (view.drawContainer) {
    // Floor and side walls as solid bands outside the fluid domain, so they never hide a
    // particle that is inside it.
    std::vector<float> walls;
    appendRect(walls, lo.x() - wall, lo.y() - wall, hi.x() + wall, lo.y(), z);
    appendRect(walls, lo.x() - wall, lo.y(), lo.x(), hi.y(), z);
    appendRect(walls, hi.x(), lo.y(), hi.x() + wall, hi.y(), z);
    r.drawFlat(walls, GL_TRIANGLES, viewProj, Eigen::Vector4f(0.18f, 0.19f, 0.21f, 1.0f));
  }
  return r.endFrame(view);
}

}  // namespace sluice::render
