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
#include "render/common/colormap.h"
#include "render/common/legend.h"
#include "render/common/mesh_normals.h"
#include "render/gl/fxaa.h"
#include "render/gl/gl_program.h"
#include "render/gl/sample_cull.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include "render/gl/shaders.h"

#include <sys/resource.h>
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

/// Near and far planes of viewProjection (kept for linearising depth in the water shader).
struct DepthRange {
  float zNear = 0.01f;
  float zFar = 100.0f;
};

DepthRange depthRange(const View& view, const Bounds& bounds) {
  DepthRange r;
  if (bounds.valid()) {
    const Eigen::Vector3f centre = 0.5f * (bounds.lo + bounds.hi);
    const float radius = 0.5f * (bounds.hi - bounds.lo).norm() * 1.02f + 1e-4f;
    const float distance = (view.camera.position - centre).norm();
    r.zFar = distance + radius;
    r.zNear = std::max(distance - radius, r.zFar * 1e-4f);
  }
  return r;
}

/// Orthographic view-projection of the directional light that encloses the bounds' sphere.
Eigen::Matrix4f lightViewProjection(const Light& light, const Bounds& bounds) {
  const Eigen::Vector3f centre = 0.5f * (bounds.lo + bounds.hi);
  const float radius = 0.5f * (bounds.hi - bounds.lo).norm() * 1.02f + 1e-4f;
  Eigen::Vector3f d = light.direction;
  d = d.norm() > 0.0f ? Eigen::Vector3f(d.normalized()) : Eigen::Vector3f(0.0f, -1.0f, 0.0f);
  Camera c;
  c.position = centre - 2.0f * radius * d;
  c.target = centre;
  c.up = std::abs(d.y()) > 0.99f ? Eigen::Vector3f(0.0f, 0.0f, 1.0f) : Eigen::Vector3f::UnitY();
  Eigen::Matrix4f ortho = Eigen::Matrix4f::Identity();
  const float zNear = radius, zFar = 3.0f * radius;
  ortho(0, 0) = 1.0f / radius;
  ortho(1, 1) = 1.0f / radius;
  ortho(2, 2) = -2.0f / (zFar - zNear);
  ortho(2, 3) = -(zFar + zNear) / (zFar - zNear);
  return ortho * lookAt(c);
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
  int mMaxSamples = 0;
  float mMaxPointSize = 1.0f;  ///< largest point sprite the GL draws, pixels
  int mSamples = -1;           ///< of the current targets
  int mTargetWidth = 0;
  int mTargetHeight = 0;
  int mShadowSize = 0;
  /// GL 4.4 or later (image atomics, glClearTexImage): single-sampled mesh frames shade the
  /// water deferred (see renderMesh).
  bool mDeferred = false;

  GLuint mDrawFbo = 0;
  GLuint mDrawColor = 0;
  GLuint mDrawDepth = 0;
  GLuint mResolveFbo = 0;
  GLuint mResolveColor = 0;
  // Single-sample background (sky, floor, walls, obstacles) for refraction, and the water's
  // farthest-surface depth for the absorption thickness.
  GLuint mBackgroundFbo = 0;
  GLuint mBackgroundColor = 0;
  GLuint mBackgroundDepth = 0;
  GLuint mBackDepthFbo = 0;
  GLuint mBackDepthTexture = 0;
  // Deferred water (single-sampled targets): the nearest water surface's position + window
  // depth and normal + coverage flag (RGBA32F each), and the farthest water depth's bits (R32UI,
  // written by atomics). Share the depth buffer of mDrawFbo and mBackgroundFbo.
  GLuint mGbufferFbo = 0;
  GLuint mGPosition = 0;
  GLuint mGNormal = 0;
  GLuint mFarDepth = 0;
  GLuint mShadowFbo = 0;
  GLuint mShadowTexture = 0;  ///< opaque casters (obstacles), compare mode
  GLuint mWaterShadowFbo = 0;
  GLuint mWaterShadowTexture = 0;  ///< RG32F: the water's (last, 1 - first) depth from the light

  GLuint mSkyProgram = 0;
  GLuint mLitProgram = 0;
  GLuint mFlatProgram = 0;
  GLuint mDiscProgram = 0;
  GLuint mDepthProgram = 0;
  GLuint mDepthSpanProgram = 0;
  GLuint mParticleProgram = 0;
  GLuint mWaterGbufferProgram = 0;
  GLuint mWaterResolveProgram = 0;

  GLuint mEmptyVao = 0;
  GLuint mLitVao = 0;
  GLuint mLitVbo = 0;
  /// Index buffers of the water mesh (element buffers drawn with mLitVao).
  struct MeshIndices {
    GLuint ebo = 0;
    std::size_t count = 0;  ///< indices
  };
  MeshIndices mAllIndices;                   ///< every triangle
  MeshIndices mLightIndices;                 ///< those that can cover a shadow-map texel centre
  MeshIndices mCameraIndices;                ///< those that can cover a pixel centre of the frame
  std::vector<std::uint32_t> mLightCulled;   ///< CPU staging of mLightIndices, reused
  std::vector<std::uint32_t> mCameraCulled;  ///< CPU staging of mCameraIndices, reused
  PixelCentreCuller mCuller;
  GLuint mSolidVao = 0;
  GLuint mSolidVbo = 0;
  GLuint mFlatVao = 0;
  GLuint mFlatVbo = 0;
  GLuint mDiscVao = 0;
  GLuint mDiscCornerVbo = 0;
  GLuint mDiscInstanceVbo = 0;
  GLuint mParticleVao = 0;
  GLuint mParticleVbo = 0;

  std::vector<float> mScratch;            ///< interleaved vertex upload, reused across frames
  std::vector<Eigen::Vector3f> mNormals;  ///< computed normals of a mesh without them, reused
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
    glGetIntegerv(GL_MAX_SAMPLES, &mMaxSamples);
    GLint major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    mDeferred = major > 4 || (major == 4 && minor >= 4);
    GLfloat pointSizes[2] = {1.0f, 1.0f};
    glGetFloatv(GL_POINT_SIZE_RANGE, pointSizes);
    mMaxPointSize = pointSizes[1];
    checkGl("context setup");
  }

  /// Samples actually used for a requested count: 1 (no MSAA) or the largest supported power of
  /// two not above the request.
  int samplesFor(int requested) const {
    int s = 1;
    while (s * 2 <= std::min(requested, std::max(mMaxSamples, 1)))
      s *= 2;
    return s;
  }

  static GLuint depthTexture(int width, int height, bool compare) {
    GLuint t = 0;
    glGenTextures(1, &t);
    glBindTexture(GL_TEXTURE_2D, t);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, width, height, 0, GL_DEPTH_COMPONENT,
                 GL_UNSIGNED_INT, nullptr);
    const GLint filter = compare ? GL_LINEAR : GL_NEAREST;
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, filter);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, filter);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    if (compare) {
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
    }
    return t;
  }

  static GLuint colorTexture(int width, int height, GLenum internalFormat, GLenum format,
                             GLenum type) {
    GLuint t = 0;
    glGenTextures(1, &t);
    glBindTexture(GL_TEXTURE_2D, t);
    glTexImage2D(GL_TEXTURE_2D, 0, internalFormat, width, height, 0, format, type, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    return t;
  }

  static void requireComplete(const char* what) {
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw Error(std::string("renderer: ") + what + " framebuffer incomplete");
    }
  }

  void createTargets(int width, int height, int samples) {
    destroyTargets();
    mSamples = samples;
    const int msaa = samples > 1 ? samples : 0;
    glGenRenderbuffers(1, &mDrawColor);
    glBindRenderbuffer(GL_RENDERBUFFER, mDrawColor);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, msaa, GL_RGBA8, width, height);
    glGenRenderbuffers(1, &mDrawDepth);
    glBindRenderbuffer(GL_RENDERBUFFER, mDrawDepth);
    // Stencil: the deferred water marks its pixels, so its resolve shades only those.
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, msaa, GL_DEPTH24_STENCIL8, width, height);
    glGenFramebuffers(1, &mDrawFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mDrawFbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, mDrawColor);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                              mDrawDepth);
    requireComplete("multisampled");
    glGenRenderbuffers(1, &mResolveColor);
    glBindRenderbuffer(GL_RENDERBUFFER, mResolveColor);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glGenFramebuffers(1, &mResolveFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mResolveFbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, mResolveColor);
    requireComplete("resolve");

    glGenTextures(1, &mBackgroundColor);
    glBindTexture(GL_TEXTURE_2D, mBackgroundColor);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    // Single-sampled, the background shares the frame's depth buffer: the deferred water is
    // depth-tested against the solids drawn there.
    const bool shareDepth = msaa == 0;
    if (!shareDepth) {
      glGenRenderbuffers(1, &mBackgroundDepth);
      glBindRenderbuffer(GL_RENDERBUFFER, mBackgroundDepth);
      glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    }
    glGenFramebuffers(1, &mBackgroundFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mBackgroundFbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, mBackgroundColor,
                           0);
    if (shareDepth)
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                                mDrawDepth);
    else
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER,
                                mBackgroundDepth);
    requireComplete("background");

    if (shareDepth && mDeferred) {
      mGPosition = colorTexture(width, height, GL_RGBA32F, GL_RGBA, GL_FLOAT);
      mGNormal = colorTexture(width, height, GL_RGBA32F, GL_RGBA, GL_FLOAT);
      mFarDepth = colorTexture(width, height, GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT);
      // Read only where the stencil marks water drawn in the same frame; cleared once so no
      // uninitialised memory is ever fetched (masked SIMD lanes load too).
      const GLfloat zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
      glClearTexImage(mGPosition, 0, GL_RGBA, GL_FLOAT, zero);
      glClearTexImage(mGNormal, 0, GL_RGBA, GL_FLOAT, zero);
      glGenFramebuffers(1, &mGbufferFbo);
      glBindFramebuffer(GL_FRAMEBUFFER, mGbufferFbo);
      glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, mGPosition, 0);
      glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, mGNormal, 0);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                                mDrawDepth);
      const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
      glDrawBuffers(2, buffers);
      requireComplete("water g-buffer");
    }

    mBackDepthTexture = depthTexture(width, height, false);
    glGenFramebuffers(1, &mBackDepthFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mBackDepthFbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, mBackDepthTexture,
                           0);
    glDrawBuffer(GL_NONE);
    glReadBuffer(GL_NONE);
    requireComplete("water depth");

    mTargetWidth = width;
    mTargetHeight = height;
    checkGl("framebuffer setup");
  }

  void ensureShadowMap(int size) {
    if (size == mShadowSize) return;
    for (GLuint* f : {&mShadowFbo, &mWaterShadowFbo})
      if (*f) glDeleteFramebuffers(1, f);
    for (GLuint* t : {&mShadowTexture, &mWaterShadowTexture})
      if (*t) glDeleteTextures(1, t);
    mShadowTexture = depthTexture(size, size, true);
    glGenFramebuffers(1, &mShadowFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mShadowFbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, mShadowTexture, 0);
    glDrawBuffer(GL_NONE);
    glReadBuffer(GL_NONE);
    requireComplete("shadow map");
    glGenTextures(1, &mWaterShadowTexture);
    glBindTexture(GL_TEXTURE_2D, mWaterShadowTexture);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RG32F, size, size, 0, GL_RG, GL_FLOAT, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glGenFramebuffers(1, &mWaterShadowFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mWaterShadowFbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, mWaterShadowTexture,
                           0);
    requireComplete("water shadow map");
    mShadowSize = size;
    checkGl("shadow map setup");
  }

  void destroyTargets() {
    const GLuint fbos[] = {mDrawFbo, mResolveFbo, mBackgroundFbo, mBackDepthFbo, mGbufferFbo};
    for (GLuint f : fbos) {
      if (f) glDeleteFramebuffers(1, &f);
    }
    const GLuint buffers[] = {mDrawColor, mDrawDepth, mResolveColor, mBackgroundDepth};
    for (GLuint b : buffers) {
      if (b) glDeleteRenderbuffers(1, &b);
    }
    const GLuint textures[] = {mBackgroundColor, mBackDepthTexture, mGPosition, mGNormal,
                               mFarDepth};
    for (GLuint t : textures) {
      if (t) glDeleteTextures(1, &t);
    }
    mDrawFbo = mResolveFbo = mBackgroundFbo = mBackDepthFbo = mGbufferFbo = 0;
    mDrawColor = mDrawDepth = mResolveColor = mBackgroundDepth = 0;
    mBackgroundColor = mBackDepthTexture = mGPosition = mGNormal = mFarDepth = 0;
  }

  static void litLayout() {
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                          reinterpret_cast<void*>(3 * sizeof(float)));
  }

  void createPrograms() {
    mSkyProgram = linkProgram(shaders::kSkyVertex, shaders::kSkyFragment, "sky");
    mLitProgram = linkProgram(shaders::kLitVertex, shaders::litFragment().c_str(), "lit");
    mFlatProgram = linkProgram(shaders::kFlatVertex, shaders::kFlatFragment, "flat");
    mDiscProgram = linkProgram(shaders::kDiscVertex, shaders::kDiscFragment, "disc");
    mDepthProgram = linkProgram(shaders::kDepthVertex, shaders::kDepthFragment, "depth");
    mDepthSpanProgram =
        linkProgram(shaders::kDepthVertex, shaders::kDepthSpanFragment, "depth span");
    mParticleProgram =
        linkProgram(shaders::kParticleVertex, shaders::kParticleFragment, "particle");
    if (mDeferred) {
      mWaterGbufferProgram = linkProgram(shaders::kLitVertex, shaders::kWaterGbufferFragment,
                                         "water g-buffer", "430 core");
      mWaterResolveProgram = linkProgram(shaders::kSkyVertex,
                                         shaders::waterResolveFragment().c_str(), "water resolve");
    }

    glGenVertexArrays(1, &mEmptyVao);

    glGenVertexArrays(1, &mLitVao);
    glBindVertexArray(mLitVao);
    glGenBuffers(1, &mLitVbo);
    for (MeshIndices* m : {&mAllIndices, &mLightIndices, &mCameraIndices})
      glGenBuffers(1, &m->ebo);
    glBindBuffer(GL_ARRAY_BUFFER, mLitVbo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mAllIndices.ebo);
    litLayout();

    glGenVertexArrays(1, &mSolidVao);
    glBindVertexArray(mSolidVao);
    glGenBuffers(1, &mSolidVbo);
    glBindBuffer(GL_ARRAY_BUFFER, mSolidVbo);
    litLayout();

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

    glGenVertexArrays(1, &mParticleVao);
    glBindVertexArray(mParticleVao);
    glGenBuffers(1, &mParticleVbo);
    glBindBuffer(GL_ARRAY_BUFFER, mParticleVbo);
    litLayout();  // centre + linear colour, 6 floats

    glBindVertexArray(0);
    // Texture units are fixed per sampler; set once.
    glUseProgram(mLitProgram);
    glUniform1i(glGetUniformLocation(mLitProgram, "uShadowMap"), 0);
    glUniform1i(glGetUniformLocation(mLitProgram, "uBackground"), 1);
    glUniform1i(glGetUniformLocation(mLitProgram, "uBackDepth"), 2);
    glUniform1i(glGetUniformLocation(mLitProgram, "uWaterShadowMap"), 3);
    if (mDeferred) {
      glUseProgram(mWaterResolveProgram);
      glUniform1i(glGetUniformLocation(mWaterResolveProgram, "uShadowMap"), 0);
      glUniform1i(glGetUniformLocation(mWaterResolveProgram, "uBackground"), 1);
      glUniform1i(glGetUniformLocation(mWaterResolveProgram, "uWaterShadowMap"), 3);
      glUniform1i(glGetUniformLocation(mWaterResolveProgram, "uGPosition"), 4);
      glUniform1i(glGetUniformLocation(mWaterResolveProgram, "uGNormal"), 5);
      glUniform1i(glGetUniformLocation(mWaterResolveProgram, "uFarDepth"), 6);
    }
    checkGl("program setup");
  }

  /// Makes the context current and the targets match the view (size and samples; the programs
  /// are kept).
  void prepare(const View& view) {
    if (view.width <= 0 || view.height <= 0) {
      throw InputError("renderer: image size must be positive, got " + std::to_string(view.width) +
                       "x" + std::to_string(view.height));
    }
    makeCurrent();
    const int samples = view.antialias == AntiAlias::Msaa ? samplesFor(view.samples) : 1;
    if (view.width != mTargetWidth || view.height != mTargetHeight || samples != mSamples) {
      createTargets(view.width, view.height, samples);
    }
  }

  /// Binds `fbo` at the view's size and clears it.
  void beginPass(GLuint fbo, const View& view) {
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glViewport(0, 0, view.width, view.height);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
    glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
    glClearDepth(1.0);
    glClearStencil(0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
    if (mSamples > 1 && fbo == mDrawFbo)
      glEnable(GL_MULTISAMPLE);
    else
      glDisable(GL_MULTISAMPLE);
  }

  void beginFrame(const View& view) {
    prepare(view);
    beginPass(mDrawFbo, view);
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

  GLint litLoc(const char* name) const { return glGetUniformLocation(mLitProgram, name); }

  /// The view's lighting and material uniforms, on the lit program or the water resolve (same
  /// names; a uniform the program lacks is ignored, location -1).
  void setLitUniforms(const View& view, const Eigen::Matrix4f& viewProj) {
    setLitUniforms(mLitProgram, view, viewProj);
  }
  static void setLitUniforms(GLuint program, const View& view, const Eigen::Matrix4f& viewProj) {
    const auto litLoc = [program](const char* name) { return glGetUniformLocation(program, name); };
    glUseProgram(program);
    glUniformMatrix4fv(litLoc("uViewProj"), 1, GL_FALSE, viewProj.data());
    glUniform3fv(litLoc("uEye"), 1, view.camera.position.data());
    Eigen::Vector3f toLight = -view.light.direction;
    toLight =
        toLight.norm() > 0.0f ? Eigen::Vector3f(toLight.normalized()) : Eigen::Vector3f::UnitY();
    glUniform3fv(litLoc("uToLight"), 1, toLight.data());
    const Eigen::Vector3f lightColor = view.light.color * view.light.intensity;
    glUniform3fv(litLoc("uLightColor"), 1, lightColor.data());
    glUniform3fv(litLoc("uWater"), 1, view.waterColor.data());
    glUniform3fv(litLoc("uHorizon"), 1, view.skyHorizonColor.data());
    glUniform3fv(litLoc("uZenith"), 1, view.skyZenithColor.data());
    const Eigen::Vector3f extent = view.containerMax - view.containerMin;
    // Ten squares across the larger horizontal side: enough to read motion, few enough not to
    // alias at 640 px.
    const float cell = std::max(std::max(extent.x(), extent.z()) / 10.0f, 1e-6f);
    const Eigen::Vector2f origin(view.containerMin.x(), view.containerMin.z());
    glUniform2fv(litLoc("uCheckerOrigin"), 1, origin.data());
    glUniform1f(litLoc("uCheckerSize"), cell);
    const float n = view.look.ior;
    const float f0 = ((n - 1.0f) / (n + 1.0f)) * ((n - 1.0f) / (n + 1.0f));
    glUniform1f(litLoc("uF0"), f0);
    glUniform1f(litLoc("uSpecular"), view.look.specular);
    glUniform1f(litLoc("uShininess"), view.look.shininess);
    glUniform1i(litLoc("uShadows"), 0);
    glUniform1i(litLoc("uAbsorb"), 0);
  }

  /// Uploads the interleaved water mesh once per frame; every pass draws it from the buffer.
  void uploadMesh(const std::vector<float>& interleaved) {
    glBindVertexArray(mLitVao);
    glBindBuffer(GL_ARRAY_BUFFER, mLitVbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)),
                 interleaved.data(), GL_STREAM_DRAW);
  }

  void uploadIndices(MeshIndices& m, const std::uint32_t* indices, std::size_t count) {
    glBindVertexArray(mLitVao);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(count * sizeof(std::uint32_t)),
                 indices, GL_STREAM_DRAW);
    m.count = count;
  }

  void drawMesh(const MeshIndices& m) {
    glBindVertexArray(mLitVao);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ebo);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(m.count), GL_UNSIGNED_INT, nullptr);
  }

  /// Resolves the samples (MSAA), reads the pixels back, flips them to top row first and, with
  /// AntiAlias::Fxaa, anti-aliases them on the CPU (fxaa.h: cheaper than a shader pass on
  /// llvmpipe, which would run the edge search masked on every pixel).
  Image endFrame(const View& view, bool fxaaAllowed = true) {
    if (mSamples > 1) {
      glBindFramebuffer(GL_READ_FRAMEBUFFER, mDrawFbo);
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, mResolveFbo);
      glBlitFramebuffer(0, 0, view.width, view.height, 0, 0, view.width, view.height,
                        GL_COLOR_BUFFER_BIT, GL_NEAREST);
      glBindFramebuffer(GL_READ_FRAMEBUFFER, mResolveFbo);
    } else {
      glBindFramebuffer(GL_READ_FRAMEBUFFER, mDrawFbo);
    }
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
    if (fxaaAllowed && mSamples <= 1 && view.antialias == AntiAlias::Fxaa) return fxaa(image);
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

