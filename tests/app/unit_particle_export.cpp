// Export round trips: a frame written as VTU, CSV and PVD reads back to the same values with
// Sluice's own readers (bit for bit: raw binary floats; CSV to its 9 significant digits), and
// probe CSVs read back with readCsv. The VTK reader's view of the same files is checked in
// cli_probes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "app/output.h"
#include "app/particle_export.h"
#include "app/probe_output.h"
#include "common/errors.h"

namespace fs = std::filesystem;
using namespace sluice::app;

namespace {

sluice::sim::ParticleFrame randomFrame(int dim, std::size_t n) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  sluice::sim::ParticleFrame f;
  f.dimension = dim;
  f.time = 0.1 + 1.0 / 3.0;  // not a short decimal
  f.spacing = 0.01;
  for (std::size_t i = 0; i < n; ++i) {
    f.positions.emplace_back(u(rng), u(rng), dim == 3 ? u(rng) : 0.0f);
    f.velocities.emplace_back(u(rng), u(rng), dim == 3 ? u(rng) : 0.0f);
    f.densities.push_back(1000.0f + 10.0f * u(rng));
    f.pressures.push_back(1.0e4f * u(rng));
  }
  return f;
}

class ExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    mDir = fs::temp_directory_path() / ("sluice_unit_export_" + std::to_string(::getpid()));
    fs::remove_all(mDir);
    fs::create_directories(mDir);
  }
  void TearDown() override { fs::remove_all(mDir); }
  fs::path mDir;
};

TEST_F(ExportTest, VtuRoundTripIsBitExact) {
  for (int dim : {2, 3}) {
    const auto f = randomFrame(dim, 1234);
    std::vector<std::uint8_t> tags(f.size());
    for (std::size_t i = 0; i < tags.size(); ++i)
      tags[i] = static_cast<std::uint8_t>(i % 3 == 0);
    writeFileAtomic(mDir / "a.vtu", vtuOf(f, tags));
    const VtuContents back = readVtu(mDir / "a.vtu");
    ASSERT_EQ(back.positions.size(), f.size());
    ASSERT_EQ(back.surface.size(), f.size());
    for (std::size_t i = 0; i < f.size(); ++i) {
      ASSERT_EQ(back.positions[i], f.positions[i]) << i;
      ASSERT_EQ(back.velocities[i], f.velocities[i]) << i;
      ASSERT_EQ(back.densities[i], f.densities[i]) << i;
      ASSERT_EQ(back.pressures[i], f.pressures[i]) << i;
      ASSERT_EQ(back.surface[i], tags[i]) << i;
    }
  }
  // Without tags the surface array is left out; an empty frame is a valid empty grid.
  const auto f = randomFrame(3, 5);
  writeFileAtomic(mDir / "b.vtu", vtuOf(f, {}));
  EXPECT_TRUE(readVtu(mDir / "b.vtu").surface.empty());
  writeFileAtomic(mDir / "c.vtu", vtuOf(randomFrame(3, 0), {}));
  EXPECT_EQ(readVtu(mDir / "c.vtu").positions.size(), 0u);
  EXPECT_THROW(vtuOf(f, {1, 0}), sluice::Error);  // wrong tag count
}

TEST_F(ExportTest, TruncatedVtuIsRefused) {
  const std::string text = vtuOf(randomFrame(3, 100), {});
  writeFileAtomic(mDir / "t.vtu", text.substr(0, text.size() / 2));
  EXPECT_THROW(readVtu(mDir / "t.vtu"), sluice::InputError);
  writeFileAtomic(mDir / "n.vtu", "<VTKFile type=\"PolyData\"/>");
  EXPECT_THROW(readVtu(mDir / "n.vtu"), sluice::InputError);
}

TEST_F(ExportTest, PvdRoundTripKeepsTimesExactly) {
  const std::vector<std::pair<double, std::string>> entries{
      {0.0, "particles_00000.vtu"}, {1.0 / 30.0, "particles_00001.vtu"}, {0.1, "p2.vtu"}};
  writeFileAtomic(mDir / "p.pvd", pvdOf(entries));
  EXPECT_EQ(readPvd(mDir / "p.pvd"), entries);
}

TEST_F(ExportTest, ParticleCsvRoundTripTo9Digits) {
  const auto f = randomFrame(3, 200);
  std::vector<std::uint8_t> tags(f.size(), 1);
  writeFileAtomic(mDir / "p.csv", particleCsvOf(f, tags));
  const CsvTable t = readCsv(mDir / "p.csv");
  ASSERT_EQ(t.columns,
            (std::vector<std::string>{"x", "y", "z", "vx", "vy", "vz", "rho", "p", "surface"}));
  ASSERT_EQ(t.rows.size(), f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    // 9 significant digits reproduce a float exactly.
    ASSERT_EQ(static_cast<float>(t.rows[i][0]), f.positions[i].x());
    ASSERT_EQ(static_cast<float>(t.rows[i][4]), f.velocities[i].y());
    ASSERT_EQ(static_cast<float>(t.rows[i][7]), f.pressures[i]);
    ASSERT_EQ(t.rows[i][8], 1.0);
  }
}

TEST_F(ExportTest, ProbeCsvRoundTripAndNaN) {
  sluice::sim::ProbeSeries s;
  s.columns = {"time", "vx", "p"};
  s.rows = {{0.0, 1.0 / 3.0, 101325.0}, {0.01, NAN, NAN}};
  writeFileAtomic(mDir / "probe.csv", probeCsv(s));
  const CsvTable t = readCsv(mDir / "probe.csv");
  ASSERT_EQ(t.columns, s.columns);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_NEAR(t.rows[0][1], 1.0 / 3.0, 1e-9);
  EXPECT_EQ(t.rows[0][2], 101325.0);
  EXPECT_TRUE(std::isnan(t.rows[1][1]));  // a point probe in air
  // A ragged or non-numeric file is refused with the line number.
  writeFileAtomic(mDir / "bad.csv", "# comment\nT,Z\n1,2\n3\n");
  try {
    readCsv(mDir / "bad.csv");
    FAIL();
  } catch (const sluice::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 4"), std::string::npos) << e.what();
  }
}

TEST_F(ExportTest, ProbeSeriesReadBackForAResume) {
  Scene scene;
  scene.sim.dimension = 2;
  ProbeSettings gauge, front;
  gauge.def.kind = sluice::sim::ProbeKind::Gauge;
  gauge.def.name = "g";
  front.def.kind = sluice::sim::ProbeKind::Front;
  front.def.name = "f";
  scene.probes.list = {gauge, front};
  sluice::sim::ProbeSeries s;
  s.def = gauge.def;
  s.columns = sluice::sim::probeColumns(gauge.def, 2);
  s.rows = {{0.0, 0.2}, {0.1, 0.19}};
  writeFileAtomic(mDir / "g.csv", probeCsv(s));
  const auto rows = readProbeSeries(mDir, scene);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0], s.rows);
  EXPECT_TRUE(rows[1].empty());  // no f.csv yet
  // A CSV of another kind of probe under the same name is refused.
  writeFileAtomic(mDir / "f.csv", "time,fx,fy\n0,1,2\n");
  EXPECT_THROW(readProbeSeries(mDir, scene), sluice::InputError);
}

}  // namespace
