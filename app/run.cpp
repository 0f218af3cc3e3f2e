#include "app/run.h"

#include <tbb/global_control.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "app/cache.h"
#include "app/interrupt.h"
#include "app/memory_guard.h"
#include "app/output.h"
#include "app/particle_export.h"
#include "app/probe_output.h"
#include "app/progress.h"
#include "app/video.h"
#include "common/errors.h"
#include "common/version.h"
#include "render/gl/png_io.h"
#include "render/gl/renderer.h"
#include "render/surface/contour2d.h"
#include "render/surface/surface.h"
#include "render/surface/tagging.h"
#include "sim/probes.h"
#include "sim/simulation.h"

namespace sluice::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// Disc radius of a 2D particle over the spacing: slightly more than half so neighbouring discs
/// overlap and the water reads as one region.
constexpr float kDiscRadiusRatio = 0.55f;

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string utcNow() {
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string frameName(int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%05d.png", i);
  return buf;
}

/// "00042": the frame number as the surface exports name it.
std::string frameStem(int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%05d", i);
  return buf;
}

std::string csvOf(const sim::ParticleFrame& frame) {
  std::ostringstream out;
  out.precision(9);
  out << "x,y,z,vx,vy,vz,rho,p\n";
  for (std::size_t i = 0; i < frame.size(); ++i) {
    const auto& x = frame.positions[i];
    const auto& v = frame.velocities[i];
    out << x.x() << ',' << x.y() << ',' << x.z() << ',' << v.x() << ',' << v.y() << ',' << v.z()
        << ',' << (i < frame.densities.size() ? frame.densities[i] : NAN) << ','
        << (i < frame.pressures.size() ? frame.pressures[i] : NAN) << '\n';
  }
  return out.str();
}

/// JSON has no NaN or infinity; a failed run may hold them.
json finiteOrNull(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

/// Everything run.json reports, filled in as the run goes.
struct Report {
  std::string status = "running";
  std::string error;
  double simulationSeconds = 0.0;
  double surfaceSeconds = 0.0;
  double renderSeconds = 0.0;
  double writingSeconds = 0.0;
  int framesPlanned = 0;
  int framesWritten = 0;
  std::string renderer;
  std::size_t surfaceFrames = 0;
  std::size_t particlesRasterized = 0;  // last frame
  std::size_t particlesTagged = 0;      // last frame
  std::size_t particlesIsolated = 0;    // last frame: spray drops (SurfaceStats)
  double tagSeconds = 0.0;
  std::vector<std::string> surfaceExports;  // file kinds written per frame: "vdb", "ply"
  std::size_t particlesDroppedLast = 0;
  std::size_t particlesDroppedTotal = 0;
  std::size_t particlesDroppedMax = 0;
  std::size_t trianglesMin = 0;
  std::size_t trianglesMax = 0;
  std::size_t trianglesLast = 0;
  std::size_t activeVoxelsLast = 0;
  double rasterSeconds = 0.0;
  double smoothSeconds = 0.0;
  double meshSeconds = 0.0;
  int firstFrame = 0;
  int lastFrame = -1;
  double videoSeconds = 0.0;
  std::vector<std::string> videos;
  std::optional<double> lastGoodTime;
  std::string lastGoodFile;
  bool cacheFrames = false;
  int checkpointEvery = 0;
  std::string lastCheckpoint;         // file name in cache/, empty while none
  std::optional<int> resumedFrom;     // frame of the checkpoint a --resume started from
  std::string resumedFromCheckpoint;  // its file name
  std::string interruptedBy;          // "SIGINT", "SIGTERM"
  std::string sourceRun;              // sluice render: the run folder whose cache was rendered
  double probeSeconds = 0.0;
  std::size_t probeSamples = 0;
  std::vector<std::string> probeFiles;
  std::string plots;  // "written", "off", or why they were skipped
  double exportSeconds = 0.0;
  std::size_t exportFrames = 0;
  std::vector<std::string> exportKinds;  // "vtu", "csv"
};

json makeRunJson(const Scene& scene, const RunOptions& options, const StagePlan& plan,
                 const Report& report, const sim::Simulation* simulation,
                 const std::string& started, double wallSeconds) {
  json j;
  j["sluice_version"] = kVersion;
  j["status"] = report.status;
  j["error"] = report.error.empty() ? json(nullptr) : json(report.error);
  j["started_utc"] = started;
  j["finished_utc"] = utcNow();
  j["scene"] = {{"name", scene.name},
                {"path", scene.path.string()},
                {"sha256", scene.sha256},
                {"dimension", scene.sim.dimension}};
  j["threads"] = options.threads;
  j["stages"] = plan.names();
  j["frames_planned"] = report.framesPlanned;
  j["frames_written"] = report.framesWritten;
  j["frame_range"] = {report.firstFrame, report.lastFrame};
  j["views"] = json::array();
  if (scene.output.frames) {
    j["views"].push_back(scene.sim.dimension == 3 ? "surface"
                         : scene.output.region2d  ? "region"
                                                  : "discs");
  }
  if (plan.particles) j["views"].push_back("particles");
  j["video"] = report.videos;
  j["fps"] = scene.fps;
  j["end_time"] = scene.endTime();
  j["image"] = {{"width", scene.view.width}, {"height", scene.view.height}};
  j["wall_seconds"] = {{"simulation", report.simulationSeconds}, {"surface", report.surfaceSeconds},
                       {"render", report.renderSeconds},         {"writing", report.writingSeconds},
                       {"video", report.videoSeconds},           {"total", wallSeconds}};
  if (simulation) {
    const sim::SimStats& s = simulation->stats();
    j["particles"] = {{"fluid", s.fluidParticles},
                      {"boundary", s.boundaryParticles},
                      {"removed", s.removedParticles}};
    int moving = 0;
    for (const auto& o : scene.sim.obstacles)
      moving += o.motion.type != sim::MotionType::None;
    j["boundary"] = {
        {"type", scene.sim.boundaryType == sim::BoundaryType::Repulsive ? "repulsive" : "dynamic"},
        {"obstacles", scene.sim.obstacles.size()},
        {"moving", moving}};
    j["steps"] = s.steps;
    j["simulated_time"] = finiteOrNull(s.time);
    j["time_step"] = {{"min", finiteOrNull(s.minTimeStep)}, {"last", finiteOrNull(s.lastTimeStep)}};
    j["density_deviation"] = {{"max", finiteOrNull(s.maxDensityDeviation)},
                              {"mean", finiteOrNull(s.meanDensityDeviation)}};
    j["sound_speed"] = finiteOrNull(simulation->soundSpeed());
    j["solver_method"] = s.dfsph.active ? "dfsph" : "wcsph";
    if (s.dfsph.active) {
      // Per-step series only for small runs: run.json stays readable.
      constexpr std::size_t kSeriesSteps = 2000;
      auto solve = [&](const sim::PressureSolveStats& st, double bound) {
        json o = {{"bound", bound},
                  {"solves", st.solves},
                  {"iterations", {{"mean", st.iterationsMean()}, {"max", st.iterationsMax}}},
                  {"average_error", {{"mean", st.errorMean()}, {"max", st.errorMax}}},
                  {"max_error", st.residualMax},
                  {"unconverged", st.unconverged}};
        if (st.solves <= kSeriesSteps) {
          o["per_step"] = {{"iterations", st.iterations}, {"average_error", st.errors}};
        }
        return o;
      };
      j["dfsph"] = {{"density", solve(s.dfsph.density, s.dfsph.maxDensityError)},
                    {"divergence", solve(s.dfsph.divergence, s.dfsph.maxDivergenceError)}};
    }
    json stages = json::object();
    for (const auto& [name, seconds] : s.stageSeconds)
      stages[name] = seconds;
    j["solver_stage_seconds"] = stages;
  } else {
    j["particles"] = nullptr;
  }
  j["renderer"] = report.renderer.empty() ? json(nullptr) : json(report.renderer);
  if (plan.surface) {
    j["surface"] = {{"frames", report.surfaceFrames},
                    {"particles_rasterized_last_frame", report.particlesRasterized},
                    {"particles_tagged_last_frame", report.particlesTagged},
                    {"particles_isolated_last_frame", report.particlesIsolated},
                    {"method", scene.surface.method == surface::SmoothMethod::FilterChain
                                   ? "filter_chain"
                                   : "averaged_positions"},
                    {"tagged_raster", scene.surface.taggedRaster},
                    {"mesher", scene.surface.adaptivity > 0.0 ||
                                       scene.surface.mesher == surface::Mesher::OpenVdb
                                   ? "openvdb"
                                   : "sluice"},
                    {"exports", report.surfaceExports},
                    {"particles_dropped_last_frame", report.particlesDroppedLast},
                    {"particles_dropped_total", report.particlesDroppedTotal},
                    {"particles_dropped_max_per_frame", report.particlesDroppedMax},
                    {"triangles_min", report.trianglesMin},
                    {"triangles_max", report.trianglesMax},
                    {"triangles_last_frame", report.trianglesLast},
                    {"active_voxels_last_frame", report.activeVoxelsLast},
                    {"stage_seconds",
                     {{"tag", report.tagSeconds},
                      {"raster", report.rasterSeconds},
                      {"smooth", report.smoothSeconds},
                      {"mesh", report.meshSeconds}}}};
  } else {
    j["surface"] = nullptr;
  }
  j["cache"] = {{"frames", report.cacheFrames},
                {"checkpoint_every", report.checkpointEvery},
                {"last_checkpoint",
                 report.lastCheckpoint.empty() ? json(nullptr) : json(report.lastCheckpoint)},
                {"sim_sha256", scene.simSha256},
                {"look_sha256", scene.lookSha256}};
  j["resumed_from"] = report.resumedFrom ? json{{"frame", *report.resumedFrom},
                                                {"checkpoint", report.resumedFromCheckpoint}}
                                         : json(nullptr);
  j["interrupted_by"] = report.interruptedBy.empty() ? json(nullptr) : json(report.interruptedBy);
  j["source_run"] = report.sourceRun.empty() ? json(nullptr) : json(report.sourceRun);
  if (plan.probes) {
    j["probes"] = {{"count", scene.probes.list.size()},
                   {"samples", report.probeSamples},
                   {"files", report.probeFiles},
                   {"plots", report.plots},
                   {"wall_seconds", report.probeSeconds}};
  } else {
    j["probes"] = nullptr;
  }
  if (plan.exports) {
    j["particle_exports"] = {
        {"kinds", report.exportKinds},
        {"frames", report.exportFrames},
        {"pvd", scene.output.particlesVtu ? json("particles/particles.pvd") : json(nullptr)},
        {"wall_seconds", report.exportSeconds}};
  } else {
    j["particle_exports"] = nullptr;
  }
  if (report.lastGoodTime) {
    j["last_good_state"] = {{"file", report.lastGoodFile}, {"time", *report.lastGoodTime}};
  }
  return j;
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path.string() + "': " + std::strerror(errno));
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string signalName(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "signal " + std::to_string(sig);
}

/// Where a --resume starts: the newest checkpoint that reads back whole and fits the scene.
struct ResumePoint {
  CheckpointInfo info;
  sim::SolverState state;
  sim::SolverState probes;
  std::string file;
};

/// Why the cached run's physics differs from `scene`'s: the differing JSON paths when the cached
/// scene copy can be read, else the two hashes.
std::string physicsDifference(const fs::path& runDir, const Scene& scene,
                              const std::string& cachedHash) {
  std::string why;
  try {
    const Scene cached = loadScene(runDir / "cache" / "scene.json");
    for (const auto& p : simulationDifferences(cached, scene))
      why += (why.empty() ? "" : ", ") + p;
  } catch (const std::exception&) {
    // The copy is gone or damaged: the hashes still tell.
  }
  return why.empty() ? "simulation hash " + cachedHash.substr(0, 12) + " vs " +
                           scene.simSha256.substr(0, 12)
                     : "differs at " + why;
}

std::optional<ResumePoint> findResumePoint(const Scene& scene, const fs::path& dir,
                                           std::ostream& log) {
  const fs::path cacheDir = dir / "cache";
  std::error_code ec;
  if (!fs::is_directory(cacheDir, ec)) {
    throw InputError("--resume: " + dir.string() +
                     " holds no cache/ folder, so there is nothing to resume; run without "
                     "--resume");
  }
  for (const auto& [frame, path] : listCheckpoints(cacheDir)) {
    try {
      const CacheFile file = readCacheFile(path);
      if (file.kind != CacheKind::Checkpoint)
        throw InputError(path.string() + ": not a checkpoint");
      ResumePoint point;
      point.info = checkpointFromArrays(file.arrays, path.string(), &point.state, &point.probes);
      if (point.info.frame != frame)
        throw InputError(path.string() + ": holds frame " + std::to_string(point.info.frame));
      point.file = path.filename().string();
      if (point.info.simSha256 != scene.simSha256) {
        throw InputError("--resume: the scene's physics changed since the run began (" +
                         physicsDifference(dir, scene, point.info.simSha256) +
                         "): resuming would not continue the same simulation; resume with the "
                         "original scene (a copy is in " +
                         (cacheDir / "scene.json").string() + ") or start again with --overwrite");
      }
      if (point.info.lookSha256 != scene.lookSha256) {
        throw InputError(
            "--resume: the scene's camera, lights, materials, render, surface or output settings "
            "changed since the run began: the frames would not match; resume with the original "
            "scene (a copy is in " +
            (cacheDir / "scene.json").string() +
            ") and re-render the whole run afterwards with sluice render");
      }
      return point;
    } catch (const InputError& e) {
      if (std::string(e.what()).rfind("--resume:", 0) == 0) throw;
      log << "sluice: warning: skipping checkpoint " << path.filename().string() << ": " << e.what()
          << '\n';
    }
  }
  throw InputError("--resume: no usable checkpoint in " + cacheDir.string() +
                   " (the run stopped before its first one); start again with --overwrite");
}

/// Frame i of a run's cache, checked to be frame i of this scene's physics.
sim::ParticleFrame readCachedFrame(const fs::path& cacheDir, int i, const Scene& scene) {
  const fs::path path = cacheDir / cacheFrameName(i);
  const CacheFile file = readCacheFile(path);
  if (file.kind != CacheKind::Frame) throw InputError(path.string() + ": not a frame file");
  int index = -1;
  sim::ParticleFrame frame = frameFromArrays(file.arrays, path.string(), &index);
  if (index != i) throw InputError(path.string() + ": holds frame " + std::to_string(index));
  const auto hash = file.arrays.get<std::uint8_t>("sim_sha256");
  if (std::string(hash.begin(), hash.end()) != scene.simSha256) {
    throw InputError(
        "sluice render: the scene's physics differs from the cached run's (" +
        physicsDifference(cacheDir.parent_path(), scene, std::string(hash.begin(), hash.end())) +
        "): the cache cannot show this scene; run it with sluice run instead");
  }
  return frame;
}

/// The frame range a re-render covers: every frame file in the run's cache, which must be
/// contiguous.
std::pair<int, int> cachedFrameRange(const fs::path& cacheDir) {
  int first = -1, last = -1, count = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(cacheDir, ec)) {
    const std::string name = entry.path().filename().string();
    int i = -1;
    if (std::sscanf(name.c_str(), "frame_%d.slc", &i) == 1 && i >= 0 && name == cacheFrameName(i)) {
      first = first < 0 ? i : std::min(first, i);
      last = std::max(last, i);
      ++count;
    }
  }
  if (ec) throw InputError("cannot read " + cacheDir.string() + ": " + ec.message());
  if (count == 0) {
    throw InputError(cacheDir.string() +
                     " holds no cached frames (the run had /output/cache false, or wrote no "
                     "frame yet)");
  }
  if (count != last - first + 1) {
    throw InputError(cacheDir.string() + " holds " + std::to_string(count) + " frames between " +
                     std::to_string(first) + " and " + std::to_string(last) +
                     ": some are missing (resume the run first)");
  }
  return {first, last};
}

}  // namespace