/// Lit (position + normal) triangles of everything solid besides the water: the floor, the
/// cut-away walls and the obstacles, with one draw per material.
struct SolidGeometry {
  struct Draw {
    GLint first = 0;
    GLsizei count = 0;
    int mode = 2;  ///< 1 floor (checker), 2 solid of albedo
    Eigen::Vector3f albedo = Eigen::Vector3f::Zero();
    bool castsShadow = false;
  };
  std::vector<float> vertices;
  std::vector<Draw> draws;

  void addQuad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
               const Eigen::Vector3f& d) {
    Eigen::Vector3f n = (b - a).cross(c - a);
    n = n.norm() > 0.0f ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::UnitY();
    for (const Eigen::Vector3f* p : {&a, &b, &c, &a, &c, &d}) {
      vertices.insert(vertices.end(), {p->x(), p->y(), p->z(), n.x(), n.y(), n.z()});
    }
  }
  void begin(int mode, const Eigen::Vector3f& albedo, bool casts) {
    Draw d;
    d.first = static_cast<GLint>(vertices.size() / 6);
    d.mode = mode;
    d.albedo = albedo;
    d.castsShadow = casts;
    draws.push_back(d);
  }
  void end() {
    draws.back().count = static_cast<GLsizei>(vertices.size() / 6) - draws.back().first;
  }
  void addVertex(const Eigen::Vector3f& p, const Eigen::Vector3f& n) {
    vertices.insert(vertices.end(), {p.x(), p.y(), p.z(), n.x(), n.y(), n.z()});
  }
};

