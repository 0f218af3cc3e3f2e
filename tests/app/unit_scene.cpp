// Scene loading: example scenes load, docs/scene-format.md and the loader agree key for key, and
// every kind of bad input gives its message (the corpus in tests/app/bad_scenes/).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "app/scene.h"
#include "app/sha256.h"
#include "common/errors.h"

namespace fs = std::filesystem;
using nlohmann::json;
using sluice::InputError;
using sluice::app::loadScene;
using sluice::app::parseScene;
using sluice::app::Scene;

namespace {

const fs::path kSource = SLUICE_SOURCE_DIR;

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<fs::path> exampleScenes() {
  std::vector<fs::path> out;
  for (const fs::path& dir : {kSource / "scenes", kSource / "scenes" / "test"}) {
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_regular_file() && entry.path().extension() == ".json")
        out.push_back(entry.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// Messages of the InputError that parsing `text` throws (empty if it does not throw).
std::vector<std::string> errorsOf(const std::string& text, const std::string& name = "dam.json") {
  try {
    parseScene(text, name, name);
  } catch (const InputError& e) {
    return e.messages();
  }
  return {};
}

bool contains(const std::vector<std::string>& messages, const std::string& needle) {
  return std::any_of(messages.begin(), messages.end(),
                     [&](const std::string& m) { return m.find(needle) != std::string::npos; });
}

std::string joined(const std::vector<std::string>& messages) {
  std::string out;
  for (const auto& m : messages)
    out += "  " + m + "\n";
  return out;
}

/// One row of the key table in docs/scene-format.md.
struct DocKey {
  std::string pointer;  ///< e.g. /fluid/*/max
  std::string type;
  std::string defaultValue;
  json example;
};

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t");
  const auto e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::string stripBackticks(std::string s) {
  s = trim(s);
  if (s.size() >= 2 && s.front() == '`' && s.back() == '`') s = s.substr(1, s.size() - 2);
  return s;
}

std::vector<DocKey> documentedKeys() {
  std::ifstream in(kSource / "docs" / "scene-format.md");
  std::vector<DocKey> keys;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("| `/", 0) != 0) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    std::string cell;
    while (std::getline(ss, cell, '|'))
      cells.push_back(trim(cell));
    // Key | Type | Unit | Default | Allowed | Example | Meaning
    if (cells.size() < 7) {
      ADD_FAILURE() << "malformed key row: " << line;
      continue;
    }
    DocKey key;
    key.pointer = stripBackticks(cells[0]);
    key.type = cells[1];
    key.defaultValue = cells[3];
    try {
      key.example = json::parse(stripBackticks(cells[5]));
    } catch (const json::exception& e) {
      ADD_FAILURE() << key.pointer << ": Example column is not JSON: " << cells[5];
      continue;
    }
    keys.push_back(key);
  }
  return keys;
}

/// Every key path used in a scene, with list indices written as '*'.
void collectKeys(const json& v, const std::string& ptr, std::set<std::string>& out) {
  if (v.is_object()) {
    for (const auto& item : v.items()) {
      const std::string p = ptr + "/" + item.key();
      out.insert(p);
      collectKeys(item.value(), p, out);
    }
  } else if (v.is_array()) {
    for (const auto& element : v) {
      if (element.is_object()) collectKeys(element, ptr + "/*", out);
    }
  }
}

/// The smallest valid 3D scene: only the required keys.
json minimalScene() {
  return json::parse(R"({
    "dimension": 3,
    "container": { "min": [0, 0, 0], "max": [1, 1, 1] },
    "fluid": [ { "min": [0, 0, 0], "max": [0.5, 0.5, 0.5] } ],
    "solver": { "spacing": 0.05 }
  })");
}

/// Keys inside /obstacles/*: a list the minimal scene does not have, whose keys depend on the
/// shape and motion. The element each documented key is tried in (its own value replaces the
/// base's).
json obstacleBaseFor(const std::string& pointer) {
  const auto has = [&](const char* key) { return pointer.find(key) != std::string::npos; };
  json box = {{"shape", "box"}, {"min", {0.6, 0, 0.6}}, {"max", {0.65, 0.4, 0.9}}};
  if (has("/motion/hinge")) {
    box["motion"] = {{"type", "flap"},
                     {"hinge", {0.625, 0, 0.75}},
                     {"axis", {0, 0, 1}},
                     {"amplitude", 10},
                     {"period", 2}};
  } else if (has("/motion/times") || has("/motion/displacements")) {
    box["motion"] = {{"type", "piston"}, {"times", {0, 1}}, {"displacements", {0, 0.1}}};
  } else if (has("/motion")) {
    box["motion"] = {{"type", "piston"}, {"amplitude", 0.1}, {"period", 1}};
  } else if (has("/length") || has("/axis")) {
    return {{"shape", "cylinder"},
            {"center", {0.75, 0.25, 0.75}},
            {"radius", 0.1},
            {"length", 0.3},
            {"axis", "z"}};
  } else if (has("/center") || has("/radius")) {
    return {{"shape", "sphere"}, {"center", {0.75, 0.25, 0.75}}, {"radius", 0.1}};
  }
  return box;
}

