// Nothing lost: a run killed with SIGKILL, or stopped with SIGINT/SIGTERM, continues with
// --resume to the frames an uninterrupted run writes (compared with sluice diff, and the cached
// particle states compared number by number: they must be bit-identical, also when the resumed
// part runs on another thread count); a second signal aborts at once; a file size limit
// (RLIMIT_FSIZE, as a full disk) mid-run exits 2 with every file written still whole; sluice
// render re-renders the cache for a new look and refuses a new physics.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "app/cache.h"
#include "cli_util.h"
#include "render/gl/png_io.h"

namespace {

using namespace cli_test;
using nlohmann::json;
namespace app = sluice::app;

const std::string kScene = sourcePath("scenes/test/resume_2d.json");
constexpr int kFrames = 13;  // resume_2d: 0.3 s at 40 fps

std::string pngName(int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%05d.png", i);
  return buf;
}

/// A sluice process started in the background, stderr to a file.
struct Child {
  pid_t pid = -1;
  fs::path errFile;
};

Child spawn(const std::vector<std::string>& args, const fs::path& cwd, rlim_t fileLimit = 0) {
  Child c;
  c.errFile = cwd / (".stderr_" + fs::path(args[4]).filename().string());
  std::vector<std::string> all{SLUICE_EXE};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string err = c.errFile.string();
  const std::string dir = cwd.string();
  c.pid = ::fork();
  if (c.pid == 0) {
    // Child: only async-signal-safe calls until exec.
    if (::chdir(dir.c_str()) != 0) ::_exit(126);
    const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int null = ::open("/dev/null", O_RDWR);
    if (fd < 0 || null < 0) ::_exit(126);
    ::dup2(fd, 2);
    ::dup2(null, 1);
    ::dup2(null, 0);
    if (fileLimit > 0) {
      const rlimit limit{fileLimit, fileLimit};
      ::setrlimit(RLIMIT_FSIZE, &limit);
    }
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return c;
}

int waitFor(const Child& c) {
  int status = 0;
  ::waitpid(c.pid, &status, 0);
  return status;
}

/// Waits until `path` exists (or the child ends, or 60 s pass). True when it appeared while the
/// child still ran.
bool waitForFile(const Child& c, const fs::path& path) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(path)) return true;
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) == c.pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

bool waitForText(const Child& c, const std::string& text) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    if (readFile(c.errFile).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

std::string args(const fs::path& dir, const std::string& extra = "") {
  return "run -q " + quote(kScene) + " -o " + quote(dir.string()) + " " + extra;
}

/// The uninterrupted run every test compares against, made once.
class Resume : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sReference = new TempDir("resume_reference");
    const Result r = runSluice(args(sReference->path() / "run", "--threads 2"), sReference->path());
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete sReference;
    sReference = nullptr;
  }
  static fs::path reference() { return sReference->path() / "run"; }

  /// Same frames (sluice diff, exact) and bit-identical cached particles as the reference.
  static void expectSameAsReference(const fs::path& dir) {
    const Result d = runSluice("diff -q " + quote((reference() / "frames").string()) + " " +
                                   quote((dir / "frames").string()),
                               dir);
    EXPECT_EQ(d.code, 0) << d.out << d.err;
    EXPECT_NE(d.out.find(std::to_string(kFrames) + " within tolerance"), std::string::npos)
        << d.out;
    for (int i = 0; i < kFrames; ++i) {
      SCOPED_TRACE("frame " + std::to_string(i));
      const auto a = app::readCacheFile(reference() / "cache" / app::cacheFrameName(i));
      const auto b = app::readCacheFile(dir / "cache" / app::cacheFrameName(i));
      const auto fa = app::frameFromArrays(a.arrays, "a");
      const auto fb = app::frameFromArrays(b.arrays, "b");
      ASSERT_EQ(fa.size(), fb.size());
      EXPECT_EQ(fa.time, fb.time);
      float maxDiff = 0.0f;
      for (std::size_t k = 0; k < fa.size(); ++k) {
        maxDiff = std::max(maxDiff, (fa.positions[k] - fb.positions[k]).cwiseAbs().maxCoeff());
        maxDiff = std::max(maxDiff, (fa.velocities[k] - fb.velocities[k]).cwiseAbs().maxCoeff());
        maxDiff = std::max(maxDiff, std::abs(fa.densities[k] - fb.densities[k]));
      }
      // The solver is deterministic (per-particle sums in a stable cell order, whatever the
      // thread count): a resumed run is not close to the uninterrupted one, it is the same.
      EXPECT_EQ(maxDiff, 0.0f);
    }
    const json j = json::parse(readFile(dir / "run.json"));
    const json ref = json::parse(readFile(reference() / "run.json"));
    EXPECT_EQ(j["status"], "ok");
    EXPECT_EQ(j["frames_written"], kFrames);
    EXPECT_EQ(j["steps"], ref["steps"]);
    EXPECT_EQ(j["simulated_time"], ref["simulated_time"]);
  }

  static TempDir* sReference;
};
TempDir* Resume::sReference = nullptr;