std::vector<std::string> StagePlan::names() const {
  std::vector<std::string> out;
  if (simulate) out.push_back("simulate");
  if (surface) out.push_back("surface");
  if (render) out.push_back("render");
  if (particles) out.push_back("particles");
  if (write) out.push_back("write");
  if (video) out.push_back("video");
  if (probes) out.push_back("probes");
  if (exports) out.push_back("exports");
  return out;
}

StagePlan planStages(const Scene& scene, bool video) {
  StagePlan plan;
  plan.particles = scene.output.particles;
  plan.render = scene.output.frames || plan.particles;
  plan.write = plan.render;
  // Reconstruction only when a frame shows or exports the surface: no grid is built otherwise.
  plan.surface = (scene.output.frames || scene.output.surfaceVdb || scene.output.surfacePly) &&
                 scene.sim.dimension == 3;
  plan.video = plan.render && (video || scene.output.video);
  plan.probes = !scene.probes.list.empty();
  plan.exports = scene.output.particlesVtu || scene.output.particlesCsv;
  return plan;
}

fs::path defaultOutputDir(const Scene& scene) {
  return fs::path("out") / scene.name;
}

void checkScene(const Scene& scene, const fs::path& outputDir, std::ostream& out) {
  // Before anything is allocated: a scene that cannot fit is refused with the estimate.
  const MemoryLimit limit = memoryLimit();
  checkMemory(scene, limit);
  const auto simulation = sim::Simulation::create(scene.sim);
  const sim::SimStats& stats = simulation->stats();
  const sim::ParticleFrame frame = simulation->frame();
  const double dt = simulation->estimateTimeStep();
  const StagePlan plan = planStages(scene);
  std::string stages;
  for (const auto& s : plan.names())
    stages += (stages.empty() ? "" : ", ") + s;

  char line[256];
  out << "scene: " << scene.name << '\n';
  out << "file: " << scene.path.string() << '\n';
  out << "sha256: " << scene.sha256 << '\n';
  out << "dimension: " << scene.sim.dimension << '\n';
  out << "fluid particles: " << stats.fluidParticles << '\n';
  out << "boundary particles: " << stats.boundaryParticles << '\n';
  if (!scene.sim.obstacles.empty()) {
    int moving = 0;
    for (const auto& o : scene.sim.obstacles)
      moving += o.motion.type != sim::MotionType::None;
    out << "obstacles: " << scene.sim.obstacles.size() << " (" << moving << " moving)\n";
  }
  out << "boundary type: "
      << (scene.sim.boundaryType == sim::BoundaryType::Repulsive ? "repulsive" : "dynamic") << '\n';
  std::snprintf(line, sizeof line, "spacing: %g m\n", scene.sim.spacing);
  out << line;
  std::snprintf(line, sizeof line, "smoothing length: %g m (%g x spacing)\n", frame.smoothingLength,
                scene.sim.smoothingRatio);
  out << line;
  std::snprintf(line, sizeof line, "particle mass: %g kg%s\n", frame.particleMass,
                scene.sim.dimension == 2 ? "/m" : "");
  out << line;
  if (scene.sim.method == sim::SolverMethod::Dfsph) {
    std::snprintf(line, sizeof line,
                  "solver: dfsph (max average density error %g, max step %g s)\n",
                  scene.sim.dfsph.maxDensityError, scene.sim.dfsph.maxTimeStep);
  } else {
    std::snprintf(line, sizeof line, "sound speed: %g m/s\n", simulation->soundSpeed());
  }
  out << line;
  std::snprintf(line, sizeof line, "time step (estimated at t = 0): %g s\n", dt);
  out << line;
  const double steps = dt > 0 ? std::ceil(scene.endTime() / dt) : 0.0;
  std::snprintf(line, sizeof line, "steps (estimated): %.0f to t = %g s\n", steps, scene.endTime());
  out << line;
  std::snprintf(line, sizeof line, "memory (particles and neighbour lists): %.1f MiB\n",
                simulation->memoryBytes() / (1024.0 * 1024.0));
  out << line;
  out << "memory estimate (before allocating): " << estimateMemory(scene).describe() << " of "
      << formatBytes(limit.bytes) << " available (" << limit.source << ")\n";
  std::snprintf(line, sizeof line, "frames: %d (%g fps, t = 0 .. %g s)\n", scene.frameCount(),
                scene.fps, scene.frameTime(scene.frameCount() - 1));
  out << line;
  if (scene.output.frames) {
    out << "image size: " << scene.view.width << " x " << scene.view.height << '\n';
    const auto& c = scene.view.camera;
    std::snprintf(
        line, sizeof line, "camera: %s, position (%g, %g, %g), target (%g, %g, %g), fov %g deg\n",
        scene.cameraAuto ? "framed automatically" : "from the scene", c.position.x(),
        c.position.y(), c.position.z(), c.target.x(), c.target.y(), c.target.z(), c.fovYDegrees);
    out << line;
  } else {
    out << "image size: none (output.frames is false)\n";
  }
  if (plan.render) {
    std::string views = scene.output.frames
                            ? (scene.sim.dimension == 3 ? "surface (frames/)" : "discs (frames/)")
                            : "";
    if (plan.particles) {
      const auto fields = render::particleFieldNames();
      const auto maps = render::colorMapNames();
      views += std::string(views.empty() ? "" : ", ") +
               "particles (frames_particles/): " + fields[static_cast<int>(scene.particles.field)] +
               ", " + maps[static_cast<int>(scene.particles.colorMap)] +
               (scene.particles.range ? "" : ", range per frame");
    }
    out << "views: " << views << '\n';
    const auto& anim = scene.cameraAnimation;
    const char* mode = anim.mode == render::CameraAnimation::Mode::Orbit  ? "orbit"
                       : anim.mode == render::CameraAnimation::Mode::Path ? "path"
                                                                          : "fixed";
    std::snprintf(line, sizeof line, "camera motion: %s%s\n", mode,
                  anim.mode == render::CameraAnimation::Mode::Path
                      ? (" (" + std::to_string(anim.keys.size()) + " keys)").c_str()
                      : "");
    out << line;
    if (scene.output.video) out << "video: DIR/video.mp4 (needs ffmpeg)\n";
  }
  if (plan.probes) {
    checkProbeReferences(scene);
    out << "probes: " << scene.probes.list.size() << " in DIR/probes/ (";
    for (std::size_t k = 0; k < scene.probes.list.size(); ++k) {
      const auto& ps = scene.probes.list[k];
      std::snprintf(line, sizeof line, "%s%s %g/s", k ? ", " : "", ps.def.name.c_str(),
                    ps.def.rate);
      out << line;
    }
    out << (scene.probes.plots ? "), with plots" : "), no plots") << "\n";
  }
  if (plan.exports) {
    out << "particle exports: DIR/particles/ ("
        << (scene.output.particlesVtu ? (scene.output.particlesCsv ? "vtu + pvd, csv" : "vtu + pvd")
                                      : "csv")
        << " per frame)\n";
  }
  out << "stages: " << stages << '\n';
  out << "output: " << outputDir.string() << '\n';
}