/// Segments around a sphere or cylinder: a silhouette error under 0.2 % of the radius.
constexpr int kRoundSegments = 48;

/// A SolidShape as lit triangles at its pose: boxes with flat faces, spheres and cylinder
/// sides with smooth per-vertex normals.
void addShape(SolidGeometry& g, const SolidShape& s) {
  const Eigen::Matrix3f& R = s.rotation;
  const Eigen::Vector3f& c = s.centre;
  const Eigen::Vector3f& h = s.halfExtents;
  auto at = [&](float x, float y, float z) -> Eigen::Vector3f {
    return c + R * Eigen::Vector3f(x, y, z);
  };
  g.begin(2, s.color, true);
  switch (s.kind) {
    case SolidShape::Kind::Box: {
      const float x = h.x(), y = h.y(), z = h.z();
      g.addQuad(at(-x, -y, z), at(x, -y, z), at(x, y, z), at(-x, y, z));      // +z
      g.addQuad(at(x, -y, -z), at(-x, -y, -z), at(-x, y, -z), at(x, y, -z));  // -z
      g.addQuad(at(x, -y, z), at(x, -y, -z), at(x, y, -z), at(x, y, z));      // +x
      g.addQuad(at(-x, -y, -z), at(-x, -y, z), at(-x, y, z), at(-x, y, -z));  // -x
      g.addQuad(at(-x, y, z), at(x, y, z), at(x, y, -z), at(-x, y, -z));      // +y
      g.addQuad(at(-x, -y, -z), at(x, -y, -z), at(x, -y, z), at(-x, -y, z));  // -y
      break;
    }
    case SolidShape::Kind::Sphere: {
      const float r = h.x();
      const int rings = kRoundSegments / 2;
      auto unit = [&](int i, int j) -> Eigen::Vector3f {
        const float theta = static_cast<float>(M_PI) * static_cast<float>(i) / rings;
        const float phi = 2.0f * static_cast<float>(M_PI) * static_cast<float>(j) / kRoundSegments;
        return R * Eigen::Vector3f(std::sin(theta) * std::cos(phi), std::cos(theta),
                                   -std::sin(theta) * std::sin(phi));
      };
      for (int i = 0; i < rings; ++i) {
        for (int j = 0; j < kRoundSegments; ++j) {
          const Eigen::Vector3f a = unit(i, j), b = unit(i + 1, j), d = unit(i, j + 1),
                                e = unit(i + 1, j + 1);
          for (const Eigen::Vector3f* n : {&a, &b, &e, &a, &e, &d})
            g.addVertex(c + r * *n, *n);
        }
      }
      break;
    }
    case SolidShape::Kind::Cylinder: {
      const float r = h.x(), l = h.z();
      const Eigen::Vector3f top = R * Eigen::Vector3f::UnitZ();
      for (int j = 0; j < kRoundSegments; ++j) {
        const float p0 = 2.0f * static_cast<float>(M_PI) * static_cast<float>(j) / kRoundSegments;
        const float p1 =
            2.0f * static_cast<float>(M_PI) * static_cast<float>(j + 1) / kRoundSegments;
        const Eigen::Vector3f n0 = R * Eigen::Vector3f(std::cos(p0), std::sin(p0), 0.0f);
        const Eigen::Vector3f n1 = R * Eigen::Vector3f(std::cos(p1), std::sin(p1), 0.0f);
        const Eigen::Vector3f a0 = c + r * n0 - l * top, a1 = c + r * n1 - l * top;
        const Eigen::Vector3f b0 = c + r * n0 + l * top, b1 = c + r * n1 + l * top;
        for (const auto& [p, n] : {std::pair{a0, n0}, std::pair{a1, n1}, std::pair{b1, n1},
                                   std::pair{a0, n0}, std::pair{b1, n1}, std::pair{b0, n0}})
          g.addVertex(p, n);
        // Caps, wound outwards.
        for (const Eigen::Vector3f& p : {Eigen::Vector3f(c + l * top), b0, b1})
          g.addVertex(p, top);
        for (const Eigen::Vector3f& p : {Eigen::Vector3f(c - l * top), a1, a0})
          g.addVertex(p, -top);
      }
      break;
    }
  }
  g.end();
}

