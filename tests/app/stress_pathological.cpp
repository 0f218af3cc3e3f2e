// Pathological inputs through the real CLI (issue 6, stability stress tests): every scene at or
// just past a documented limit either runs (exit 0, run.json "ok") or is refused at load time
// with a message naming the JSON path (exit 2); a scene that is valid but physically impossible
// (a speed of sound far below the flow speed) stops at the first blown-up step with exit 3 and
// a message naming step, time, particle and quantity. None may hang (each run is under
// `timeout 60`, exit 124) or crash (a signal). Scenes are written to a temporary folder.
#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "cli_util.h"

namespace {

using cli_test::readFile;
using cli_test::TempDir;

struct Case {
  const char* name;
  std::string scene;     // JSON
  int expectedCode;      // 0, 2 or 3
  const char* expected;  // substring of stderr (exit 2, 3) or of run.json (exit 0)
};

// A 0.4 m x 0.3 m 2D tank with a 0.1 m x 0.2 m column at 1 cm (200 particles), 0.2 s, no frames;
// `solver`, `physics`, `fluid`, `container` and `gravity` replace the defaults when given.
std::string scene(const std::string& solver = R"("spacing": 0.01)",
                  const std::string& physics = "{}",
                  const std::string& fluid = R"([{"min": [0, 0], "max": [0.1, 0.2]}])",
                  const std::string& container = R"({"min": [0, 0], "max": [0.4, 0.3]})",
                  const std::string& gravity = "[0, -9.81]", int dimension = 2) {
  return R"({"dimension": )" + std::to_string(dimension) + R"(, "gravity": )" + gravity +
         R"(, "container": )" + container + R"(, "fluid": )" + fluid + R"(, "physics": )" +
         physics + R"(, "solver": {)" + solver +
         R"(}, "time": {"end": 0.2, "fps": 10}, "output": {"frames": false}})";
}

struct Outcome {
  int code = -1;
  bool signalled = false;
  std::string err, runJson;
  double seconds = 0;
};

Outcome run(const TempDir& dir, const std::string& name, const std::string& json) {
  const auto scenePath = dir.path() / (name + ".json");
  { std::ofstream(scenePath) << json; }
  const auto out = dir.path() / ("out_" + name);
  const auto errFile = dir.path() / (name + ".err");
  const std::string command = "timeout -k 5 60 " + cli_test::quote(SLUICE_EXE) + " run " +
                              cli_test::quote(scenePath.string()) + " -o " +
                              cli_test::quote(out.string()) + " --quiet --threads 1 2>" +
                              cli_test::quote(errFile.string()) + " </dev/null";
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(command.c_str());
  Outcome o;
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.signalled = WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) > 128);
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.err = readFile(errFile);
  o.runJson = readFile(out / "run.json");
  return o;
}

TEST(Pathological, EachScenesRunsOrIsRefusedNoneHangsOrCrashes) {
  const TempDir dir("pathological");
  const std::string sound = R"({"sound_speed": 10})";
  const Case cases[] = {
      // The smoothing length limits [1, 3] spacings: both ends run, just outside is refused.
      {"smoothing_min", scene(R"("spacing": 0.01, "smoothing_ratio": 1.0)"), 0,
       R"("status": "ok")"},
      {"smoothing_max", scene(R"("spacing": 0.01, "smoothing_ratio": 3.0)"), 0,
       R"("status": "ok")"},
      {"smoothing_below", scene(R"("spacing": 0.01, "smoothing_ratio": 0.99)"), 2,
       "/solver/smoothing_ratio"},
      {"smoothing_above", scene(R"("spacing": 0.01, "smoothing_ratio": 3.01)"), 2,
       "/solver/smoothing_ratio"},
      // A spacing as large as the block (one layer of 10 particles) runs; larger is refused.
      {"spacing_block", scene(R"("spacing": 0.1)", "{}", R"([{"min": [0, 0], "max": [0.1, 0.1]}])"),
       0, R"("status": "ok")"},
      {"spacing_too_big", scene(R"("spacing": 0.15)"), 2, "less than the particle spacing"},
      {"spacing_too_small", scene(R"("spacing": 1e-6)"), 2, "more than the limit"},
      // Far too low a speed of sound (Mach ~ 100): valid numbers, impossible physics.
      {"sound_speed_tiny", scene(R"("spacing": 0.01)", R"({"sound_speed": 0.01})"), 3, "blow-up"},
      // A low but sane one (Mach ~ 0.5) runs.
      {"sound_speed_low", scene(R"("spacing": 0.01)", R"({"sound_speed_factor": 2})"), 0,
       R"("status": "ok")"},
      // Zero gravity: the default speed of sound would be 0, so it must be given.
      {"gravity_zero",
       scene(R"("spacing": 0.01)", "{}", R"([{"min": [0, 0], "max": [0.1, 0.2]}])",
             R"({"min": [0, 0], "max": [0.4, 0.3]})", "[0, 0]"),
       2, "/physics/sound_speed"},
      {"gravity_zero_with_sound",
       scene(R"("spacing": 0.01)", sound, R"([{"min": [0, 0], "max": [0.1, 0.2]}])",
             R"({"min": [0, 0], "max": [0.4, 0.3]})", "[0, 0]"),
       0, R"("status": "ok")"},
      // A single particle, in 2D and 3D.
      {"single_2d", scene(R"("spacing": 0.01)", "{}", R"([{"min": [0, 0], "max": [0.01, 0.01]}])"),
       0, R"("fluid": 1)"},
      {"single_3d",
       scene(R"("spacing": 0.02)", "{}", R"([{"min": [0, 0, 0], "max": [0.02, 0.02, 0.02]}])",
             R"({"min": [0, 0, 0], "max": [0.2, 0.2, 0.2]})", "[0, -9.81, 0]", 3),
       0, R"("fluid": 1)"},
      // Fluid touching every wall (and the open top): a full tank.
      {"full_tank", scene(R"("spacing": 0.01)", "{}", R"([{"min": [0, 0], "max": [0.4, 0.3]}])"), 0,
       R"("status": "ok")"},
      {"full_tank_3d",
       scene(R"("spacing": 0.02)", "{}", R"([{"min": [0, 0, 0], "max": [0.2, 0.2, 0.1]}])",
             R"({"min": [0, 0, 0], "max": [0.2, 0.2, 0.1]})", "[0, -9.81, 0]", 3),
       0, R"("status": "ok")"},
  };
  for (const Case& c : cases) {
    const Outcome o = run(dir, c.name, c.scene);
    EXPECT_FALSE(o.signalled) << c.name << ": crashed or timed out (exit " << o.code << ")\n"
                              << o.err;
    EXPECT_NE(o.code, 124) << c.name << ": hung (timeout)";
    EXPECT_EQ(o.code, c.expectedCode) << c.name << "\n" << o.err;
    if (c.expectedCode == 0) {
      EXPECT_NE(o.runJson.find(c.expected), std::string::npos) << c.name << "\n" << o.runJson;
    } else {
      EXPECT_NE(o.err.find("sluice: error: "), std::string::npos) << c.name << "\n" << o.err;
      EXPECT_NE(o.err.find(c.expected), std::string::npos) << c.name << "\n" << o.err;
    }
    std::printf("%-24s exit %d in %.2f s\n", c.name, o.code, o.seconds);
  }
}

}  // namespace