TEST_F(Resume, AKilledRunResumesToTheFramesOfAnUninterruptedOne) {
  TempDir tmp("resume_kill");
  const fs::path dir = tmp.path() / "run";
  const Child c = spawn({"run", "-q", kScene, "-o", dir.string(), "--threads", "2"}, tmp.path());
  // Killed once the checkpoint after frame 3 exists: mid-run, between checkpoints.
  ASSERT_TRUE(waitForFile(c, dir / "cache" / app::checkpointName(3)))
      << "the run ended before its second checkpoint: " << readFile(c.errFile);
  ::kill(c.pid, SIGKILL);
  const int status = waitFor(c);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  ASSERT_FALSE(fs::exists(dir / "frames" / "frame_00012.png")) << "killed too late";

  // A plain run refuses to mix into it; --resume continues it, on one thread.
  EXPECT_EQ(runSluice(args(dir), tmp.path()).code, 2);
  const Result r = runSluice(args(dir, "--resume --threads 1"), tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(readFile(dir / "run.json"));
  EXPECT_GE(j["resumed_from"]["frame"].get<int>(), 3);
  expectSameAsReference(dir);
  // Resuming a finished run does nothing.
  const Result again =
      runSluice("run " + quote(kScene) + " -o " + quote(dir.string()) + " --resume", tmp.path());
  EXPECT_EQ(again.code, 0);
  EXPECT_NE(again.out.find("nothing to resume"), std::string::npos) << again.out;
}

TEST_F(Resume, SigintFinishesTheFrameWritesACheckpointAndExits130) {
  TempDir tmp("resume_sigint");
  const fs::path dir = tmp.path() / "run";
  const Child c = spawn({"run", "-q", kScene, "-o", dir.string()}, tmp.path());
  ASSERT_TRUE(waitForFile(c, dir / "cache" / app::checkpointName(1)));
  ::kill(c.pid, SIGINT);
  const int status = waitFor(c);
  ASSERT_TRUE(WIFEXITED(status)) << readFile(c.errFile);
  EXPECT_EQ(WEXITSTATUS(status), 130) << readFile(c.errFile);
  const std::string err = readFile(c.errFile);
  EXPECT_NE(err.find("interrupted by SIGINT"), std::string::npos) << err;
  EXPECT_NE(err.find("--resume"), std::string::npos) << err;

  const json j = json::parse(readFile(dir / "run.json"));
  EXPECT_EQ(j["status"], "interrupted");
  EXPECT_EQ(j["interrupted_by"], "SIGINT");
  const int written = j["frames_written"].get<int>();
  ASSERT_GE(written, 2);
  ASSERT_LT(written, kFrames) << "the signal came after the last frame";
  // The checkpoint is of the frame that was finished, and every frame up to it is whole.
  EXPECT_EQ(j["cache"]["last_checkpoint"], app::checkpointName(written - 1));
  EXPECT_TRUE(fs::exists(dir / "cache" / app::checkpointName(written - 1)));
  for (int i = 0; i < written; ++i) {
    EXPECT_NO_THROW(sluice::render::readPng(dir / "frames" / pngName(i))) << i;
    EXPECT_NO_THROW(app::readCacheFile(dir / "cache" / app::cacheFrameName(i))) << i;
  }
  EXPECT_FALSE(fs::exists(dir / "frames" / pngName(written)));

  const Result r = runSluice(args(dir, "--resume"), tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(readFile(dir / "run.json"))["resumed_from"]["frame"], written - 1);
  expectSameAsReference(dir);
}

TEST_F(Resume, SigtermExits143AndASecondSignalAbortsAtOnce) {
  TempDir tmp("resume_sigterm");
  {
    const fs::path dir = tmp.path() / "term";
    const Child c = spawn({"run", "-q", kScene, "-o", dir.string()}, tmp.path());
    ASSERT_TRUE(waitForFile(c, dir / "cache" / app::cacheFrameName(1)));
    ::kill(c.pid, SIGTERM);
    const int status = waitFor(c);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 143) << readFile(c.errFile);
    EXPECT_EQ(json::parse(readFile(dir / "run.json"))["interrupted_by"], "SIGTERM");
  }
  {
    const fs::path dir = tmp.path() / "twice";
    const Child c = spawn({"run", "-q", kScene, "-o", dir.string()}, tmp.path());
    ASSERT_TRUE(waitForFile(c, dir / "cache" / app::cacheFrameName(1)));
    ::kill(c.pid, SIGINT);
    // The second signal only once the first was handled (two pending SIGINTs merge into one).
    ASSERT_TRUE(waitForText(c, "signal again to abort now"));
    ::kill(c.pid, SIGINT);
    const int status = waitFor(c);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGINT)
        << "exit status " << status << ": " << readFile(c.errFile);
  }
}