std::string replaceStars(const std::string& ptr) {
  std::string out;
  for (char c : ptr)
    out.push_back(c == '*' ? '0' : c);
  return out;
}

}  // namespace

TEST(SceneExamples, EveryExampleSceneLoads) {
  const auto scenes = exampleScenes();
  ASSERT_GE(scenes.size(), 4u) << "expected scenes/*.json and scenes/test/*.json";
  for (const auto& path : scenes) {
    SCOPED_TRACE(path.string());
    try {
      Scene s = loadScene(path);
      EXPECT_FALSE(s.sim.fluid.empty());
      EXPECT_GE(s.frameCount(), 2);
      EXPECT_EQ(s.sha256, sluice::app::sha256Hex(readText(path)));
    } catch (const InputError& e) {
      ADD_FAILURE() << "does not load:\n" << joined(e.messages());
    }
  }
}

TEST(SceneExamples, ValuesLandInTheStructs) {
  const Scene s = loadScene(kSource / "scenes" / "dam_break_3d.json");
  EXPECT_EQ(s.name, "dam_break_3d");
  EXPECT_EQ(s.sim.dimension, 3);
  EXPECT_DOUBLE_EQ(s.sim.spacing, 0.01);
  EXPECT_DOUBLE_EQ(s.sim.smoothingRatio, 1.3);
  EXPECT_DOUBLE_EQ(s.sim.gravity.y(), -9.81);
  ASSERT_EQ(s.sim.fluid.size(), 1u);
  EXPECT_DOUBLE_EQ(s.sim.fluid[0].box.max.x(), 0.2);
  EXPECT_DOUBLE_EQ(s.sim.fluid[0].box.max.y(), 0.4);
  EXPECT_DOUBLE_EQ(s.sim.container.max.x(), 0.8);
  EXPECT_DOUBLE_EQ(s.sim.soundSpeed, 0.0);  // 0: the factor decides
  EXPECT_DOUBLE_EQ(s.sim.soundSpeedFactor, 10.0);
  EXPECT_EQ(s.sim.kernel, sluice::sim::KernelType::CubicSpline);
  EXPECT_EQ(s.sim.viscosity, sluice::sim::ViscosityType::Artificial);
  EXPECT_DOUBLE_EQ(s.sim.alpha, 0.01);
  EXPECT_DOUBLE_EQ(s.sim.endTime, 1.5);
  EXPECT_DOUBLE_EQ(s.fps, 30.0);
  EXPECT_EQ(s.frameCount(), 46);  // t = 0, 1/30, ..., 1.5
  EXPECT_NEAR(s.frameTime(45), 1.5, 1e-12);
  EXPECT_EQ(s.view.width, 960);
  EXPECT_EQ(s.view.height, 540);
  EXPECT_FALSE(s.cameraAuto);
  EXPECT_FLOAT_EQ(s.view.camera.position.x(), 1.3f);
  EXPECT_FLOAT_EQ(s.view.camera.fovYDegrees, 40.0f);
  EXPECT_NEAR(s.view.light.direction.norm(), 1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(s.view.waterColor.z(), 0.72f);
  EXPECT_FLOAT_EQ(s.view.containerMax.x(), 0.8f);
  EXPECT_DOUBLE_EQ(s.surface.voxelRatio, 0.5);
  EXPECT_EQ(s.surface.smoothIterations, 2);
  EXPECT_TRUE(s.output.frames);

  const Scene s2 = loadScene(kSource / "scenes" / "dam_break_2d.json");
  EXPECT_EQ(s2.sim.dimension, 2);
  EXPECT_DOUBLE_EQ(s2.sim.gravity.z(), 0.0);
  EXPECT_DOUBLE_EQ(s2.sim.container.max.z(), 0.0);
  EXPECT_EQ(s2.frameCount(), 31);
}

TEST(SceneExamples, DefaultsOfAMinimalScene) {
  const Scene s = parseScene(minimalScene().dump(), "min.json", "some/dir/min.json");
  EXPECT_EQ(s.name, "min");  // the file stem
  EXPECT_DOUBLE_EQ(s.sim.gravity.y(), -9.81);
  EXPECT_DOUBLE_EQ(s.sim.restDensity, 1000.0);
  EXPECT_DOUBLE_EQ(s.sim.cfl, 0.4);
  EXPECT_EQ(s.sim.integrator, sluice::sim::Integrator::Beeman);
  EXPECT_DOUBLE_EQ(s.sim.endTime, 1.0);
  EXPECT_DOUBLE_EQ(s.fps, 30.0);
  EXPECT_EQ(s.view.width, 640);
  EXPECT_EQ(s.view.height, 360);
  EXPECT_TRUE(s.cameraAuto);
  EXPECT_TRUE(s.output.frames);
}

TEST(SceneExamples, ViscosityNoneAndSoundSpeed) {
  json j = minimalScene();
  j["solver"]["viscosity"] = {{"type", "none"}};
  j["solver"]["kernel"] = "wendland";
  j["physics"] = {{"sound_speed", 25.0}};
  const Scene s = parseScene(j.dump(), "v.json", "v.json");
  EXPECT_EQ(s.sim.viscosity, sluice::sim::ViscosityType::None);
  EXPECT_EQ(s.sim.kernel, sluice::sim::KernelType::Wendland);
  EXPECT_DOUBLE_EQ(s.sim.soundSpeed, 25.0);
}

TEST(SceneExamples, SolverOptionsLandInSimParams) {
  json j = minimalScene();
  j["solver"]["kernel"] = "gaussian";
  j["solver"]["eos"] = "linear";
  j["solver"]["integrator"] = "verlet";
  j["solver"]["verlet_euler_every"] = 25;
  j["solver"]["viscosity"] = {{"type", "laminar"}, {"nu", 2e-6}};
  j["solver"]["density_diffusion"] = {{"delta", 0.1}};
  const Scene s = parseScene(j.dump(), "o.json", "o.json");
  EXPECT_EQ(s.sim.kernel, sluice::sim::KernelType::Gaussian);
  EXPECT_EQ(s.sim.eos, sluice::sim::EquationOfState::Linear);
  EXPECT_EQ(s.sim.integrator, sluice::sim::Integrator::Verlet);
  EXPECT_EQ(s.sim.verletEulerEvery, 25);
  EXPECT_EQ(s.sim.viscosity, sluice::sim::ViscosityType::Laminar);
  EXPECT_DOUBLE_EQ(s.sim.laminarViscosity, 2e-6);
  EXPECT_DOUBLE_EQ(s.sim.densityDiffusion, 0.1);
  for (const char* k : {"quadratic", "cubic_spline", "wendland"}) {
    j["solver"]["kernel"] = k;
    EXPECT_NO_THROW(parseScene(j.dump(), "o.json", "o.json")) << k;
  }
  for (const char* i : {"symplectic", "predictor_corrector", "beeman"}) {
    json k = minimalScene();
    k["solver"]["integrator"] = i;
    EXPECT_EQ(errorsOf(k.dump(), "o.json").size(), 0u) << i;
    // The Euler period only makes sense for Verlet.
    k["solver"]["verlet_euler_every"] = 40;
    EXPECT_EQ(errorsOf(k.dump(), "o.json").size(), 1u) << i;
  }
  json n = minimalScene();
  n["solver"]["viscosity"] = {
      {"type", "laminar_sps"}, {"nu", 1e-6}, {"smagorinsky", 0.1}, {"blin", 0.005}};
  n["solver"]["density_diffusion"] = {{"delta", 0.1}, {"form", "fourtakas"}};
  n["solver"]["density_filter"] = {{"type", "mls"}, {"every", 20}};
  n["solver"]["kernel_correction"] = true;
  const Scene t = parseScene(n.dump(), "n.json", "n.json");
  EXPECT_EQ(t.sim.viscosity, sluice::sim::ViscosityType::LaminarSps);
  EXPECT_DOUBLE_EQ(t.sim.spsSmagorinsky, 0.1);
  EXPECT_DOUBLE_EQ(t.sim.spsBlin, 0.005);
  EXPECT_EQ(t.sim.densityDiffusionForm, sluice::sim::DensityDiffusion::Fourtakas);
  EXPECT_EQ(t.sim.densityFilter, sluice::sim::DensityFilter::Mls);
  EXPECT_EQ(t.sim.densityFilterEvery, 20);
  EXPECT_TRUE(t.sim.kernelCorrection);
  // Options of another model are errors, not silently ignored.
  n["solver"]["viscosity"] = {{"type", "laminar"}, {"smagorinsky", 0.1}};
  EXPECT_EQ(errorsOf(n.dump(), "n.json").size(), 1u);
  n["solver"]["viscosity"] = {{"type", "laminar_sps"}, {"alpha", 0.1}};
  EXPECT_EQ(errorsOf(n.dump(), "n.json").size(), 1u);
  n["solver"]["viscosity"] = json::object();
  n["solver"]["density_filter"] = {{"type", "none"}, {"every", 20}};
  EXPECT_EQ(errorsOf(n.dump(), "n.json").size(), 1u);
  n["solver"]["density_filter"] = {{"type", "shepherd"}};
  EXPECT_EQ(errorsOf(n.dump(), "n.json").size(), 1u);
  json a = minimalScene();
  a["solver"]["viscosity"] = {{"type", "laminar"}, {"alpha", 0.1}};
  EXPECT_EQ(errorsOf(a.dump(), "a.json").size(), 1u);
  a["solver"]["viscosity"] = {{"type", "artificial"}, {"nu", 1e-6}};
  EXPECT_EQ(errorsOf(a.dump(), "a.json").size(), 1u);
}

TEST(SceneLoad, DfsphMethodAndItsOptions) {
  json j = minimalScene();
  j["solver"]["method"] = "dfsph";
  Scene s = parseScene(j.dump(), "d.json", "d.json");
  EXPECT_EQ(s.sim.method, sluice::sim::SolverMethod::Dfsph);
  // The incompressible defaults: CFL 0.8 on dp / v_max and XSPH.
  EXPECT_DOUBLE_EQ(s.sim.cfl, 0.8);
  EXPECT_EQ(s.sim.viscosity, sluice::sim::ViscosityType::Xsph);
  j["solver"]["cfl"] = 0.3;
  j["solver"]["viscosity"] = {{"type", "laminar"}, {"nu", 1e-5}};
  j["solver"]["dfsph"] = {
      {"max_density_error", 1e-4}, {"max_divergence_error", 2e-3},    {"min_iterations", 1},
      {"max_iterations", 50},      {"max_divergence_iterations", 20}, {"divergence_solve", false},
      {"warm_start", false},       {"max_time_step", 0.002}};
  s = parseScene(j.dump(), "d.json", "d.json");
  EXPECT_DOUBLE_EQ(s.sim.cfl, 0.3);
  EXPECT_EQ(s.sim.viscosity, sluice::sim::ViscosityType::Laminar);
  EXPECT_DOUBLE_EQ(s.sim.laminarViscosity, 1e-5);
  EXPECT_DOUBLE_EQ(s.sim.dfsph.maxDensityError, 1e-4);
  EXPECT_DOUBLE_EQ(s.sim.dfsph.maxDivergenceError, 2e-3);
  EXPECT_EQ(s.sim.dfsph.minIterations, 1);
  EXPECT_EQ(s.sim.dfsph.maxIterations, 50);
  EXPECT_EQ(s.sim.dfsph.maxDivergenceIterations, 20);
  EXPECT_FALSE(s.sim.dfsph.divergenceSolve);
  EXPECT_FALSE(s.sim.dfsph.warmStart);
  EXPECT_DOUBLE_EQ(s.sim.dfsph.maxTimeStep, 0.002);
  // The weakly compressible solver stays the default.
  EXPECT_EQ(parseScene(minimalScene().dump(), "w.json", "w.json").sim.method,
            sluice::sim::SolverMethod::Wcsph);
  json bad = minimalScene();
  bad["solver"]["method"] = "dfsph";
  bad["solver"]["dfsph"] = {{"min_iterations", 10}, {"max_iterations", 5}};
  EXPECT_TRUE(contains(errorsOf(bad.dump(), "b.json"),
                       "b.json: /solver/dfsph/max_iterations: must be at least min_iterations"));
}

TEST(SceneDoc, EveryKeyOfTheExampleScenesIsDocumented) {
  std::set<std::string> documented;
  for (const auto& k : documentedKeys())
    documented.insert(k.pointer);
  ASSERT_GE(documented.size(), 40u);
  for (const auto& path : exampleScenes()) {
    std::set<std::string> used;
    collectKeys(json::parse(readText(path), nullptr, true, true), "", used);
    for (const auto& key : used)
      EXPECT_TRUE(documented.count(key))
          << key << " (used in " << path.filename().string() << ") is not in docs/scene-format.md";
  }
}

/// Keys that only apply with another option get that option first (the scene-format table
/// says so in their Allowed column): /solver/dfsph/* with method 'dfsph', the XSPH coefficient
/// with viscosity type 'xsph', the laminar form with type 'laminar', the shifting coefficients
/// with a shifting type.
void addPrerequisites(json& j, const std::string& pointer) {
  if (pointer.rfind("/solver/dfsph", 0) == 0 || pointer == "/solver/viscosity/epsilon")
    j["solver"]["method"] = "dfsph";
  if (pointer == "/solver/viscosity/epsilon") j["solver"]["viscosity"]["type"] = "xsph";
  if (pointer == "/solver/viscosity/form") j["solver"]["viscosity"]["type"] = "laminar";
  if (pointer == "/solver/particle_shifting/coefficient" ||
      pointer == "/solver/particle_shifting/free_surface")
    j["solver"]["particle_shifting"]["type"] = "sun";
}

TEST(SceneDoc, EveryDocumentedKeyIsAcceptedWithItsExampleValue) {
  const auto keys = documentedKeys();
  auto parentOf = [](const std::string& ptr) { return ptr.substr(0, ptr.rfind('/')); };
  for (const auto& key : keys) {
    SCOPED_TRACE(key.pointer);
    json j = minimalScene();
    addPrerequisites(j, key.pointer);
    if (key.pointer.rfind("/obstacles/*/", 0) == 0)
      j["obstacles"] = json::array({obstacleBaseFor(key.pointer)});
    // Only meaningful (and only accepted) with the boundary type it belongs to.
    if (key.pointer == "/solver/repulsive_strength") j["solver"]["boundary_type"] = "repulsive";
    j[json::json_pointer(replaceStars(key.pointer))] = key.example;
    // Keys the documentation marks "required" in the objects around this one come with their
    // own examples (a probe needs its position whatever other key of it is tried).
    const std::string parent = parentOf(key.pointer);
    for (const auto& sibling : keys) {
      const std::string around = parentOf(sibling.pointer);
      if (sibling.pointer == key.pointer || sibling.defaultValue != "required" ||
          !(parent == around || parent.rfind(around + "/", 0) == 0))
        continue;
      const json::json_pointer sp(replaceStars(sibling.pointer));
      if (!j.contains(sp)) j[sp] = sibling.example;
    }
    const auto errors = errorsOf(j.dump(), "doc.json");
    EXPECT_TRUE(errors.empty()) << "example value " << key.example.dump() << " rejected:\n"
                                << joined(errors);
  }
}

TEST(SceneDoc, EveryDocumentedObjectRejectsUnknownKeys) {
  // Shows the loader really reads each documented section (strictly) rather than skipping it.
  int objects = 0;
  for (const auto& key : documentedKeys()) {
    if (key.type != "object" && key.type != "list of objects") continue;
    ++objects;
    SCOPED_TRACE(key.pointer);
    json j = minimalScene();
    addPrerequisites(j, key.pointer);
    const std::string ptr = replaceStars(key.pointer) + (key.type == "object" ? "" : "/0");
    json::json_pointer p(ptr);
    if (!j.contains(p)) j[p] = json::object();
    j[p]["bogus_key"] = 1;
    const auto errors = errorsOf(j.dump(), "doc.json");
    EXPECT_TRUE(contains(errors, "doc.json: " + ptr + "/bogus_key: unknown key")) << joined(errors);
  }
  EXPECT_GE(objects, 10);
}

TEST(SceneErrors, WrongVectorLengthHasTheExactMessage) {
  json j = minimalScene();
  j["fluid"][0]["max"] = {0.5, 0.5};
  const auto errors = errorsOf(j.dump(), "X.json");
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_EQ(errors[0], "X.json: /fluid/0/max: expected 3 numbers, got 2");
}

TEST(SceneErrors, UnknownKeyGetsAHint) {
  json j = minimalScene();
  j["solver"]["smothing_ratio"] = 1.3;
  j["camra"] = json::object();
  const auto errors = errorsOf(j.dump());
  EXPECT_TRUE(contains(errors,
                       "dam.json: /solver/smothing_ratio: unknown key (did you mean "
                       "'smoothing_ratio'?)"))
      << joined(errors);
  EXPECT_TRUE(contains(errors, "dam.json: /camra: unknown key (did you mean 'camera'?)"))
      << joined(errors);
}

TEST(SceneLoad, MesherChoiceAndItsError) {
  json j = minimalScene();
  EXPECT_EQ(parseScene(j.dump(), "min.json", "min.json").surface.mesher,
            sluice::surface::Mesher::Sluice);
  j["surface"]["mesher"] = "openvdb";
  EXPECT_EQ(parseScene(j.dump(), "min.json", "min.json").surface.mesher,
            sluice::surface::Mesher::OpenVdb);
  j["surface"]["mesher"] = "opnvdb";
  const auto errors = errorsOf(j.dump(), "X.json");
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_EQ(errors[0],
            "X.json: /surface/mesher: expected one of 'sluice', 'openvdb', got 'opnvdb' (did you "
            "mean 'openvdb'?)");
}

TEST(SceneErrors, SyntaxErrorNamesLineAndColumn) {
  const std::string text = "{\n  \"dimension\": 3,\n  \"container\": { \"min\": [0, 0, 0] ]\n}\n";
  const auto errors = errorsOf(text);
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_EQ(errors[0].rfind("dam.json: line 3, column ", 0), 0u) << errors[0];
  EXPECT_NE(errors[0].find("syntax error"), std::string::npos) << errors[0];
}

TEST(SceneErrors, EmptyInputIsASyntaxError) {
  const auto errors = errorsOf("");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("dam.json: line 1, column 1: syntax error"), std::string::npos)
      << errors[0];
}

