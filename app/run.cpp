#include "app/run.h"

#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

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
    j["steps"] = s.steps;
    j["simulated_time"] = finiteOrNull(s.time);
    j["time_step"] = {{"min", finiteOrNull(s.minTimeStep)}, {"last", finiteOrNull(s.lastTimeStep)}};
    j["density_deviation"] = {{"max", finiteOrNull(s.maxDensityDeviation)},
                              {"mean", finiteOrNull(s.meanDensityDeviation)}};
    j["sound_speed"] = finiteOrNull(simulation->soundSpeed());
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
                    {"method", scene.surface.method == surface::SmoothMethod::FilterChain
                                   ? "filter_chain"
                                   : "averaged_positions"},
                    {"tagged_raster", scene.surface.taggedRaster},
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
  std::snprintf(line, sizeof line, "spacing: %g m\n", scene.sim.spacing);
  out << line;
  std::snprintf(line, sizeof line, "smoothing length: %g m (%g x spacing)\n", frame.smoothingLength,
                scene.sim.smoothingRatio);
  out << line;
  std::snprintf(line, sizeof line, "particle mass: %g kg%s\n", frame.particleMass,
                scene.sim.dimension == 2 ? "/m" : "");
  out << line;
  std::snprintf(line, sizeof line, "sound speed: %g m/s\n", simulation->soundSpeed());
  out << line;
  std::snprintf(line, sizeof line, "time step (estimated at t = 0): %g s\n", dt);
  out << line;
  const double steps = dt > 0 ? std::ceil(scene.endTime() / dt) : 0.0;
  std::snprintf(line, sizeof line, "steps (estimated): %.0f to t = %g s\n", steps, scene.endTime());
  out << line;
  std::snprintf(line, sizeof line, "memory (particles and neighbour lists): %.1f MiB\n",
                simulation->memoryBytes() / (1024.0 * 1024.0));
  out << line;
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
  const StagePlan plan = planStages(scene, options.video);
  const fs::path& dir = options.outputDir;
  const int sceneFrames = scene.frameCount();
  if (options.frames.first >= sceneFrames || options.frames.last >= sceneFrames) {
    throw InputError("--frames " + std::to_string(options.frames.first) + ":" +
                     (options.frames.last >= 0 ? std::to_string(options.frames.last) : "") +
                     ": the scene has frames 0 to " + std::to_string(sceneFrames - 1));
  }
  // Before anything is written or simulated: a missing ffmpeg must not cost a run.
  const fs::path ffmpeg = plan.video ? requireFfmpeg() : fs::path();
  if (plan.probes) checkProbeReferences(scene);
  // Throws before anything is written: an earlier run stays untouched.
  prepareOutputFolder(dir, options.overwrite, plan.write && scene.output.frames,
                      plan.write && plan.particles);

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

  Progress progress(Progress::modeForStderr(options.quiet), log, report.framesPlanned,
                    scene.endTime());
  std::optional<sim::ProbeRecorder> probes;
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
    simulation = sim::Simulation::create(params);
    if (plan.probes) {
      std::vector<sim::ProbeDef> defs;
      for (const auto& ps : scene.probes.list)
        defs.push_back(ps.def);
      probes.emplace(std::move(defs), scene.sim.dimension, scene.sim.kernel, scene.endTime());
      for (const auto& ps : scene.probes.list)
        report.probeFiles.push_back("probes/" + ps.def.name + ".csv");
    }
    std::unique_ptr<render::Renderer> renderer;
    if (plan.render) {
      renderer = std::make_unique<render::Renderer>(scene.view.width, scene.view.height);
      report.renderer = renderer->rendererString();
    }
    const float discRadius = kDiscRadiusRatio * static_cast<float>(scene.sim.spacing);

    for (int i = 0; i <= report.lastFrame; ++i) {
      const double t = scene.frameTime(i);
      advance(t);
      if (probes && secondsSince(lastProbeFlush) > 5.0) flushProbes();  // keep partial results
      if (i < report.firstFrame) continue;                              // simulated, not rendered
      auto t0 = Clock::now();
      const sim::ParticleFrame frame = simulation->frame();
      if (plan.exports) {
        t0 = Clock::now();
        const std::vector<std::uint8_t> tags = surface::tagSurface(frame, scene.surface.tagging);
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
      progress.frameDone(i - report.firstFrame, simulation->stats().time,
                         simulation->stats().steps);
    }
    if (plan.video) {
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
    if (options.frames.last < 0 && scene.endTime() > simulation->stats().time) {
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

  report.status = "ok";
  writeRunJson();
  if (!options.quiet) {
    const sim::SimStats& s = simulation->stats();
    char line[256];
    std::snprintf(line, sizeof line, "%d frames, %llu steps, t = %g s, %.1f s wall",
                  report.framesWritten, static_cast<unsigned long long>(s.steps), s.time,
                  secondsSince(wallStart));
    out << "sluice: done: " << line << "; results in " << dir.string() << "/ (run.json"
        << (plan.write ? ", frames/" : "") << (plan.probes ? ", probes/" : "")
        << (plan.exports ? ", particles/" : "") << ")\n";
  }
}

}  // namespace sluice::app