TEST_F(Resume, RefusesWhenThereIsNothingToResumeOrTheSceneChanged) {
  TempDir tmp("resume_refuse");
  // No run at all.
  Result r = runSluice(args(tmp.path() / "none", "--resume"), tmp.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("holds no cache/ folder"), std::string::npos) << r.err;

  // An unfinished copy of the reference (run.json gone, as after a power cut).
  const fs::path dir = tmp.path() / "copy";
  fs::copy(reference(), dir, fs::copy_options::recursive);
  fs::remove(dir / "run.json");
  const std::string text = readFile(kScene);
  auto variant = [&](const std::string& from, const std::string& to, const char* name) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    const fs::path p = tmp.path() / name;
    std::ofstream(p) << t;
    return p;
  };
  const fs::path physics =
      variant("\"spacing\": 0.005", "\"spacing\": 0.005, \"cfl\": 0.1", "physics.json");
  r = runSluice("run " + quote(physics.string()) + " -o " + quote(dir.string()) + " --resume",
                tmp.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("physics changed since the run began (differs at /solver/cfl)"),
            std::string::npos)
      << r.err;
  const fs::path look = variant("\"width\": 96", "\"width\": 97", "look.json");
  r = runSluice("run " + quote(look.string()) + " -o " + quote(dir.string()) + " --resume",
                tmp.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the frames would not match"), std::string::npos) << r.err;

  // A damaged newest checkpoint is skipped (with a warning) for the one before it.
  const auto checkpoints = app::listCheckpoints(dir / "cache");
  ASSERT_EQ(checkpoints.size(), 2u);
  {
    std::fstream f(checkpoints[0].second, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x7f');
  }
  r = runSluice(args(dir, "--resume"), tmp.path());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("skipping checkpoint " + checkpoints[0].second.filename().string()),
            std::string::npos)
      << r.err;
  EXPECT_EQ(json::parse(readFile(dir / "run.json"))["resumed_from"]["frame"], checkpoints[1].first);
  expectSameAsReference(dir);

  // --resume with --frames or --overwrite is a usage error.
  EXPECT_EQ(runSluice(args(dir, "--resume --overwrite"), tmp.path()).code, 2);
  EXPECT_EQ(runSluice(args(dir, "--resume --frames 2:3"), tmp.path()).code, 2);
}