TEST(SceneErrors, CommentsAreAllowed) {
  const std::string text = "// a comment\n/* block */" + minimalScene().dump();
  EXPECT_TRUE(errorsOf(text).empty());
}

TEST(SceneErrors, AllErrorsOfAFileAreReportedTogether) {
  json j = minimalScene();
  j["solver"]["cfl"] = -1;
  j["gravity"] = {0, -9.81};
  j["time"] = {{"fps", "thirty"}};
  j["light"] = {{"intensity", -2}};
  const auto errors = errorsOf(j.dump());
  EXPECT_EQ(errors.size(), 4u) << joined(errors);
  EXPECT_TRUE(contains(errors, "dam.json: /solver/cfl: must be in (0, 1], got -1"));
  EXPECT_TRUE(contains(errors, "dam.json: /gravity: expected 3 numbers, got 2"));
  EXPECT_TRUE(contains(errors, "dam.json: /time/fps: expected a number, got a string"));
  EXPECT_TRUE(contains(errors, "dam.json: /light/intensity: must be in [0, 100], got -2"));
}

TEST(SceneErrors, MissingFileNamesThePath) {
  const fs::path missing = kSource / "scenes" / "no_such_scene.json";
  try {
    loadScene(missing);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadScene(kSource / "scenes"), InputError);  // a directory
}