/// Bounds of a shape (its bounding sphere).
void addShapeBounds(Bounds& bounds, const SolidShape& s) {
  const float r = s.halfExtents.norm();
  bounds.add(s.centre - Eigen::Vector3f::Constant(r));
  bounds.add(s.centre + Eigen::Vector3f::Constant(r));
}

/// 2D frames: a shape as filled triangles in the plane z (rotation about z taken from the
/// body axes).
std::vector<float> flatShape(const SolidShape& s, float z) {
  std::vector<float> out;
  const Eigen::Vector3f& c = s.centre;
  if (s.kind == SolidShape::Kind::Box) {
    const Eigen::Vector3f ex = s.rotation.col(0) * s.halfExtents.x();
    const Eigen::Vector3f ey = s.rotation.col(1) * s.halfExtents.y();
    const Eigen::Vector3f p[4] = {c - ex - ey, c + ex - ey, c + ex + ey, c - ex + ey};
    for (int k : {0, 1, 2, 0, 2, 3})
      out.insert(out.end(), {p[k].x(), p[k].y(), z});
    return out;
  }
  const float r = s.halfExtents.x();
  for (int j = 0; j < kRoundSegments; ++j) {
    const float p0 = 2.0f * static_cast<float>(M_PI) * static_cast<float>(j) / kRoundSegments;
    const float p1 = 2.0f * static_cast<float>(M_PI) * static_cast<float>(j + 1) / kRoundSegments;
    out.insert(out.end(), {c.x(), c.y(), z, c.x() + r * std::cos(p0), c.y() + r * std::sin(p0), z,
                           c.x() + r * std::cos(p1), c.y() + r * std::sin(p1), z});
  }
  return out;
}

/// The far walls of the container seen from `eye` (each wall whose inner face the camera sees).
void addCutAwayWalls(SolidGeometry& g, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
                     const Eigen::Vector3f& eye) {
  const Eigen::Vector3f albedo(0.62f, 0.64f, 0.66f);
  g.begin(2, albedo, false);
  const float y0 = lo.y(), y1 = hi.y();
  if (eye.z() > lo.z())
    g.addQuad({lo.x(), y0, lo.z()}, {hi.x(), y0, lo.z()}, {hi.x(), y1, lo.z()},
              {lo.x(), y1, lo.z()});
  if (eye.z() < hi.z())
    g.addQuad({lo.x(), y0, hi.z()}, {lo.x(), y1, hi.z()}, {hi.x(), y1, hi.z()},
              {hi.x(), y0, hi.z()});
  if (eye.x() > lo.x())
    g.addQuad({lo.x(), y0, lo.z()}, {lo.x(), y1, lo.z()}, {lo.x(), y1, hi.z()},
              {lo.x(), y0, hi.z()});
  if (eye.x() < hi.x())
    g.addQuad({hi.x(), y0, lo.z()}, {hi.x(), y0, hi.z()}, {hi.x(), y1, hi.z()},
              {hi.x(), y1, lo.z()});
  g.end();
}

void addBox(SolidGeometry& g, const SolidBox& b) {
  const Eigen::Vector3f& l = b.min;
  const Eigen::Vector3f& h = b.max;
  g.begin(2, b.color, true);
  g.addQuad({l.x(), l.y(), h.z()}, {h.x(), l.y(), h.z()}, {h.x(), h.y(), h.z()},
            {l.x(), h.y(), h.z()});  // +z
  g.addQuad({h.x(), l.y(), l.z()}, {l.x(), l.y(), l.z()}, {l.x(), h.y(), l.z()},
            {h.x(), h.y(), l.z()});  // -z
  g.addQuad({h.x(), l.y(), h.z()}, {h.x(), l.y(), l.z()}, {h.x(), h.y(), l.z()},
            {h.x(), h.y(), h.z()});  // +x
  g.addQuad({l.x(), l.y(), l.z()}, {l.x(), l.y(), h.z()}, {l.x(), h.y(), h.z()},
            {l.x(), h.y(), l.z()});  // -x
  g.addQuad({l.x(), h.y(), h.z()}, {h.x(), h.y(), h.z()}, {h.x(), h.y(), l.z()},
            {l.x(), h.y(), l.z()});  // +y
  g.addQuad({l.x(), l.y(), l.z()}, {h.x(), l.y(), l.z()}, {h.x(), l.y(), h.z()},
            {l.x(), l.y(), h.z()});  // -y
  g.end();
}

SolidGeometry solidsOf(const View& view) {
  SolidGeometry g;
  const Eigen::Vector3f& lo = view.containerMin;
  const Eigen::Vector3f& hi = view.containerMax;
  if (view.drawContainer) {
    g.begin(1, Eigen::Vector3f::Zero(), false);
    const float y = lo.y();
    g.addQuad({lo.x(), y, lo.z()}, {lo.x(), y, hi.z()}, {hi.x(), y, hi.z()}, {hi.x(), y, lo.z()});
    g.end();
    if (view.walls == WallStyle::CutAway) addCutAwayWalls(g, lo, hi, view.camera.position);
  }
  for (const SolidBox& b : view.obstacles) {
    if ((b.min.array() < b.max.array()).all() && b.min.allFinite() && b.max.allFinite())
      addBox(g, b);
  }
  for (const SolidShape& s : view.shapes) {
    if (s.centre.allFinite() && s.halfExtents.allFinite() && s.rotation.allFinite() &&
        (s.halfExtents.array() >= 0.0f).all())
      addShape(g, s);
  }
  return g;
}

/// The outline of the floor as GL_LINES.
std::vector<float> floorEdges(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  const float y = lo.y();
  return {lo.x(), y, lo.z(), hi.x(), y, lo.z(), hi.x(), y, lo.z(), hi.x(), y, hi.z(),
          hi.x(), y, hi.z(), lo.x(), y, hi.z(), lo.x(), y, hi.z(), lo.x(), y, lo.z()};
}

