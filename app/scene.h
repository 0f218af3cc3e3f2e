#pragma once
/// @file
/// Scene files: JSON with comments, SI units, loaded strictly. Every key is documented in
/// docs/scene-format.md (a unit test parses that table against this loader).
///
/// Errors are collected over the whole file and thrown together as one sluice::InputError whose
/// messages each read `<file name>: <JSON path>: <what is wrong>`, e.g.
/// `dam.json: /fluid/0/max: expected 3 numbers, got 2`.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "app/views.h"
#include "render/common/camera_path.h"
#include "render/gl/renderer.h"
#include "render/surface/contour2d.h"
#include "render/surface/surface.h"
#include "sim/params.h"
#include "sim/probes.h"

namespace sluice::app {

/// Which outputs a scene asks for. A stage no output needs is never run.
struct OutputOptions {
  bool frames = true;         ///< rendered PNG frames in DIR/frames/
  bool particles = false;     ///< the colour-mapped particle view in DIR/frames_particles/
  bool video = false;         ///< encode the frame folders to DIR/video*.mp4 with ffmpeg
  bool surfaceVdb = false;    ///< /surface/export_vdb: DIR/surface/surface_NNNNN.vdb per frame
  bool surfacePly = false;    ///< /surface/export_ply: DIR/surface/surface_NNNNN.ply per frame
  bool region2d = false;      ///< /surface/view_2d = "region": 2D frames as a filled water region
  bool particlesVtu = false;  ///< /output/export_vtu: DIR/particles/particles_NNNNN.vtu + .pvd
  bool particlesCsv = false;  ///< /output/export_csv: DIR/particles/particles_NNNNN.csv
};

/// A reference time series drawn over a probe's plot (e.g. Martin & Moyce 1952): its columns
/// are mapped to the probe's units as time = time_scale * T + time_offset, value = value_scale *
/// V + value_offset.
struct ProbeReference {
  std::filesystem::path file;  ///< resolved against the scene file's folder
  std::string fileText;        ///< the path as the scene wrote it (for messages and run.json)
  std::string timeColumn;      ///< empty: the file's first column
  std::string valueColumn;     ///< empty: the file's second column
  double timeScale = 1.0, timeOffset = 0.0;
  double valueScale = 1.0, valueOffset = 0.0;
  std::string label;   ///< legend entry; empty: the file name
  std::string column;  ///< the probe column it compares with; empty: the first value column
};

/// One probe of /probes, with what its plot overlays.
struct ProbeSettings {
  sim::ProbeDef def;
  std::optional<ProbeReference> reference;
  std::string pointer;  ///< its JSON path, for messages
};

/// /probes: measurements written to DIR/probes/ (docs/probes.md).
struct ProbesOptions {
  std::vector<ProbeSettings> list;
  bool plots = true;  ///< a PNG per CSV (python3 with matplotlib; skipped with a note without)
};

/// A loaded, validated scene: plain structs in SI units, ready for the stages.
struct Scene {
  std::string name;                ///< from "name", else the file stem; names DIR out/<name>/
  std::filesystem::path path;      ///< the file it was loaded from (as given)
  std::string sha256;              ///< lowercase hex SHA-256 of the file's bytes
  sim::SimParams sim;              ///< physics and solver (endTime = time.end)
  surface::SurfaceParams surface;  ///< 3D surface reconstruction
  surface::ContourParams contour;  ///< 2D water region (output.region2d)
  render::View view;               ///< camera, light, water colour, image size, container
  bool cameraAuto = false;         ///< true when the camera was framed automatically
  double fps = 30.0;               ///< output frames per simulated second, 1/s
  OutputOptions output;
  ParticleViewSettings particles;           ///< /particles: the particle view
  render::CameraAnimation cameraAnimation;  ///< /camera/mode, orbit, path (view.camera = fixed)
  ProbesOptions probes;                     ///< /probes

  double endTime() const { return sim.endTime; }
  /// Output frames: frame 0 at t = 0, then every 1/fps up to and including the end time.
  int frameCount() const;
  /// Simulated time of output frame i, s.
  double frameTime(int i) const;
};

/// Loads and validates a scene file. Throws InputError (all problems of the file at once) for a
/// missing or unreadable file, a syntax error (with line and column), an unknown key (with a
/// "did you mean" hint), a wrong type, an out-of-range value or an inconsistent combination.
Scene loadScene(const std::filesystem::path& path);

/// Same as loadScene, from text already in memory. `displayName` prefixes every message
/// (normally the file name); `path` is stored in the Scene and names its default stem.
Scene parseScene(std::string_view text, const std::string& displayName,
                 const std::filesystem::path& path);

/// Camera that frames the container: 3D looks at its centre from the front-right and above;
/// 2D looks along -z at the container rectangle. Used when the scene has no camera position.
render::Camera autoCamera(const sim::Box& container, int dimension, float fovYDegrees,
                          double aspect);

/// Levenshtein distance, for "did you mean" hints.
std::size_t editDistance(std::string_view a, std::string_view b);

}  // namespace sluice::app
