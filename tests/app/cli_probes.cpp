// Probes and particle exports through the CLI (docs/probes.md): scenes/test/probes_2d.json
// writes every kind of probe at its own rate, plots, and VTU/PVD/CSV particles; Debian's VTK
// (python3-vtk9, a real reader, not ours) reads the ParaView series back with the same values;
// a missing reference is refused before the run; missing matplotlib skips the plots only.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "app/particle_export.h"
#include "app/probe_output.h"
#include "cli_util.h"

using namespace cli_test;
using nlohmann::json;

namespace {

const std::string kScene = sourcePath("scenes/test/probes_2d.json");

bool isPng(const fs::path& p) {
  const std::string bytes = readFile(p);
  return bytes.size() > 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

TEST(CliProbes, EveryProbeAtItsOwnRatePlotsAndParaViewFiles) {
  TempDir dir("probes_all");
  const fs::path out = dir.path() / "out";
  const Result r = runSluice("run " + quote(kScene) + " -o " + quote(out.string()), dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const json run = json::parse(readFile(out / "run.json"));
  ASSERT_TRUE(run["probes"].is_object()) << run.dump(2);
  EXPECT_EQ(run["probes"]["count"], 6);
  EXPECT_EQ(run["probes"]["plots"], "written") << "python3-matplotlib is a dependency";

  // Samples at k / rate for k = 0 .. floor(end * rate), end = 0.2 s.
  const std::pair<const char*, double> rates[] = {{"gauge", 50}, {"point", 40}, {"floor", 50},
                                                  {"box", 50},   {"front", 30}, {"top", 30}};
  std::size_t total = 0;
  for (const auto& [name, rate] : rates) {
    SCOPED_TRACE(name);
    const auto t = sluice::app::readCsv(out / "probes" / (std::string(name) + ".csv"));
    const std::size_t expected = static_cast<std::size_t>(std::floor(0.2 * rate + 1e-9)) + 1;
    ASSERT_EQ(t.rows.size(), expected);
    total += expected;
    for (std::size_t k = 0; k < t.rows.size(); ++k)
      EXPECT_NEAR(t.rows[k][0], static_cast<double>(k) / rate, 1e-12);
    EXPECT_TRUE(isPng(out / "probes" / (std::string(name) + ".png")));
  }
  EXPECT_EQ(run["probes"]["samples"], total);

  const json index = json::parse(readFile(out / "probes" / "probes.json"));
  ASSERT_EQ(index["probes"].size(), 6u);
  // Column sets, 2D.
  EXPECT_EQ(sluice::app::readCsv(out / "probes" / "point.csv").columns,
            (std::vector<std::string>{"time", "vx", "vy", "p", "shepard"}));
  EXPECT_EQ(sluice::app::readCsv(out / "probes" / "top.csv").columns,
            (std::vector<std::string>{"time", "top", "x", "y"}));

  // Known answers at t = 0 (the column of 0.1 x 0.2 m starts hydrostatic): the floor carries
  // the weight rho0 g a h per unit depth (docs/validation.md: 2 %); the far wall region feels
  // nothing yet; the gauge reads the column height (0.5 dp); the front is at x = a.
  const double weight = 1000.0 * 9.81 * 0.1 * 0.2;
  const auto floor = sluice::app::readCsv(out / "probes" / "floor.csv");
  EXPECT_NEAR(-floor.rows[0][2], weight, 0.02 * weight);
  EXPECT_EQ(sluice::app::readCsv(out / "probes" / "box.csv").rows[0][1], 0.0);
  EXPECT_NEAR(sluice::app::readCsv(out / "probes" / "gauge.csv").rows[0][1], 0.2, 0.005);
  EXPECT_NEAR(sluice::app::readCsv(out / "probes" / "front.csv").rows[0][1], 0.1, 1e-6);
  const auto point = sluice::app::readCsv(out / "probes" / "point.csv");
  EXPECT_NEAR(point.rows[0][3], 1000.0 * 9.81 * (0.2 - 0.05), 0.03 * 1000.0 * 9.81 * 0.2);
  // The surge advances.
  const auto front = sluice::app::readCsv(out / "probes" / "front.csv");
  EXPECT_GT(front.rows.back()[1], 0.15);

  // Particle exports: one VTU and CSV per frame (0.2 s at 20 fps: 5 frames), listed in the PVD.
  const auto pvd = sluice::app::readPvd(out / "particles" / "particles.pvd");
  ASSERT_EQ(pvd.size(), 5u);
  EXPECT_EQ(run["particle_exports"]["frames"], 5);
  // The VTK reader's view of every file equals ours, value for value.
  ASSERT_NE(std::string(SLUICE_VTK_PYTHON), "")
      << "no python3 with VTK found at configure time: run scripts/install-deps";
  const fs::path dump = dir.path() / "vtk.json";
  const std::string command =
      quote(SLUICE_VTK_PYTHON) + " " + quote(sourcePath("tests/app/read_pvd_vtk.py")) + " " +
      quote((out / "particles" / "particles.pvd").string()) + " > " + quote(dump.string());
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const json vtk = json::parse(readFile(dump));
  ASSERT_EQ(vtk.size(), pvd.size());
  for (std::size_t k = 0; k < pvd.size(); ++k) {
    SCOPED_TRACE(pvd[k].second);
    EXPECT_NEAR(pvd[k].first, 0.05 * static_cast<double>(k), 1e-12);
    EXPECT_EQ(vtk[k]["time"].get<double>(), pvd[k].first);
    const auto ours = sluice::app::readVtu(out / "particles" / pvd[k].second);
    const std::size_t n = ours.positions.size();
    ASSERT_EQ(n, 200u);
    ASSERT_EQ(vtk[k]["points"], n);
    ASSERT_EQ(vtk[k]["cells"], n);
    EXPECT_EQ(vtk[k]["cell_type"], 1);  // VTK_VERTEX
    const auto& a = vtk[k]["arrays"];
    for (const char* field : {"velocity", "density", "pressure", "surface"})
      ASSERT_TRUE(a.contains(field)) << field;
    std::size_t tagged = 0;
    for (std::size_t i = 0; i < n; ++i) {
      for (int d = 0; d < 3; ++d) {
        ASSERT_EQ(static_cast<float>(vtk[k]["positions"][3 * i + d].get<double>()),
                  ours.positions[i][d]);
        ASSERT_EQ(static_cast<float>(a["velocity"][3 * i + d].get<double>()),
                  ours.velocities[i][d]);
      }
      ASSERT_EQ(static_cast<float>(a["density"][i].get<double>()), ours.densities[i]);
      ASSERT_EQ(static_cast<float>(a["pressure"][i].get<double>()), ours.pressures[i]);
      ASSERT_EQ(a["surface"][i].get<double>(), ours.surface[i]);
      tagged += ours.surface[i];
    }
    // A 10 x 20 block has a free surface: some particles tagged, not all.
    EXPECT_GT(tagged, 10u);
    EXPECT_LT(tagged, n);
    // The CSV export of the same frame has the same values (9 digits reproduce a float).
    const std::string stem = pvd[k].second.substr(0, pvd[k].second.size() - 4);
    const auto csv = sluice::app::readCsv(out / "particles" / (stem + ".csv"));
    ASSERT_EQ(csv.rows.size(), n);
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_EQ(static_cast<float>(csv.rows[i][0]), ours.positions[i].x());
      ASSERT_EQ(static_cast<float>(csv.rows[i][6]), ours.densities[i]);
      ASSERT_EQ(csv.rows[i][8], ours.surface[i]);
    }
  }

  // A second run into the same folder is refused: nothing is overwritten.
  const Result again = runSluice("run " + quote(kScene) + " -o " + quote(out.string()), dir.path());
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.err.find("probes/"), std::string::npos) << again.err;
}

TEST(CliProbes, WithoutMatplotlibThePlotsAreSkippedAndTheRunSucceeds) {
  TempDir dir("probes_noplot");
  const fs::path out = dir.path() / "out";
  ::setenv("SLUICE_PYTHON", "/bin/false", 1);  // an interpreter that cannot import matplotlib
  const Result r = runSluice("run " + quote(kScene) + " -o " + quote(out.string()), dir.path());
  ::unsetenv("SLUICE_PYTHON");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("plots skipped"), std::string::npos) << r.err;
  const json run = json::parse(readFile(out / "run.json"));
  EXPECT_EQ(run["probes"]["plots"].get<std::string>().rfind("plots skipped", 0), 0u);
  EXPECT_TRUE(fs::exists(out / "probes" / "front.csv"));
  EXPECT_FALSE(fs::exists(out / "probes" / "front.png"));
}