/// Indices (ascending) of the sphere impostors that can show in the image: a particle is dropped
/// when, at every pixel of its point sprite's square, a sphere already kept is nearer than this
/// particle's nearest point. The shader writes each sphere's exact depth, which is never farther
/// than its centre's (the front hemisphere), so a kept sphere Q hides a pixel with the depth of
/// Q's centre wherever its disc certainly covers the pixel centre (a quarter pixel inside the
/// rim); a particle P only writes depths at or behind z_P + r (view space, +z towards the eye).
/// P is dropped when every pixel of its square is covered by centres nearer than z_P + r by a
/// margin, so it would lose every depth test: the image does not change. Particles are visited
/// nearest first (depth buckets, then index order) so that the front ones become occluders;
/// particles near the image border, the near plane or the point-size limit are always kept.
/// Sequential and deterministic.
std::vector<std::uint32_t> visibleSpheres(const std::vector<Eigen::Vector3f>& centres, float radius,
                                          const Eigen::Matrix4f& viewMatrix,
                                          const Eigen::Matrix4f& proj, int width, int height,
                                          float maxPointSize, bool multisampled) {
  const float rimMargin = multisampled ? 1.0f : 0.25f;
  const float squareMargin = multisampled ? 1.0f : 0.0f;
  const std::size_t n = centres.size();
  std::vector<float> zView(n), px(n), py(n), size(n);
  float zMin = std::numeric_limits<float>::infinity(), zMax = -zMin;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector4f c = viewMatrix * centres[i].homogeneous();
    const Eigen::Vector4f clip = proj * c;
    zView[i] = c.z();
    if (!(clip.w() > 0.0f) || !c.allFinite()) {
      size[i] = -1.0f;  // behind the eye: the GL clips it; keep it, never an occluder
      continue;
    }
    px[i] = (clip.x() / clip.w() * 0.5f + 0.5f) * width;
    py[i] = (clip.y() / clip.w() * 0.5f + 0.5f) * height;
    size[i] = std::max(proj(1, 1) * radius / clip.w() * height, 1.0f);
    zMin = std::min(zMin, c.z());
    zMax = std::max(zMax, c.z());
  }
  // Nearest first: bucket by view depth (O(n), deterministic: index order inside a bucket).
  constexpr int kBuckets = 4096;
  std::vector<std::uint32_t> order(n);
  {
    std::vector<std::uint32_t> start(kBuckets + 1, 0);
    std::vector<std::uint16_t> bucket(n);
    const float scale = zMax > zMin ? (kBuckets - 1) / (zMax - zMin) : 0.0f;
    for (std::size_t i = 0; i < n; ++i) {
      const int b = size[i] < 0.0f ? 0 : kBuckets - 1 - static_cast<int>((zView[i] - zMin) * scale);
      bucket[i] = static_cast<std::uint16_t>(std::clamp(b, 0, kBuckets - 1));
      ++start[bucket[i] + 1];
    }
    for (int b = 0; b < kBuckets; ++b)
      start[b + 1] += start[b];
    for (std::size_t i = 0; i < n; ++i)
      order[start[bucket[i]]++] = static_cast<std::uint32_t>(i);
  }
  // Per pixel, the view z of the nearest centre known to cover it (-inf: none).
  std::vector<float> cover(static_cast<std::size_t>(width) * height,
                           -std::numeric_limits<float>::infinity());
  std::vector<std::uint8_t> keep(n, 1);
  // Depth margin: well above float rounding of the view transform at these distances.
  const float margin = 1e-4f * std::max(std::abs(zMin), std::abs(zMax)) + 1e-3f * radius;
  for (std::uint32_t i : order) {
    const float s = size[i];
    if (s < 0.0f || s >= maxPointSize) continue;
    const float half = 0.5f * s;
    // Pixels whose centre (x + 0.5) lies in the sprite square [p - half, p + half] (+ 1 pixel).
    const int x0 = static_cast<int>(std::floor(px[i] - half - 0.5f)) - 1;
    const int x1 = static_cast<int>(std::floor(px[i] + half - 0.5f)) + 1;
    const int y0 = static_cast<int>(std::floor(py[i] - half - 0.5f)) - 1;
    const int y1 = static_cast<int>(std::floor(py[i] + half - 0.5f)) + 1;
    if (x0 < 0 || y0 < 0 || x1 >= width || y1 >= height) continue;
    const float front = zView[i] + radius + margin;
    bool hidden = true;
    for (int y = y0; y <= y1 && hidden; ++y) {
      const float* row = &cover[static_cast<std::size_t>(y) * width];
      for (int x = x0; x <= x1; ++x) {
        if (!(row[x] > front)) {
          hidden = false;
          break;
        }
      }
    }
    if (hidden) {
      keep[i] = 0;
      continue;
    }
    // Kept: it writes, at its centre's depth or nearer, every pixel whose centre lies a quarter
    // pixel inside its rim (single-sampled: the shader keeps that fragment). Multisampled
    // sprites are rasterised per sample and shaded at a point that is not always the pixel
    // centre (measured: a quarter-pixel margin let a hidden sphere show), so there the margin is
    // a whole pixel from the rim and from the square's sides.
    const float inner = half - rimMargin;
    const float square = half - squareMargin;
    if (inner <= 0.0f || square <= 0.0f) continue;
    const float inner2 = inner * inner;
    for (int y = y0; y <= y1; ++y) {
      const float dy = (y + 0.5f) - py[i];
      if (std::abs(dy) > square) continue;
      float* row = &cover[static_cast<std::size_t>(y) * width];
      for (int x = x0; x <= x1; ++x) {
        const float dx = (x + 0.5f) - px[i];
        if (std::abs(dx) <= square && dx * dx + dy * dy <= inner2)
          row[x] = std::max(row[x], zView[i]);
      }
    }
  }
  std::vector<std::uint32_t> visible;
  visible.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) visible.push_back(static_cast<std::uint32_t>(i));
  return visible;
}

void validateLook(const View& view) {
  const WaterLook& l = view.look;
  if (!(l.absorptionDistance > 0.0f) || !std::isfinite(l.absorptionDistance) ||
      !(l.absorptionColor.minCoeff() > 0.0f) || !(l.absorptionColor.maxCoeff() <= 1.0f)) {
    throw InputError(
        "renderer: absorption colour components must be in (0, 1] and the distance positive");
  }
  if (!(l.ior >= 1.0f) || !std::isfinite(l.ior) || !(l.shininess >= 1.0f) ||
      !(l.specular >= 0.0f) || !std::isfinite(l.refraction)) {
    throw InputError("renderer: water look out of range (ior >= 1, shininess >= 1, specular >= 0)");
  }
  if (l.shadowMapSize < 64 || l.shadowMapSize > 8192 || l.pcfRadius < 0 || l.pcfRadius > 4) {
    throw InputError("renderer: shadow map size must be in [64, 8192] and PCF radius in [0, 4]");
  }
  if (view.samples < 1 || view.samples > 16) {
    throw InputError("renderer: samples must be in [1, 16], got " + std::to_string(view.samples));
  }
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
  const View defaults;
  mImpl->createTargets(
      width, height,
      defaults.antialias == AntiAlias::Msaa ? mImpl->samplesFor(defaults.samples) : 1);
  mImpl->ensureShadowMap(View{}.look.shadowMapSize);
}

Renderer::~Renderer() = default;

std::string Renderer::rendererString() const {
  return mImpl->mRendererString;
}