TEST_F(Resume, RenderRerendersANewLookAndRefusesANewPhysics) {
  TempDir tmp("render");
  const std::string text = readFile(kScene);
  auto variant = [&](const std::string& from, const std::string& to, const char* name) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    const fs::path p = tmp.path() / name;
    std::ofstream(p) << t;
    return p;
  };
  const std::string run = quote(reference().string());

  // The run's own scene: the same frames, from the cache, no step simulated.
  const fs::path same = tmp.path() / "same";
  Result r = runSluice("render -q " + run + " -o " + quote(same.string()), tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(runSluice("diff -q " + quote((reference() / "frames").string()) + " " +
                          quote((same / "frames").string()),
                      tmp.path())
                .code,
            0);
  const json j = json::parse(readFile(same / "run.json"));
  EXPECT_EQ(j["stages"], json::parse(R"(["render", "write"])"));
  EXPECT_EQ(j["source_run"], reference().string());
  EXPECT_FALSE(fs::exists(same / "cache"));
  // Again into the same folder: refused without --overwrite.
  r = runSluice("render -q " + run + " -o " + quote(same.string()), tmp.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--overwrite"), std::string::npos) << r.err;
  // Never into the run folder itself.
  r = runSluice("render -q " + run + " -o " + run + " --overwrite", tmp.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("must not be the run folder"), std::string::npos) << r.err;

  // A new water colour: other frames, same particles; default folder DIR/renders/<name>/.
  const fs::path look = variant("\"checkpoint_every\": 2 }",
                                "\"checkpoint_every\": 2 }, \"material\": { "
                                "\"water_color\": [0.9, 0.3, 0.1] }",
                                "look.json");
  r = runSluice("render -q " + run + " --scene " + quote(look.string()) + " --frames 3:5",
                tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path out = reference() / "renders" / "resume_2d" / "frames";
  EXPECT_TRUE(fs::exists(out / "frame_00003.png"));
  EXPECT_TRUE(fs::exists(out / "frame_00005.png"));
  EXPECT_FALSE(fs::exists(out / "frame_00006.png"));
  EXPECT_EQ(runSluice("diff -q " + quote((reference() / "frames" / "frame_00004.png").string()) +
                          " " + quote((out / "frame_00004.png").string()),
                      tmp.path())
                .code,
            1);
  fs::remove_all(reference() / "renders");

  // A new physics: refused, naming the key, nothing written.
  const fs::path physics =
      variant("\"spacing\": 0.005", "\"spacing\": 0.005, \"cfl\": 0.1", "physics.json");
  r = runSluice("render " + run + " --scene " + quote(physics.string()) + " -o " +
                    quote((tmp.path() / "physics").string()),
                tmp.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("physics differs from the cached run's (differs at /solver/cfl)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "physics"));
}

TEST_F(Resume, AFileSizeLimitMidRunExits2AndLeavesEveryFileWhole) {
  TempDir tmp("fsize");
  const fs::path dir = tmp.path() / "run";
  // 40 KiB: frames (a few KiB) and cached frames (19 KiB) fit, the first checkpoint (about
  // 50 KiB) does not; the kernel refuses the write with EFBIG, as a full disk with ENOSPC.
  const Child c = spawn({"run", "-q", kScene, "-o", dir.string()}, tmp.path(), 40 * 1024);
  const int status = waitFor(c);
  const std::string err = readFile(c.errFile);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status) << ": " << err;
  EXPECT_EQ(WEXITSTATUS(status), 2) << err;
  EXPECT_NE(err.find("cannot write '" + (dir / "cache" / app::checkpointName(1)).string() +
                     "': File too large"),
            std::string::npos)
      << err;
  int pngs = 0, caches = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    EXPECT_NE(name[0], '.') << "temporary file left behind: " << e.path();
    if (e.path().extension() == ".png") {
      EXPECT_NO_THROW(sluice::render::readPng(e.path())) << e.path();
      ++pngs;
    } else if (e.path().extension() == ".slc") {
      EXPECT_NO_THROW(app::readCacheFile(e.path())) << e.path();
      ++caches;
    }
  }
  EXPECT_EQ(pngs, 2);
  EXPECT_EQ(caches, 2);
  const json j = json::parse(readFile(dir / "run.json"));
  EXPECT_EQ(j["status"], "input_error");
  // Nothing to resume from: said so, exit 2.
  const Result r = runSluice(args(dir, "--resume"), tmp.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("no usable checkpoint"), std::string::npos) << r.err;
}

}  // namespace

namespace {

/// Probes sample between frames and exports index every frame: a resumed run must continue
/// both, so that its probe CSVs and ParaView index are byte for byte the uninterrupted run's.
TEST(ResumeWithProbes, ProbeSeriesAndExportsContinueWhereTheCheckpointLeftThem) {
  TempDir tmp("resume_probes");
  const std::string scene = quote(sourcePath("scenes/test/probes_2d.json"));
  const fs::path ref = tmp.path() / "ref";
  Result r = runSluice("run -q " + scene + " -o " + quote(ref.string()) + " --checkpoint-every 2",
                       tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(ref / "cache" / app::checkpointName(1)));

  // The run as it was right after frame 1's checkpoint: later frames' files and every probe
  // file gone (the checkpoint holds the samples taken so far).
  const fs::path dir = tmp.path() / "cut";
  fs::copy(ref, dir, fs::copy_options::recursive);
  fs::remove(dir / "run.json");
  fs::remove(dir / "cache" / app::checkpointName(3));
  fs::remove_all(dir / "probes");
  for (const char* f : {"particles.pvd", "particles_00002.vtu", "particles_00003.csv",
                        "particles_00004.vtu", "particles_00004.csv"})
    fs::remove(dir / "particles" / f);

  r = runSluice("run -q " + scene + " -o " + quote(dir.string()) + " --resume", tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(readFile(dir / "run.json"))["resumed_from"]["frame"], 1);
  int compared = 0;
  for (const char* folder : {"probes", "particles"}) {
    for (const auto& e : fs::directory_iterator(ref / folder)) {
      if (e.path().extension() == ".png") continue;  // plots: matplotlib's bytes, not ours
      const fs::path other = dir / folder / e.path().filename();
      ASSERT_TRUE(fs::exists(other)) << other;
      EXPECT_TRUE(readFile(e.path()) == readFile(other)) << e.path().filename() << " differs";
      ++compared;
    }
  }
  EXPECT_GE(compared, 6 + 11);  // six probe CSVs, five frames of vtu and csv and the pvd
}

/// The DFSPH solver checkpoints too: a 2D DFSPH run cut after a checkpoint and resumed on
/// another thread count caches the particles of the uninterrupted run, bit for bit.
TEST(ResumeWithDfsph, ACutRunResumesToTheCachedParticlesOfAnUninterruptedOne) {
  TempDir tmp("resume_dfsph");
  const fs::path scene = tmp.path() / "dfsph_2d.json";
  {
    std::ofstream out(scene);
    out << R"({
  "name": "resume_dfsph_2d",
  "dimension": 2,
  "container": { "min": [0.0, 0.0], "max": [0.4, 0.3] },
  "fluid": [ { "min": [0.0, 0.0], "max": [0.1, 0.2] } ],
  "solver": { "method": "dfsph", "spacing": 0.01, "smoothing_ratio": 1.3, "boundary_layers": 3,
              "viscosity": { "type": "laminar", "nu": 1e-5 } },
  "time": { "end": 0.25, "fps": 20 },
  "output": { "frames": false }
})";
  }
  const fs::path ref = tmp.path() / "ref";
  Result r = runSluice("run -q " + quote(scene.string()) + " -o " + quote(ref.string()) +
                           " --checkpoint-every 2 --threads 2",
                       tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(ref / "cache" / app::checkpointName(3)));

  // As after a kill right after frame 3's checkpoint: the later frames and run.json gone.
  const fs::path dir = tmp.path() / "cut";
  fs::copy(ref, dir, fs::copy_options::recursive);
  fs::remove(dir / "run.json");
  for (int i = 4; i <= 5; ++i)
    fs::remove(dir / "cache" / app::cacheFrameName(i));
  r = runSluice(
      "run -q " + quote(scene.string()) + " -o " + quote(dir.string()) + " --resume --threads 1",
      tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(readFile(dir / "run.json"));
  EXPECT_EQ(j["resumed_from"]["frame"], 3);
  const json ref_j = json::parse(readFile(ref / "run.json"));
  EXPECT_EQ(j["steps"], ref_j["steps"]);
  EXPECT_GT(j["steps"].get<int>(), 0);
  for (int i = 0; i <= 5; ++i) {
    const std::string name = app::cacheFrameName(i);
    ASSERT_TRUE(fs::exists(dir / "cache" / name)) << name;
    EXPECT_TRUE(readFile(ref / "cache" / name) == readFile(dir / "cache" / name))
        << name << " differs";
  }
}

}  // namespace
