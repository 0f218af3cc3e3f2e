#pragma once
/// @file
/// Offscreen OpenGL renderer on OSMesa (llvmpipe). Knows meshes, discs and images; nothing of
/// particle physics.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "render/common/image.h"
#include "render/common/mesh.h"

namespace sluice::render {

struct Camera {
  Eigen::Vector3f position{0.0f, 1.0f, 3.0f};  ///< m
  Eigen::Vector3f target{0.0f, 0.0f, 0.0f};    ///< m
  Eigen::Vector3f up{0.0f, 1.0f, 0.0f};
  float fovYDegrees = 45.0f;  ///< vertical field of view, degrees
};

struct Light {
  Eigen::Vector3f direction{-0.4f, -1.0f, -0.3f};  ///< direction the light travels (world)
  Eigen::Vector3f color{1.0f, 1.0f, 1.0f};         ///< linear RGB
  float intensity = 1.0f;
};

/// How the container's side walls are drawn in 3D frames.
enum class WallStyle {
  Glass,    ///< all four walls as faint glass, with their edges
  CutAway,  ///< the walls facing the camera are removed; the far walls are opaque and lit
  Hidden,   ///< floor only
};

/// A solid box (an obstacle) drawn with its own colour; it casts and receives shadows.
struct SolidBox {
  Eigen::Vector3f min{0.0f, 0.0f, 0.0f};     ///< m
  Eigen::Vector3f max{0.0f, 0.0f, 0.0f};     ///< m
  Eigen::Vector3f color{0.6f, 0.35f, 0.2f};  ///< linear RGB albedo
};

/// An obstacle of any shape at its current pose, drawn with its own colour. In 3D frames it is
/// lit and casts and receives shadows like a SolidBox; in 2D frames (renderDiscs, the disc
/// particle view) it is a filled rectangle or disc in the plane z = 0, over the water.
struct SolidShape {
  enum class Kind { Box, Sphere, Cylinder };
  Kind kind = Kind::Box;
  Eigen::Vector3f centre{0.0f, 0.0f, 0.0f};                ///< m
  Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();  ///< body axes in world coordinates
  /// m. Box: half sizes along the body axes. Sphere: x is the radius. Cylinder: x is the radius,
  /// z half the length along the body z axis.
  Eigen::Vector3f halfExtents{0.1f, 0.1f, 0.1f};
  Eigen::Vector3f color{0.6f, 0.35f, 0.2f};  ///< linear RGB albedo
};

/// Optical model of the water and the effects a 3D mesh frame uses (docs/rendering.md).
struct WaterLook {
  /// Beer-Lambert absorption: the fraction of each channel that survives absorptionDistance of
  /// water (linear RGB, each in (0, 1]); sigma_c = -ln(absorptionColor_c) / absorptionDistance.
  Eigen::Vector3f absorptionColor{0.35f, 0.70f, 0.85f};
  float absorptionDistance = 0.25f;  ///< m, > 0
  /// Screen-space refraction: the background is looked up displaced by refraction x the
  /// view-space normal's xy, in units of the image height (0 disables the displacement).
  float refraction = 0.03f;
  float ior = 1.33f;         ///< index of refraction; Fresnel F0 = ((n - 1) / (n + 1))^2
  float specular = 0.6f;     ///< weight of the Blinn-Phong highlight
  float shininess = 96.0f;   ///< Blinn-Phong exponent
  bool absorption = true;    ///< false: opaque water of waterColor (no refraction either)
  bool shadows = true;       ///< one shadow map from the light, sampled with PCF
  int shadowMapSize = 1024;  ///< texels per side, [64, 8192]
  int pcfRadius = 1;         ///< PCF kernel (2r + 1)^2 bilinear taps, [0, 4]
};

/// How a frame's edges are anti-aliased (docs/rendering.md, "Anti-aliasing").
enum class AntiAlias {
  /// Single-sampled, then FXAA (Lottes 2009): a post-process that finds luma edges in the
  /// finished frame and blends across them; pixels away from edges keep their exact bytes.
  /// About 15 ms per 1280x720 frame on llvmpipe, against 300-400 ms for 4x multisampling of a
  /// 1M-triangle mesh.
  Fxaa,
  Msaa,  ///< multisampling with View::samples samples per pixel
  None,  ///< single-sampled, no post-process
};

/// What the renderer needs to know of a scene, besides the geometry.
struct View {
  int width = 640;   ///< pixels
  int height = 360;  ///< pixels
  Camera camera;
  Light light;
  Eigen::Vector3f waterColor{0.15f, 0.45f, 0.75f};  ///< linear RGB
  /// Background gradient, linear RGB, blended by pixel row from skyHorizonColor at the bottom
  /// edge to skyZenithColor at the top edge: row r (top first) of an h-row image gets
  /// t = (h - r - 0.5) / h. Water reflects the same two colours by the reflected ray's elevation.
  Eigen::Vector3f skyHorizonColor{0.78f, 0.85f, 0.93f};
  Eigen::Vector3f skyZenithColor{0.28f, 0.46f, 0.76f};
  bool drawContainer = true;  ///< draw the tank floor, wall edges and faint walls
  Eigen::Vector3f containerMin{0.0f, 0.0f, 0.0f};  ///< m
  Eigen::Vector3f containerMax{1.0f, 1.0f, 1.0f};  ///< m
  WallStyle walls = WallStyle::Glass;              ///< 3D frames
  std::vector<SolidBox> obstacles;                 ///< 3D frames
  std::vector<SolidShape> shapes;                  ///< obstacles of any shape and pose, 2D and 3D
  WaterLook look;                                  ///< 3D mesh frames
  AntiAlias antialias = AntiAlias::Fxaa;
  /// With AntiAlias::Msaa: samples per pixel, 1 (off), 2, 4 or 8 (clamped to what the GL
  /// offers); resolved in sRGB-encoded space. Ignored (but still validated) otherwise.
  int samples = 4;
  /// Mesh frames: single-sampled passes (the shadow maps, and every camera pass unless MSAA)
  /// are sent only the triangles that can cover a sample centre of their target; a mesh finer
  /// than the pixels is mostly triangles that give no fragment. The image is the same byte for
  /// byte; false sends every triangle (for tests and comparisons).
  bool skipEmptyTriangles = true;
};

/// Particle view: every particle a shaded sphere (3D) or a flat disc (2D) coloured by a scalar
/// through a colour map (render/common/colormap.h), with a legend drawn into the frame.
struct ParticleStyle {
  float radius = 0.01f;   ///< m, > 0
  bool spheres = true;    ///< true: lit sphere impostors with depth; false: flat discs
  int colorMap = 0;       ///< a render::ColorMap value (int so this header needs no colormap.h)
  float rangeMin = 0.0f;  ///< value mapped to the low end of the colour map
  float rangeMax = 1.0f;  ///< value mapped to the high end (> rangeMin)
  bool legend = true;     ///< draw the colour bar with its range and label
  /// Spheres: skip, before drawing, every particle that the spheres in front of it hide at every
  /// pixel it could touch (an exact, conservative test on the CPU, docs/rendering.md); the image
  /// is the same byte for byte, most of a block's interior is never sent to the GL. False draws
  /// every particle (for tests and comparisons).
  bool cullHidden = true;
  std::string label;  ///< legend title, e.g. "speed m/s"
};

/// Owns one OSMesa context (OpenGL 3.3+ core profile on llvmpipe), its compiled shaders and its
/// framebuffers; reuse it for every frame of a run. The context is current only during a call,
/// so a Renderer may be used from any thread, one call at a time. Output is deterministic: the
/// same input gives the same bytes, whatever the call history or LP_NUM_THREADS. See
/// docs/rendering.md for the shading model and the measured speed.
class Renderer {
 public:
  /// Creates the context, compiles the shaders and allocates framebuffers of the given size
  /// (a View of another size reallocates them). Throws InputError for a non-positive size and
  /// Error, with the GL info log, if OSMesa or a shader fails.
  Renderer(int width, int height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Shades a water mesh (diffuse + Blinn-Phong + Schlick-Fresnel sky reflection) under one
  /// directional light over a sky gradient, with the container floor, edges and faint walls when
  /// view.drawContainer. The mesh is drawn two-sided with the normal turned towards the eye, so
  /// flipped winding or normals still show the surface; missing normals are computed
  /// (area-weighted). An empty mesh gives background and container only. Returns a
  /// view.width x view.height image, top row first. Throws InputError for an unusable camera
  /// (target == position, up parallel to the view direction, fov outside (0, 180)) and Error
  /// for a triangle index out of range.
  Image renderMesh(const Mesh& mesh, const View& view);

  /// 2D scenes: particles drawn as discs of the given radius (m, > 0, else InputError) in the
  /// plane z = centre.z, seen through view.camera (normally on +z looking along -z), water
  /// coloured and darker towards the container floor; the container's back panel, floor and
  /// side walls are drawn around them when view.drawContainer. A radius of about 0.75 x the
  /// particle spacing reads as continuous water.
  Image renderDiscs(const std::vector<Eigen::Vector3f>& centres, float radius, const View& view);

  /// Particle view: `values[i]` (same length as `centres`, else InputError) mapped through
  /// style.colorMap over [rangeMin, rangeMax] (clamped). Spheres are drawn as point-sprite
  /// impostors with exact per-pixel depth and Lambert shading under view.light over the sky and
  /// floor; discs as flat circles in painter's order. The legend is drawn last, in the top-left
  /// corner. Throws InputError for a bad radius, range or colour map.
  Image renderParticles(const std::vector<Eigen::Vector3f>& centres,
                        const std::vector<float>& values, const ParticleStyle& style,
                        const View& view);

  /// "GL_RENDERER; OpenGL GL_VERSION", e.g. "llvmpipe (LLVM 15.0.6, 256 bits); OpenGL 4.5
  /// (Core Profile) Mesa 22.3.6", for run.json.
  std::string rendererString() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> mImpl;
};

}  // namespace sluice::render