// Each file in tests/app/bad_scenes/ states its expected messages in "// expect: ..." lines and
// the exact number of messages in "// expect-count: N". A file marked "// expect-cli-only" is
// refused by the CLI for what the scene's text alone cannot show (a referenced file that is not
// there, the machine's memory): the loader must accept it (cli_bad_scenes checks the refusal).
TEST(SceneErrors, BadSceneCorpus) {
  int files = 0;
  for (const auto& entry : fs::directory_iterator(kSource / "tests" / "app" / "bad_scenes")) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    SCOPED_TRACE(entry.path().filename().string());
    const std::string text = readText(entry.path());
    std::vector<std::string> expected;
    int expectedCount = -1;
    std::stringstream lines(text);
    std::string line;
    while (std::getline(lines, line)) {
      if (line.rfind("// expect: ", 0) == 0) expected.push_back(line.substr(11));
      if (line.rfind("// expect-count: ", 0) == 0) expectedCount = std::stoi(line.substr(17));
    }
    ASSERT_FALSE(expected.empty()) << "corpus file without an expect line";
    if (text.find("\n// expect-cli-only") != std::string::npos) {
      EXPECT_NO_THROW(loadScene(entry.path()));
      continue;
    }
    std::vector<std::string> errors;
    try {
      loadScene(entry.path());
      ADD_FAILURE() << "loaded without error";
      continue;
    } catch (const InputError& e) {
      errors = e.messages();
    }
    for (const auto& needle : expected) {
      EXPECT_TRUE(contains(errors, needle)) << "missing: " << needle << "\ngot:\n"
                                            << joined(errors);
    }
    if (expectedCount >= 0) {
      EXPECT_EQ(static_cast<int>(errors.size()), expectedCount) << joined(errors);
    }
  }
  EXPECT_GE(files, 20);
}