void runScene(const Scene& scene, const RunOptions& options, std::ostream& out, std::ostream& log) {
  const auto wallStart = Clock::now();
  const std::string started = utcNow();
  StagePlan plan = planStages(scene, options.video);
  const fs::path& dir = options.outputDir;
  const int sceneFrames = scene.frameCount();
  const bool rerender = !options.fromRun.empty();
  plan.simulate = !rerender;
  // Probes sample between frames: a re-render has no simulation to sample.
  if (rerender) plan.probes = false;
  if (options.frames.first >= sceneFrames || options.frames.last >= sceneFrames) {
    throw InputError("--frames " + std::to_string(options.frames.first) + ":" +
                     (options.frames.last >= 0 ? std::to_string(options.frames.last) : "") +
                     ": the scene has frames 0 to " + std::to_string(sceneFrames - 1));
  }
  // Before anything is written or simulated: a missing ffmpeg must not cost a run.
  const fs::path ffmpeg = plan.video ? requireFfmpeg() : fs::path();
  std::optional<ResumePoint> resume;
  if (options.resume) {
    // A run that finished has nothing left to do (its run.json says so).
    std::error_code ec;
    if (fs::exists(dir / "run.json", ec)) {
      try {
        if (json::parse(readText(dir / "run.json")).value("status", "") == "ok") {
          if (!options.quiet)
            out << "sluice: nothing to resume: the run in " << dir.string() << " finished\n";
          return;
        }
      } catch (const json::exception&) {
        // Unreadable run.json (the run died writing it?): the checkpoint decides.
      }
    }
    resume = findResumePoint(scene, dir, log);
  }
  std::pair<int, int> cached{0, -1};
  const fs::path sourceCache = options.fromRun / "cache";
  if (rerender) {
    std::error_code ec;
    if (fs::weakly_canonical(dir, ec) == fs::weakly_canonical(options.fromRun, ec))
      throw InputError("sluice render: the output folder must not be the run folder " +
                       options.fromRun.string() + " (its frames and cache would be replaced); " +
                       "choose another with -o");
    cached = cachedFrameRange(sourceCache);
    // Refuse a different physics before anything is written.
    readCachedFrame(sourceCache, cached.first, scene);
  }
  // A re-render runs no solver: its frames and surfaces must still fit.
  checkMemory(scene, memoryLimit(), !rerender);
  if (plan.probes) checkProbeReferences(scene);
  // Throws before anything is written: an earlier run stays untouched.
  prepareOutputFolder(dir, options.overwrite, plan.write && scene.output.frames,
                      plan.write && plan.particles, resume.has_value());
  const int checkpointEvery = rerender                       ? 0
                              : options.checkpointEvery >= 0 ? options.checkpointEvery
                                                             : scene.output.checkpointEvery;
  const bool cacheFrames = !rerender && scene.output.cache;
  const fs::path cacheDir = dir / "cache";
  if (!rerender && (cacheFrames || checkpointEvery > 0 || options.handleSignals)) {
    std::error_code ec;
    fs::create_directories(cacheDir, ec);
    if (ec) throw InputError("cannot create " + cacheDir.string() + ": " + ec.message());
    // The scene as it ran: --resume and sluice render compare against it.
    if (!resume) writeFileAtomic(cacheDir / "scene.json", scene.source);
  }

  // One limit for every TBB user in the process: the solver and OpenVDB's surface tools.
  std::optional<tbb::global_control> threadLimit;
  if (options.threads > 0) {
    threadLimit.emplace(tbb::global_control::max_allowed_parallelism,
                        static_cast<std::size_t>(options.threads));
    // llvmpipe sizes its own thread pool from this when the context is created.
    ::setenv("LP_NUM_THREADS", std::to_string(options.threads).c_str(), /*overwrite=*/0);
  }

  sim::SimParams params = scene.sim;
  params.threads = options.threads;
  Report report;
  if (scene.output.surfaceVdb) report.surfaceExports.push_back("vdb");
  if (scene.output.surfacePly) report.surfaceExports.push_back("ply");
  if (plan.surface && !report.surfaceExports.empty()) {
    std::error_code ec;
    fs::create_directories(dir / "surface", ec);
    if (ec) throw InputError("cannot create " + (dir / "surface").string() + ": " + ec.message());
  }
  for (const auto& [wanted, name] :
       {std::pair{plan.probes, "probes"}, {plan.exports, "particles"}}) {
    if (!wanted) continue;
    std::error_code ec;
    fs::create_directories(dir / name, ec);
    if (ec) throw InputError("cannot create " + (dir / name).string() + ": " + ec.message());
  }
  if (scene.output.particlesVtu) report.exportKinds.push_back("vtu");
  if (scene.output.particlesCsv) report.exportKinds.push_back("csv");
  report.plots = !plan.probes ? "" : scene.probes.plots ? "pending" : "off";
  report.firstFrame = options.frames.first;
  report.lastFrame = options.frames.last >= 0 ? options.frames.last : sceneFrames - 1;
  if (resume) {
    report.firstFrame = resume->info.firstFrame;
    report.lastFrame = resume->info.lastFrame;
    if (report.lastFrame >= sceneFrames)
      throw InputError("--resume: the checkpoint's frame range ends after the scene's frames");
    report.resumedFrom = resume->info.frame;
    report.resumedFromCheckpoint = resume->file;
  }
  if (rerender) {
    // The cached frames, or the --frames part of them.
    report.firstFrame = std::max(cached.first, options.frames.first);
    report.lastFrame = options.frames.last >= 0 ? options.frames.last : cached.second;
    if (report.firstFrame > report.lastFrame || report.lastFrame > cached.second ||
        options.frames.first < cached.first) {
      throw InputError("sluice render: the cache of " + options.fromRun.string() +
                       " holds frames " + std::to_string(cached.first) + " to " +
                       std::to_string(cached.second));
    }
    report.sourceRun = options.fromRun.string();
  }
  report.cacheFrames = cacheFrames;
  report.checkpointEvery = checkpointEvery;
  report.framesPlanned = report.lastFrame - report.firstFrame + 1;
  std::unique_ptr<sim::Simulation> simulation;

  auto writeRunJson = [&] {
    const json j = makeRunJson(scene, options, plan, report, simulation.get(), started,
                               secondsSince(wallStart));
    writeFileAtomic(dir / "run.json", j.dump(2) + "\n");
  };
  // On failure the original error matters more than a run.json that cannot be written either.
  auto writeRunJsonQuietly = [&] {
    try {
      writeRunJson();
    } catch (const std::exception& e) {
      log << "sluice: error: " << e.what() << '\n';
    }
  };

  // The frames a resumed run already wrote count as written.
  const int startFrame = resume ? resume->info.frame + 1 : rerender ? report.firstFrame : 0;
  if (resume && plan.write) report.framesWritten = std::max(0, startFrame - report.firstFrame);

  std::optional<sim::ProbeRecorder> probes;
  std::optional<InterruptGuard> interrupt;
  if (options.handleSignals) interrupt.emplace();
  int interruptedBy = 0;

  // What stays of frame i besides its images: the cached particles and, every
  // checkpointEvery frames (or when a signal came), the whole solver state.
  auto cacheFrame = [&](const sim::ParticleFrame& frame, int i) {
    if (!cacheFrames) return;
    const auto t0 = Clock::now();
    sim::SolverState arrays = frameArrays(frame, i);
    arrays.put("sim_sha256", reinterpret_cast<const std::uint8_t*>(scene.simSha256.data()),
               scene.simSha256.size());
    writeFileAtomic(cacheDir / cacheFrameName(i), encodeCacheFile(CacheKind::Frame, arrays));
    report.writingSeconds += secondsSince(t0);
  };
  auto endOfFrame = [&](int i) {
    const int signal = interrupt ? interrupt->signal() : 0;
    const bool periodic = checkpointEvery > 0 && (i + 1) % checkpointEvery == 0;
    if (simulation && (signal != 0 || (periodic && i < report.lastFrame))) {
      const auto t0 = Clock::now();
      CheckpointInfo info{i, report.firstFrame, report.lastFrame, scene.simSha256,
                          scene.lookSha256};
      const std::string name = checkpointName(i);
      writeFileAtomic(
          cacheDir / name,
          encodeCacheFile(CacheKind::Checkpoint,
                          checkpointArrays(info, simulation->saveState(),
                                           probes ? probes->saveState() : sim::SolverState{})));
      report.lastCheckpoint = name;
      // Two are kept: a damaged newest one (bad disk) still leaves one to resume from.
      const auto all = listCheckpoints(cacheDir);
      for (std::size_t k = 2; k < all.size(); ++k) {
        std::error_code ec;
        fs::remove(all[k].second, ec);
      }
      report.writingSeconds += secondsSince(t0);
    }
    if (signal != 0) interruptedBy = signal;
  };

  Progress progress(Progress::modeForStderr(options.quiet), log, report.framesPlanned,
                    scene.endTime());
  auto lastProbeFlush = Clock::now();
  auto flushProbes = [&] {
    if (!probes) return;
    const auto t0 = Clock::now();
    writeProbeFiles(dir / "probes", scene, probes->series());
    report.probeSamples = probes->sampleCount();
    report.probeSeconds += secondsSince(t0);
    lastProbeFlush = Clock::now();
  };
  // Steps to t, stopping at every probe sample time on the way (each probe at its own rate,
  // not only at frames).
  auto advance = [&](double t) {
    while (probes) {
      const double next = probes->nextSampleTime();
      if (!(next <= t)) break;
      auto t0 = Clock::now();
      if (next > simulation->stats().time) simulation->advanceTo(next);
      report.simulationSeconds += secondsSince(t0);
      t0 = Clock::now();
      if (probes->sampleDue(*simulation) == 0)
        throw Error("probes: no sample due at t = " + std::to_string(next));
      report.probeSeconds += secondsSince(t0);
    }
    const auto t0 = Clock::now();
    if (t > simulation->stats().time) simulation->advanceTo(t);
    report.simulationSeconds += secondsSince(t0);
  };
  std::vector<std::pair<double, std::string>> pvd;
  try {
    if (!rerender) {
      simulation = sim::Simulation::create(params);
      if (plan.probes) {
        std::vector<sim::ProbeDef> defs;
        for (const auto& ps : scene.probes.list)
          defs.push_back(ps.def);
        probes.emplace(std::move(defs), scene.sim.dimension, scene.sim.kernel, scene.endTime());
        for (const auto& ps : scene.probes.list)
          report.probeFiles.push_back("probes/" + ps.def.name + ".csv");
      }
    }
    if (resume) {
      simulation->restoreState(resume->state);
      if (probes) probes->restoreState(resume->probes);
      // The time index lists every frame exported so far, not only the resumed ones.
      if (plan.exports && scene.output.particlesVtu) {
        for (int k = report.firstFrame; k < startFrame; ++k)
          pvd.emplace_back(scene.frameTime(k), "particles_" + frameStem(k) + ".vtu");
      }
    }
    std::unique_ptr<render::Renderer> renderer;
    if (plan.render) {
      renderer = std::make_unique<render::Renderer>(scene.view.width, scene.view.height);
      report.renderer = renderer->rendererString();
    }
    const float discRadius = kDiscRadiusRatio * static_cast<float>(scene.sim.spacing);

    for (int i = startFrame; i <= report.lastFrame && interruptedBy == 0; ++i) {
      const double t = scene.frameTime(i);
      if (simulation) advance(t);
      if (probes && secondsSince(lastProbeFlush) > 5.0) flushProbes();  // keep partial results
      if (i < report.firstFrame) {                                      // simulated, not rendered
        endOfFrame(i);
        continue;
      }
      auto t0 = Clock::now();
      sim::ParticleFrame frame =
          simulation ? simulation->frame() : readCachedFrame(sourceCache, i, scene);
      cacheFrame(frame, i);
      // The tagging stage: one set of surface tags on the frame for the exports and the
      // reconstruction.
      if (plan.exports || plan.surface) {
        t0 = Clock::now();
        surface::tagFrame(frame, scene.surface.tagging);
        (plan.surface ? report.tagSeconds : report.exportSeconds) += secondsSince(t0);
      }
      if (plan.exports) {
        t0 = Clock::now();
        const std::vector<std::uint8_t>& tags = frame.surfaceTags;
        const std::string stem = "particles_" + frameStem(i);
        if (scene.output.particlesVtu) {
          writeFileAtomic(dir / "particles" / (stem + ".vtu"), vtuOf(frame, tags));
          pvd.emplace_back(frame.time, stem + ".vtu");
          writeFileAtomic(dir / "particles" / "particles.pvd", pvdOf(pvd));
        }
        if (scene.output.particlesCsv)
          writeFileAtomic(dir / "particles" / (stem + ".csv"), particleCsvOf(frame, tags));
        ++report.exportFrames;
        report.exportSeconds += secondsSince(t0);
      }
      render::View view = scene.view;
      view.camera = scene.cameraAnimation.at(t, scene.view.camera);
      // Moving bodies at their pose of this frame.
      if (!scene.sim.obstacles.empty())
        view.shapes = obstacleShapes(scene.sim, scene.obstacleColors, frame.time);

      if (plan.particles) {
        t0 = Clock::now();
        const render::Image image = renderParticleView(*renderer, frame, scene.particles, view);
        report.renderSeconds += secondsSince(t0);
        t0 = Clock::now();
        render::writePng(dir / "frames_particles" / frameName(i), image);
        report.writingSeconds += secondsSince(t0);
      }
      render::Mesh mesh;
      if (plan.surface) {
        t0 = Clock::now();
        surface::SurfaceStats stats;
        const std::string stem = "surface_" + frameStem(i);
        mesh = scene.output.surfaceVdb
                   ? surface::reconstructSurface(frame, scene.surface, &stats,
                                                 dir / "surface" / (stem + ".vdb"))
                   : surface::reconstructSurface(frame, scene.surface, &stats);
        report.surfaceSeconds += secondsSince(t0);
        if (scene.output.surfacePly) {
          t0 = Clock::now();
          surface::writePly(dir / "surface" / (stem + ".ply"), mesh);
          report.writingSeconds += secondsSince(t0);
        }
        report.particlesRasterized = stats.particlesRasterized;
        report.particlesTagged = stats.particlesTagged;
        report.particlesIsolated = stats.particlesIsolated;
        report.particlesDroppedLast = stats.particlesDropped;
        report.particlesDroppedTotal += stats.particlesDropped;
        report.particlesDroppedMax = std::max(report.particlesDroppedMax, stats.particlesDropped);
        report.trianglesMin = report.surfaceFrames == 0
                                  ? stats.triangles
                                  : std::min(report.trianglesMin, stats.triangles);
        report.trianglesMax = std::max(report.trianglesMax, stats.triangles);
        report.trianglesLast = stats.triangles;
        report.activeVoxelsLast = stats.activeVoxels;
        report.tagSeconds += stats.tagSeconds;
        report.rasterSeconds += stats.rasterSeconds;
        report.smoothSeconds += stats.smoothSeconds;
        report.meshSeconds += stats.meshSeconds;
        ++report.surfaceFrames;
      }
      if (plan.render && scene.output.frames) {
        render::Image image;
        if (plan.surface) {
          t0 = Clock::now();
          image = renderer->renderMesh(mesh, view);
        } else if (scene.output.region2d) {
          t0 = Clock::now();
          surface::ContourStats cst;
          const render::Mesh region = surface::contourRegion2d(frame, scene.contour, &cst);
          report.surfaceSeconds += secondsSince(t0);
          report.trianglesLast = cst.triangles;
          t0 = Clock::now();
          // A flat region has no thickness for Beer-Lambert absorption (it would come out
          // clear): it is drawn opaque in the water colour, lit like the 3D surface.
          render::View flat = view;
          flat.look.absorption = false;
          image = renderer->renderMesh(region, flat);
        } else {
          t0 = Clock::now();
          image = renderer->renderDiscs(frame.positions, discRadius, view);
        }
        report.renderSeconds += secondsSince(t0);
        if (plan.write) {
          t0 = Clock::now();
          render::writePng(dir / "frames" / frameName(i), image);
          report.writingSeconds += secondsSince(t0);
        }
      }
      if (plan.write) ++report.framesWritten;
      progress.frameDone(i - report.firstFrame, simulation ? simulation->stats().time : t,
                         simulation ? simulation->stats().steps : 0);
      endOfFrame(i);
    }
    if (plan.video && interruptedBy == 0) {
      const auto t0 = Clock::now();
      if (scene.output.frames) {
        encodeVideo(ffmpeg, dir / "frames", report.firstFrame, scene.fps, dir / "video.mp4");
        report.videos.push_back("video.mp4");
      }
      if (plan.particles) {
        encodeVideo(ffmpeg, dir / "frames_particles", report.firstFrame, scene.fps,
                    dir / "video_particles.mp4");
        report.videos.push_back("video_particles.mp4");
      }
      report.videoSeconds += secondsSince(t0);
    }
    // end need not be a whole number of frame intervals; the run still simulates to it (not
    // with --frames ending early: the frames after B are not wanted).
    const bool toEnd = resume ? resume->info.lastFrame == sceneFrames - 1 : options.frames.last < 0;
    if (simulation && interruptedBy == 0 && toEnd && scene.endTime() > simulation->stats().time) {
      advance(scene.endTime());
    }
    progress.finish();
    if (probes) {
      flushProbes();
      if (scene.probes.plots) {
        const auto t0 = Clock::now();
        const PlotResult plots = plotProbes(dir / "probes");
        report.probeSeconds += secondsSince(t0);
        report.plots = plots.written ? "written" : plots.note;
        if (!plots.written) log << "sluice: note: " << plots.note << '\n';
      }
    }
  } catch (const NumericalError& e) {
    progress.finish();
    try {
      flushProbes();  // the samples up to the failure are results too
    } catch (const std::exception& inner) {
      log << "sluice: error: could not write the probe files: " << inner.what() << '\n';
    }
    report.status = "numerical_failure";
    report.error = e.what();
    if (simulation) {
      try {
        const sim::ParticleFrame good = simulation->lastGoodFrame();
        writeFileAtomic(dir / "last_good_state.csv", csvOf(good));
        report.lastGoodTime = good.time;
        report.lastGoodFile = "last_good_state.csv";
      } catch (const std::exception& inner) {
        log << "sluice: error: could not write the last good state: " << inner.what() << '\n';
      }
    }
    writeRunJsonQuietly();
    throw;
  } catch (const InputError& e) {
    progress.finish();
    report.status = "input_error";
    report.error = e.what();
    writeRunJsonQuietly();
    throw;
  } catch (const std::exception& e) {
    progress.finish();
    report.status = "error";
    report.error = e.what();
    writeRunJsonQuietly();
    throw;
  }

  if (interruptedBy != 0) {
    report.status = "interrupted";
    report.interruptedBy = signalName(interruptedBy);
    const std::string what =
        rerender ? "interrupted by " + report.interruptedBy + "; the frames written are complete"
                 : "interrupted by " + report.interruptedBy + "; checkpoint " +
                       (cacheDir / report.lastCheckpoint).string() +
                       " written; continue with: sluice run " + scene.path.string() + " -o " +
                       dir.string() + " --resume";
    report.error = what;
    writeRunJson();
    throw RunInterrupted(what, interruptedBy);
  }
  report.status = "ok";
  writeRunJson();
  if (!options.quiet) {
    const sim::SimStats s = simulation ? simulation->stats() : sim::SimStats{};
    char line[256];
    std::snprintf(line, sizeof line, "%d frames, %llu steps, t = %g s, %.1f s wall",
                  report.framesWritten, static_cast<unsigned long long>(s.steps), s.time,
                  secondsSince(wallStart));
    if (rerender) {
      std::snprintf(line, sizeof line, "%d frames re-rendered from the cache, %.1f s wall",
                    report.framesWritten, secondsSince(wallStart));
    }
    out << "sluice: done: " << line << "; results in " << dir.string() << "/ (run.json"
        << (plan.write ? ", frames/" : "") << (plan.probes ? ", probes/" : "")
        << (plan.exports ? ", particles/" : "") << ")\n";
  }
}

}  // namespace sluice::app