Image Renderer::renderMesh(const Mesh& mesh, const View& view) {
  Impl& r = *mImpl;
  validateLook(view);
  const std::size_t vertexCount = mesh.vertices.size();
  const std::uint32_t largestIndex = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mesh.triangles.size(), 65536), std::uint32_t{0},
      [&](const tbb::blocked_range<std::size_t>& range, std::uint32_t m) {
        for (std::size_t i = range.begin(); i < range.end(); ++i) {
          const auto& t = mesh.triangles[i];
          m = std::max({m, t[0], t[1], t[2]});
        }
        return m;
      },
      [](std::uint32_t a, std::uint32_t b) { return std::max(a, b); });
  if (!mesh.triangles.empty() && largestIndex >= vertexCount) {
    throw Error("renderer: mesh triangle index out of range (" + std::to_string(vertexCount) +
                " vertices)");
  }
  const bool haveNormals = mesh.normals.size() == vertexCount;
  if (!haveNormals && !mesh.empty()) areaWeightedNormals(mesh, r.mNormals);
  const std::vector<Eigen::Vector3f>& normals = haveNormals ? mesh.normals : r.mNormals;

  // Minimum and maximum are exact, so the parallel reduction is the same for any split.
  Bounds bounds = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mesh.empty() ? 0 : vertexCount, 65536), Bounds{},
      [&](const tbb::blocked_range<std::size_t>& range, Bounds b) {
        for (std::size_t i = range.begin(); i < range.end(); ++i)
          b.add(mesh.vertices[i]);
        return b;
      },
      [](Bounds a, const Bounds& b) {
        a.lo = a.lo.cwiseMin(b.lo);
        a.hi = a.hi.cwiseMax(b.hi);
        return a;
      });
  if (view.drawContainer) {
    bounds.add(view.containerMin);
    bounds.add(view.containerMax);
  }
  for (const SolidBox& b : view.obstacles) {
    bounds.add(b.min);
    bounds.add(b.max);
  }
  for (const SolidShape& s : view.shapes)
    addShapeBounds(bounds, s);
  const Eigen::Matrix4f viewProj = viewProjection(view, bounds);
  const DepthRange range = depthRange(view, bounds);
  const Eigen::Matrix4f viewMatrix = lookAt(view.camera);
  const SolidGeometry solids = solidsOf(view);
  const bool anyCaster =
      !mesh.empty() || std::any_of(solids.draws.begin(), solids.draws.end(),
                                   [](const SolidGeometry::Draw& d) { return d.castsShadow; });
  const bool shadows = view.look.shadows && anyCaster && bounds.valid();
  const bool absorb = view.look.absorption && !mesh.empty();
  const std::size_t indexCount = mesh.triangles.size() * 3;
  // Single-sampled passes draw only the triangles that can cover a sample (sample_cull.h): the
  // same fragments, a fraction of llvmpipe's per-triangle work. Multisampled passes draw all.
  const int samples = view.antialias == AntiAlias::Msaa ? r.samplesFor(view.samples) : 1;
  const bool cull = view.skipEmptyTriangles && !mesh.empty();
  const bool drawAll = !mesh.empty() && (!cull || samples > 1);
  const Eigen::Matrix4f lightViewProj =
      shadows ? lightViewProjection(view.light, bounds) : Eigen::Matrix4f::Identity();
  if (cull) {
    r.mLightCulled.clear();
    r.mCameraCulled.clear();
    std::vector<CullTarget> targets = {{viewProj, view.width, view.height}};
    std::vector<std::vector<std::uint32_t>*> outs = {&r.mCameraCulled};
    if (shadows) {
      targets.push_back({lightViewProj, view.look.shadowMapSize, view.look.shadowMapSize});
      outs.push_back(&r.mLightCulled);
    }
    r.mCuller.cull(mesh.vertices, mesh.triangles, targets, outs);
  }

  if (!mesh.empty()) {
    r.mScratch.resize(vertexCount * 6);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, vertexCount, 65536),
                      [&](const tbb::blocked_range<std::size_t>& block) {
                        for (std::size_t i = block.begin(); i < block.end(); ++i) {
                          float* dst = &r.mScratch[6 * i];
                          std::memcpy(dst, mesh.vertices[i].data(), 3 * sizeof(float));
                          std::memcpy(dst + 3, normals[i].data(), 3 * sizeof(float));
                        }
                      });
  }

  const ReleaseContext release;
  r.prepare(view);
  if (!mesh.empty()) r.uploadMesh(r.mScratch);
  if (drawAll) r.uploadIndices(r.mAllIndices, mesh.triangles.front().data(), indexCount);
  if (cull) {
    r.uploadIndices(r.mLightIndices, r.mLightCulled.data(), r.mLightCulled.size());
    r.uploadIndices(r.mCameraIndices, r.mCameraCulled.data(), r.mCameraCulled.size());
  }
  const Impl::MeshIndices& lightMesh = cull ? r.mLightIndices : r.mAllIndices;
  const Impl::MeshIndices& cameraMesh = cull ? r.mCameraIndices : r.mAllIndices;
  const Impl::MeshIndices& mainMesh = samples > 1 ? r.mAllIndices : cameraMesh;
  glBindVertexArray(r.mSolidVao);
  glBindBuffer(GL_ARRAY_BUFFER, r.mSolidVbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(solids.vertices.size() * sizeof(float)),
               solids.vertices.data(), GL_STREAM_DRAW);

  if (shadows) {
    r.ensureShadowMap(view.look.shadowMapSize);
    glViewport(0, 0, r.mShadowSize, r.mShadowSize);
    glDisable(GL_MULTISAMPLE);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glClearDepth(1.0);
    // Slope-scaled offset against shadow acne (the receivers add a normal offset too).
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(2.0f, 4.0f);
    glUseProgram(r.mDepthProgram);
    glUniformMatrix4fv(glGetUniformLocation(r.mDepthProgram, "uViewProj"), 1, GL_FALSE,
                       lightViewProj.data());
    glBindFramebuffer(GL_FRAMEBUFFER, r.mWaterShadowFbo);
    glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    if (!mesh.empty()) {
      glDisable(GL_DEPTH_TEST);
      glDisable(GL_POLYGON_OFFSET_FILL);
      glEnable(GL_BLEND);
      glBlendEquation(GL_MAX);
      glUseProgram(r.mDepthSpanProgram);
      glUniformMatrix4fv(glGetUniformLocation(r.mDepthSpanProgram, "uViewProj"), 1, GL_FALSE,
                         lightViewProj.data());
      r.drawMesh(lightMesh);
      glBlendEquation(GL_FUNC_ADD);
      glDisable(GL_BLEND);
      glEnable(GL_DEPTH_TEST);
      glEnable(GL_POLYGON_OFFSET_FILL);
      glUseProgram(r.mDepthProgram);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, r.mShadowFbo);
    glClear(GL_DEPTH_BUFFER_BIT);
    glBindVertexArray(r.mSolidVao);
    for (const auto& d : solids.draws)
      if (d.castsShadow) glDrawArrays(GL_TRIANGLES, d.first, d.count);
    glDisable(GL_POLYGON_OFFSET_FILL);
  }

  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, r.mShadowTexture);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, r.mBackgroundColor);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_2D, r.mBackDepthTexture);
  glActiveTexture(GL_TEXTURE3);
  glBindTexture(GL_TEXTURE_2D, r.mWaterShadowTexture);
  glActiveTexture(GL_TEXTURE0);

  const float boundsRadius = bounds.valid() ? 0.5f * (bounds.hi - bounds.lo).norm() : 1.0f;
  Eigen::Vector3f sigma;
  for (int c = 0; c < 3; ++c)
    sigma[c] = -std::log(view.look.absorptionColor[c]) / view.look.absorptionDistance;
  const Eigen::Vector2f viewport(static_cast<float>(view.width), static_cast<float>(view.height));
  const bool deferred = r.mDeferred && r.mSamples <= 1 && !mesh.empty();
  for (GLuint program : {r.mLitProgram, deferred ? r.mWaterResolveProgram : 0u}) {
    if (program == 0) continue;
    const auto loc = [program](const char* name) { return glGetUniformLocation(program, name); };
    Impl::setLitUniforms(program, view, viewProj);
    glUniform1i(loc("uShadows"), shadows ? 1 : 0);
    glUniform1i(loc("uPcf"), view.look.pcfRadius);
    glUniform1f(loc("uShadowTexel"), 1.0f / static_cast<float>(std::max(r.mShadowSize, 1)));
    glUniform1f(loc("uNormalBias"),
                1.5f * 2.0f * boundsRadius / static_cast<float>(std::max(r.mShadowSize, 1)));
    glUniformMatrix4fv(loc("uLightViewProj"), 1, GL_FALSE, lightViewProj.data());
    // lightViewProjection's orthographic depth spans 2 bounding radii.
    glUniform1f(loc("uLightDepthRange"),
                2.0f * (0.5f * (bounds.hi - bounds.lo).norm() * 1.02f + 1e-4f));
    glUniformMatrix4fv(loc("uView"), 1, GL_FALSE, viewMatrix.data());
    glUniform2fv(loc("uViewport"), 1, viewport.data());
    glUniform1f(loc("uNear"), range.zNear);
    glUniform1f(loc("uFar"), range.zFar);
    glUniform3fv(loc("uSigma"), 1, sigma.data());
    glUniform1f(loc("uRefraction"), view.look.refraction);
    glUniform1i(loc("uAbsorb"), absorb ? 1 : 0);
  }
  glUseProgram(r.mLitProgram);
  glUniform1i(r.litLoc("uAbsorb"), 0);

  const auto drawSolids = [&] {
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glUseProgram(r.mLitProgram);
    glUniform1i(r.litLoc("uAbsorb"), 0);
    glBindVertexArray(r.mSolidVao);
    for (const auto& d : solids.draws) {
      glUniform1i(r.litLoc("uMode"), d.mode);
      glUniform3fv(r.litLoc("uAlbedo"), 1, d.albedo.data());
      // Pushed back so the water's contact line with the floor and walls wins the depth test.
      if (d.mode == 1 || !d.castsShadow) {
        glEnable(GL_POLYGON_OFFSET_FILL);
        glPolygonOffset(1.0f, 1.0f);
      }
      glDrawArrays(GL_TRIANGLES, d.first, d.count);
      glDisable(GL_POLYGON_OFFSET_FILL);
    }
  };

  if (deferred) {
    // Single-sampled: the water is shaded once per pixel instead of once per 4x4 block per
    // triangle (llvmpipe shades whole blocks; a 1M-triangle mesh at 1280x720 has about one
    // triangle per pixel). Sky and solids into the background, whose depth buffer the frame
    // shares; the water's nearest surface into the g-buffer under that depth test, its farthest
    // depth by atomics in the same pass; one full-screen pass shades the water over the
    // background into the frame.
    r.beginPass(r.mBackgroundFbo, view);
    r.drawSky(view);
    drawSolids();
    glBindFramebuffer(GL_FRAMEBUFFER, r.mGbufferFbo);
    const GLuint nearest = 0;
    glClearTexImage(r.mFarDepth, 0, GL_RED_INTEGER, GL_UNSIGNED_INT, &nearest);
    glBindImageTexture(0, r.mFarDepth, 0, GL_FALSE, 0, GL_READ_WRITE, GL_R32UI);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    // Stencil 1 where water is the nearest surface (cleared to 0 with the background).
    glEnable(GL_STENCIL_TEST);
    glStencilFunc(GL_ALWAYS, 1, 0xff);
    glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    glUseProgram(r.mWaterGbufferProgram);
    glUniformMatrix4fv(glGetUniformLocation(r.mWaterGbufferProgram, "uViewProj"), 1, GL_FALSE,
                       viewProj.data());
    r.drawMesh(cameraMesh);
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
    // The background's bytes into the frame, then the water shaded over them only where the
    // stencil says (llvmpipe skips the shader for 4x4 blocks the stencil test rejects whole).
    glBindFramebuffer(GL_READ_FRAMEBUFFER, r.mBackgroundFbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, r.mDrawFbo);
    glBlitFramebuffer(0, 0, view.width, view.height, 0, 0, view.width, view.height,
                      GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_FRAMEBUFFER, r.mDrawFbo);
    glStencilFunc(GL_EQUAL, 1, 0xff);
    glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
    glDisable(GL_DEPTH_TEST);
    glDepthMask(GL_FALSE);
    glActiveTexture(GL_TEXTURE4);
    glBindTexture(GL_TEXTURE_2D, r.mGPosition);
    glActiveTexture(GL_TEXTURE5);
    glBindTexture(GL_TEXTURE_2D, r.mGNormal);
    glActiveTexture(GL_TEXTURE6);
    glBindTexture(GL_TEXTURE_2D, r.mFarDepth);
    glActiveTexture(GL_TEXTURE0);
    glUseProgram(r.mWaterResolveProgram);
    glBindVertexArray(r.mEmptyVao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDisable(GL_STENCIL_TEST);
    glDepthMask(GL_TRUE);
    glEnable(GL_DEPTH_TEST);
  } else {
    if (absorb) {
      // What the water lets through: everything but the water, single-sampled.
      r.beginPass(r.mBackgroundFbo, view);
      r.drawSky(view);
      drawSolids();
      // The farthest water surface per pixel (winding-independent, unlike a back-face pass).
      r.beginPass(r.mBackDepthFbo, view);
      glEnable(GL_DEPTH_TEST);
      glClearDepth(0.0);
      glClear(GL_DEPTH_BUFFER_BIT);
      glClearDepth(1.0);
      glDepthFunc(GL_GREATER);
      glUseProgram(r.mDepthProgram);
      glUniformMatrix4fv(glGetUniformLocation(r.mDepthProgram, "uViewProj"), 1, GL_FALSE,
                         viewProj.data());
      r.drawMesh(cameraMesh);
      glDepthFunc(GL_LESS);
    }

    r.beginPass(r.mDrawFbo, view);
    r.drawSky(view);
    drawSolids();
    if (!mesh.empty()) {
      glUseProgram(r.mLitProgram);
      glUniform1i(r.litLoc("uMode"), 0);
      glUniform1i(r.litLoc("uAbsorb"), absorb ? 1 : 0);
      r.drawMesh(mainMesh);
      glUniform1i(r.litLoc("uAbsorb"), 0);
    }
  }

  const Eigen::Vector3f& lo = view.containerMin;
  const Eigen::Vector3f& hi = view.containerMax;
  if (view.drawContainer) {
    const Eigen::Vector4f edgeColor(0.05f, 0.06f, 0.08f, 1.0f);
    if (view.walls == WallStyle::Glass) {
      r.drawFlat(boxEdges(lo, hi), GL_LINES, viewProj, edgeColor);
      // Faint glass: every wall has the same colour and alpha, so the blend result does not
      // depend on the order the walls overlap in.
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      glDepthMask(GL_FALSE);
      // Water lying against a wall shares its plane: pushed back, the wall loses that depth
      // test everywhere instead of z-fighting into stripes.
      glEnable(GL_POLYGON_OFFSET_FILL);
      glPolygonOffset(1.0f, 1.0f);
      r.drawFlat(boxSideWalls(lo, hi), GL_TRIANGLES, viewProj,
                 Eigen::Vector4f(0.85f, 0.92f, 1.0f, 0.06f));
      glDisable(GL_POLYGON_OFFSET_FILL);
      glDepthMask(GL_TRUE);
      glDisable(GL_BLEND);
    } else if (view.walls == WallStyle::CutAway) {
      r.drawFlat(floorEdges(lo, hi), GL_LINES, viewProj, edgeColor);
    }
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
  // Obstacles over the water (the fluid's discs reach half a spacing past their surface).
  for (const SolidShape& s : view.shapes)
    r.drawFlat(flatShape(s, z), GL_TRIANGLES, viewProj,
               Eigen::Vector4f(s.color.x(), s.color.y(), s.color.z(), 1.0f));

  if (view.drawContainer) {
    // Floor and side walls as solid bands outside the fluid domain, so they never hide a
    // particle that is inside it.
    std::vector<float> walls;
    appendRect(walls, lo.x() - wall, lo.y() - wall, hi.x() + wall, lo.y(), z);
    appendRect(walls, lo.x() - wall, lo.y(), lo.x(), hi.y(), z);
    appendRect(walls, hi.x(), lo.y(), hi.x() + wall, hi.y(), z);
    r.drawFlat(walls, GL_TRIANGLES, viewProj, Eigen::Vector4f(0.18f, 0.19f, 0.21f, 1.0f));
  }
  return r.endFrame(view, /*fxaa=*/false);  // discs carry their own coverage ramp
}

Image Renderer::renderParticles(const std::vector<Eigen::Vector3f>& centres,
                                const std::vector<float>& values, const ParticleStyle& style,
                                const View& view) {
  if (!(style.radius > 0.0f) || !std::isfinite(style.radius)) {
    throw InputError("renderer: particle radius must be positive, got " +
                     std::to_string(style.radius));
  }
  if (values.size() != centres.size()) {
    throw InputError("renderer: " + std::to_string(values.size()) + " values for " +
                     std::to_string(centres.size()) + " particles");
  }
  if (!(style.rangeMax > style.rangeMin) || !std::isfinite(style.rangeMin) ||
      !std::isfinite(style.rangeMax)) {
    throw InputError("renderer: colour range must be finite with max > min");
  }
  if (style.colorMap < 0 || style.colorMap >= static_cast<int>(colorMapNames().size())) {
    throw InputError("renderer: unknown colour map " + std::to_string(style.colorMap));
  }
  if (view.samples < 1 || view.samples > 16) {
    throw InputError("renderer: samples must be in [1, 16], got " + std::to_string(view.samples));
  }
  Impl& r = *mImpl;
  const auto map = static_cast<ColorMap>(style.colorMap);
  Bounds bounds;
  for (const auto& c : centres)
    bounds.add(c);
  if (view.drawContainer) {
    bounds.add(view.containerMin);
    bounds.add(view.containerMax);
  }
  const Eigen::Matrix4f viewMatrix = lookAt(view.camera);
  const DepthRange range = depthRange(view, bounds);
  const float aspect = static_cast<float>(view.width) / static_cast<float>(view.height);
  const Eigen::Matrix4f proj =
      perspective(view.camera.fovYDegrees, aspect, range.zNear, range.zFar);
  const Eigen::Matrix4f viewProj = proj * viewMatrix;

  // Colour-map lookups through a table: 1M particles would otherwise pay 3M pow() calls.
  constexpr int kTable = 1024;
  std::vector<Eigen::Vector3f> table(kTable);
  for (int i = 0; i < kTable; ++i) {
    const Eigen::Vector3f c = colorMapSrgb(map, static_cast<float>(i) / (kTable - 1));
    table[i] = {srgbToLinear(c.x()), srgbToLinear(c.y()), srgbToLinear(c.z())};
  }
  const float scale = (kTable - 1) / (style.rangeMax - style.rangeMin);
  std::vector<std::uint32_t> drawn;
  const bool cull = style.spheres && style.cullHidden && !centres.empty();
  if (cull) {
    drawn = visibleSpheres(centres, style.radius, viewMatrix, proj, view.width, view.height,
                           r.mMaxPointSize,
                           view.antialias == AntiAlias::Msaa && r.samplesFor(view.samples) > 1);
  }
  const std::size_t drawCount = cull ? drawn.size() : centres.size();
  r.mScratch.resize(drawCount * 6);
  for (std::size_t j = 0; j < drawCount; ++j) {
    const std::size_t i = cull ? drawn[j] : j;
    float t = (values[i] - style.rangeMin) * scale;
    if (!(t >= 0.0f)) t = 0.0f;
    const int k = std::min(static_cast<int>(t + 0.5f), kTable - 1);
    float* dst = &r.mScratch[6 * j];
    std::memcpy(dst, centres[i].data(), 3 * sizeof(float));
    std::memcpy(dst + 3, table[k].data(), 3 * sizeof(float));
  }

  const ReleaseContext release;
  r.beginFrame(view);
  r.drawSky(view);
  const Eigen::Vector3f& lo = view.containerMin;
  const Eigen::Vector3f& hi = view.containerMax;
  const SolidGeometry solids = style.spheres ? solidsOf(view) : SolidGeometry{};
  if (style.spheres) {
    glEnable(GL_DEPTH_TEST);
    r.setLitUniforms(view, viewProj);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, r.mShadowTexture);
    glBindVertexArray(r.mSolidVao);
    glBindBuffer(GL_ARRAY_BUFFER, r.mSolidVbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(solids.vertices.size() * sizeof(float)),
                 solids.vertices.data(), GL_STREAM_DRAW);
    for (const auto& d : solids.draws) {
      glUniform1i(r.litLoc("uMode"), d.mode);
      glUniform3fv(r.litLoc("uAlbedo"), 1, d.albedo.data());
      glEnable(GL_POLYGON_OFFSET_FILL);
      glPolygonOffset(1.0f, 1.0f);
      glDrawArrays(GL_TRIANGLES, d.first, d.count);
      glDisable(GL_POLYGON_OFFSET_FILL);
    }
  } else {
    glDisable(GL_DEPTH_TEST);
    if (view.drawContainer) {
      std::vector<float> panel;
      appendRect(panel, lo.x(), lo.y(), hi.x(), hi.y(), 0.5f * (lo.z() + hi.z()));
      r.drawFlat(panel, GL_TRIANGLES, viewProj, Eigen::Vector4f(0.90f, 0.92f, 0.94f, 1.0f));
    }
  }

  if (drawCount > 0) {
    glEnable(GL_PROGRAM_POINT_SIZE);
    glUseProgram(r.mParticleProgram);
    const auto loc = [&r](const char* name) {
      return glGetUniformLocation(r.mParticleProgram, name);
    };
    glUniformMatrix4fv(loc("uView"), 1, GL_FALSE, viewMatrix.data());
    glUniformMatrix4fv(loc("uProj"), 1, GL_FALSE, proj.data());
    glUniform1f(loc("uRadius"), style.radius);
    glUniform1f(loc("uViewportHeight"), static_cast<float>(view.height));
    glUniform1i(loc("uSpheres"), style.spheres ? 1 : 0);
    Eigen::Vector3f toLight = -view.light.direction;
    toLight =
        toLight.norm() > 0.0f ? Eigen::Vector3f(toLight.normalized()) : Eigen::Vector3f::UnitY();
    const Eigen::Vector3f toLightView = viewMatrix.block<3, 3>(0, 0) * toLight;
    glUniform3fv(loc("uToLightView"), 1, toLightView.data());
    const Eigen::Vector3f lightColor = view.light.color * view.light.intensity;
    glUniform3fv(loc("uLightColor"), 1, lightColor.data());
    const Eigen::Vector3f ambient = 0.3f * 0.5f * (view.skyHorizonColor + view.skyZenithColor);
    glUniform3fv(loc("uAmbient"), 1, ambient.data());
    if (style.spheres) {
      glEnable(GL_DEPTH_TEST);
      glDepthFunc(GL_LESS);
    } else {
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    }
    glBindVertexArray(r.mParticleVao);
    glBindBuffer(GL_ARRAY_BUFFER, r.mParticleVbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(r.mScratch.size() * sizeof(float)),
                 r.mScratch.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(drawCount));
    glDisable(GL_BLEND);
    glDisable(GL_PROGRAM_POINT_SIZE);
  }

  if (view.drawContainer) {
    if (style.spheres) {
      if (view.walls == WallStyle::Glass) {
        r.drawFlat(boxEdges(lo, hi), GL_LINES, viewProj,
                   Eigen::Vector4f(0.05f, 0.06f, 0.08f, 1.0f));
      } else if (view.walls == WallStyle::CutAway) {
        r.drawFlat(floorEdges(lo, hi), GL_LINES, viewProj,
                   Eigen::Vector4f(0.05f, 0.06f, 0.08f, 1.0f));
      }
    } else {
      const float z = 0.5f * (lo.z() + hi.z());
      for (const SolidShape& s : view.shapes)
        r.drawFlat(flatShape(s, z), GL_TRIANGLES, viewProj,
                   Eigen::Vector4f(s.color.x(), s.color.y(), s.color.z(), 1.0f));
      const float wall =
          std::max(0.015f * std::max(hi.x() - lo.x(), hi.y() - lo.y()), style.radius);
      std::vector<float> walls;
      appendRect(walls, lo.x() - wall, lo.y() - wall, hi.x() + wall, lo.y(), z);
      appendRect(walls, lo.x() - wall, lo.y(), lo.x(), hi.y(), z);
      appendRect(walls, hi.x(), lo.y(), hi.x() + wall, hi.y(), z);
      r.drawFlat(walls, GL_TRIANGLES, viewProj, Eigen::Vector4f(0.18f, 0.19f, 0.21f, 1.0f));
    }
  }
  // Discs carry their own one-pixel coverage ramp: FXAA would only blur them.
  Image image = r.endFrame(view, /*fxaa=*/style.spheres);
  if (style.legend) drawLegend(image, map, style.rangeMin, style.rangeMax, style.label);
  return image;
}

}  // namespace sluice::render