namespace {
/// Projects p with a look-at camera and returns normalised device coordinates (x, y in [-1, 1]
/// when visible).
Eigen::Vector2d project(const sluice::render::Camera& c, double aspect, const Eigen::Vector3d& p) {
  const Eigen::Vector3d eye = c.position.cast<double>();
  const Eigen::Vector3d f = (c.target.cast<double>() - eye).normalized();
  const Eigen::Vector3d s = f.cross(c.up.cast<double>()).normalized();
  const Eigen::Vector3d u = s.cross(f);
  const Eigen::Vector3d d = p - eye;
  const double depth = d.dot(f);
  EXPECT_GT(depth, 0.0) << "point behind the camera";
  const double t = std::tan(0.5 * c.fovYDegrees * 3.14159265358979323846 / 180.0);
  return {d.dot(s) / (depth * t * aspect), d.dot(u) / (depth * t)};
}
}  // namespace

TEST(SceneCamera, AutomaticFramingShowsTheWholeContainer) {
  for (int dim : {2, 3}) {
    for (double aspect : {16.0 / 9.0, 1.0, 0.5}) {
      SCOPED_TRACE("dimension " + std::to_string(dim) + ", aspect " + std::to_string(aspect));
      sluice::sim::Box box;
      box.min = Eigen::Vector3d(-0.2, 0.0, dim == 3 ? 0.1 : 0.0);
      box.max = Eigen::Vector3d(1.4, 0.5, dim == 3 ? 0.4 : 0.0);
      const auto camera = sluice::app::autoCamera(box, dim, 40.0f, aspect);
      double largest = 0.0;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d p((corner & 1) ? box.max.x() : box.min.x(),
                                (corner & 2) ? box.max.y() : box.min.y(),
                                (corner & 4) ? box.max.z() : box.min.z());
        const Eigen::Vector2d ndc = project(camera, aspect, p);
        EXPECT_LE(std::abs(ndc.x()), 1.0) << "corner " << corner;
        EXPECT_LE(std::abs(ndc.y()), 1.0) << "corner " << corner;
        largest = std::max({largest, std::abs(ndc.x()), std::abs(ndc.y())});
      }
      // Framed, not lost in the distance: the container fills a good part of the image.
      EXPECT_GT(largest, dim == 2 ? 0.85 : 0.5);
    }
  }
}