TEST(CliProbes, MissingReferenceIsRefusedBeforeAnythingRuns) {
  TempDir dir("probes_ref");
  json scene = json::parse(readFile(kScene), nullptr, true, true);
  scene["probes"]["fronts"][0]["reference"]["file"] = "no_such_reference.csv";
  const fs::path path = dir.path() / "s.json";
  std::ofstream(path) << scene.dump(2);
  const fs::path out = dir.path() / "out";
  const Result r =
      runSluice("run " + quote(path.string()) + " -o " + quote(out.string()), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("s.json: /probes/fronts/0/reference/file: no such file "
                       "'no_such_reference.csv'"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out / "run.json"));
  // `sluice check` says the same.
  const Result c = runSluice("check " + quote(path.string()), dir.path());
  EXPECT_EQ(c.code, 2);
  // A column the file does not have is refused too.
  scene["probes"]["fronts"][0]["reference"]["file"] =
      (fs::path(SLUICE_SHARED_DATA_DIR) / "martin_moyce_1952_front_n2_2.csv")
          .lexically_relative(dir.path())
          .string();
  scene["probes"]["fronts"][0]["reference"]["columns"] = {"T", "X"};
  std::ofstream(path) << scene.dump(2);
  const Result col = runSluice("check " + quote(path.string()), dir.path());
  EXPECT_EQ(col.code, 2);
  EXPECT_NE(col.err.find("has no column 'X'"), std::string::npos) << col.err;
}

}  // namespace