TEST(SceneCamera, GivenTargetKeepsTheAutomaticDirection) {
  json j = minimalScene();
  j["camera"] = {{"target", {0.2, 0.1, 0.3}}};
  const Scene s = parseScene(j.dump(), "c.json", "c.json");
  EXPECT_TRUE(s.cameraAuto);
  EXPECT_FLOAT_EQ(s.view.camera.target.x(), 0.2f);
  EXPECT_GT((s.view.camera.position - s.view.camera.target).norm(), 0.5f);
}

TEST(SceneMisc, FrameCountIncludesBothEnds) {
  json j = minimalScene();
  j["time"] = {{"end", 0.1}, {"fps", 30}};
  EXPECT_EQ(parseScene(j.dump(), "t.json", "t.json").frameCount(), 4);  // 0, 1/30, 2/30, 3/30
  j["time"] = {{"end", 1.0}, {"fps", 24}};
  EXPECT_EQ(parseScene(j.dump(), "t.json", "t.json").frameCount(), 25);
  j["time"] = {{"end", 0.05}, {"fps", 30}};
  EXPECT_EQ(parseScene(j.dump(), "t.json", "t.json").frameCount(), 2);  // 0 and 1/30
}

TEST(SceneMisc, EditDistance) {
  using sluice::app::editDistance;
  EXPECT_EQ(editDistance("", ""), 0u);
  EXPECT_EQ(editDistance("spacing", "spacing"), 0u);
  EXPECT_EQ(editDistance("spaceing", "spacing"), 1u);
  EXPECT_EQ(editDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(editDistance("", "abc"), 3u);
}

TEST(SceneObstacles, ShapesMotionAndColoursLandInTheStructs) {
  json j = minimalScene();
  j["obstacles"] = json::parse(R"([
    {"shape": "box", "min": [0.6, 0, 0.6], "max": [0.8, 0.2, 0.8], "color": [0.1, 0.2, 0.3]},
    {"shape": "sphere", "center": [0.75, 0.6, 0.25], "radius": 0.1},
    {"shape": "cylinder", "center": [0.75, 0.25, 0.25], "radius": 0.05, "length": 0.3,
     "axis": "x"},
    {"min": [0.9, 0, 0.1], "max": [0.95, 0.4, 0.9],
     "motion": {"type": "flap", "hinge": [0.925, 0, 0.5], "amplitude": 5, "period": 2,
                "phase": 90, "ramp": 0.5}},
    {"min": [0.55, 0, 0.1], "max": [0.6, 0.3, 0.3],
     "motion": {"type": "piston", "times": [0, 1, 2], "displacements": [0, 0.1, 0]}}
  ])");
  j["solver"]["boundary_type"] = "repulsive";
  j["solver"]["repulsive_strength"] = 12.5;
  const Scene s = parseScene(j.dump(), "o.json", "o.json");
  using sluice::sim::MotionType;
  using sluice::sim::ObstacleShape;
  ASSERT_EQ(s.sim.obstacles.size(), 5u);
  EXPECT_EQ(s.sim.boundaryType, sluice::sim::BoundaryType::Repulsive);
  EXPECT_DOUBLE_EQ(s.sim.repulsiveStrength, 12.5);
  EXPECT_EQ(s.sim.obstacles[0].shape, ObstacleShape::Box);
  EXPECT_DOUBLE_EQ(s.sim.obstacles[0].box.max.x(), 0.8);
  EXPECT_FLOAT_EQ(s.obstacleColors[0].z(), 0.3f);
  EXPECT_EQ(s.sim.obstacles[1].shape, ObstacleShape::Sphere);
  EXPECT_DOUBLE_EQ(s.sim.obstacles[1].radius, 0.1);
  EXPECT_EQ(s.sim.obstacles[2].shape, ObstacleShape::Cylinder);
  EXPECT_EQ(s.sim.obstacles[2].axis, 0);
  EXPECT_DOUBLE_EQ(s.sim.obstacles[2].length, 0.3);
  const auto& flap = s.sim.obstacles[3].motion;
  EXPECT_EQ(flap.type, MotionType::Flap);
  EXPECT_NEAR(flap.amplitude, 5 * M_PI / 180, 1e-15);
  EXPECT_NEAR(flap.phase, M_PI / 2, 1e-15);
  EXPECT_DOUBLE_EQ(flap.ramp, 0.5);
  EXPECT_DOUBLE_EQ(flap.axis.z(), 1.0);  // the default flap axis
  const auto& piston = s.sim.obstacles[4].motion;
  EXPECT_EQ(piston.type, MotionType::Piston);
  EXPECT_EQ(piston.times.size(), 3u);
  EXPECT_DOUBLE_EQ(piston.axis.x(), 1.0);  // the default piston axis
  // The view holds every obstacle at t = 0, with its kind and colour.
  ASSERT_EQ(s.view.shapes.size(), 5u);
  EXPECT_EQ(s.view.shapes[1].kind, sluice::render::SolidShape::Kind::Sphere);
  EXPECT_FLOAT_EQ(s.view.shapes[0].color.x(), 0.1f);
  EXPECT_FLOAT_EQ(s.view.shapes[2].halfExtents.z(), 0.15f);
  // The cylinder's body z axis is world x.
  EXPECT_NEAR((s.view.shapes[2].rotation.col(2) - Eigen::Vector3f::UnitX()).norm(), 0.0f, 1e-6f);
}

TEST(SceneObstacles, BadObstaclesNameTheirPath) {
  json j = minimalScene();
  j["obstacles"] = json::parse(R"([
    {"shape": "sphere", "center": [0.75, 0.6, 0.25], "radius": 0.1, "min": [0, 0, 0]},
    {"shape": "box", "min": [0.4, 0, 0.6], "max": [0.8, 0.2, 0.8]},
    {"shape": "box", "min": [0.4, 0, 0.1], "max": [0.8, 0.2, 0.3]},
    {"shape": "box", "min": [0.9, 0, 0.1], "max": [1.2, 0.2, 0.3]},
    {"shape": "box", "min": [0.55, 0, 0.6], "max": [0.6, 0.3, 0.7],
     "motion": {"type": "piston", "amplitude": 0.1, "hinge": [0, 0, 0]}},
    {"shape": "cone", "center": [0.75, 0.6, 0.25]}
  ])");
  j["solver"]["repulsive_strength"] = 3;
  const auto errors = errorsOf(j.dump(), "o.json");
  EXPECT_TRUE(contains(errors, "o.json: /obstacles/0/min: does not apply to shape 'sphere'"))
      << joined(errors);
  // Overlap and reach come from sim::validateObstacles(), with the indices of the file.
  EXPECT_TRUE(contains(errors, "o.json: /obstacles/2: overlaps the fluid block /fluid/0"))
      << joined(errors);
  EXPECT_TRUE(contains(errors, "o.json: /obstacles/3: extends outside the container"))
      << joined(errors);
  EXPECT_TRUE(contains(errors, "o.json: /obstacles/4/motion/hinge: only applies to a 'flap'"))
      << joined(errors);
  EXPECT_TRUE(contains(errors, "o.json: /obstacles/5/shape: expected one of")) << joined(errors);
  EXPECT_TRUE(contains(errors, "o.json: /solver/repulsive_strength: only applies with"))
      << joined(errors);
  EXPECT_FALSE(contains(errors, "o.json: /obstacles/1:")) << joined(errors);
  EXPECT_EQ(errors.size(), 6u) << joined(errors);

  json d = json::parse(R"({
    "dimension": 2, "container": {"min": [0, 0], "max": [1, 1]},
    "fluid": [{"min": [0, 0], "max": [0.5, 0.5]}], "solver": {"spacing": 0.05},
    "obstacles": [{"shape": "cylinder", "center": [0.7, 0.2], "radius": 0.1, "length": 0.2},
                  {"min": [0.8, 0], "max": [0.85, 0.3],
                   "motion": {"type": "flap", "hinge": [0.825, 0], "axis": [0, 0, 1],
                              "amplitude": 5}}]
  })");
  const auto errors2d = errorsOf(d.dump(), "d.json");
  EXPECT_TRUE(contains(errors2d, "d.json: /obstacles/0/shape: a cylinder needs a 3D scene"))
      << joined(errors2d);
  EXPECT_TRUE(contains(errors2d, "d.json: /obstacles/1/motion/axis: a 2D flap turns about z"))
      << joined(errors2d);
}
