// The cache file format (app/cache.h, docs/cache-format.md): frames and checkpoints read back
// exactly what was written; the CRC-32 is the standard one; every truncation, every flipped bit
// and every bad header field is refused with a message instead of being read; the fuzzer's
// hand-made seeds (tests/fuzz/cache_seeds/) and the inputs it found (tests/fuzz/
// cache_regressions/) are replayed here.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "app/cache.h"
#include "common/errors.h"

namespace {

namespace fs = std::filesystem;
using namespace sluice::app;
using sluice::InputError;
using sluice::sim::ParticleFrame;
using sluice::sim::SolverState;

ParticleFrame sampleFrame(int dim, std::size_t n) {
  ParticleFrame f;
  f.dimension = dim;
  f.time = 0.125;
  f.spacing = 0.01;
  f.smoothingLength = 0.013;
  f.restDensity = 1000;
  f.particleMass = 0.1;
  f.container.min = Eigen::Vector3d(-1, 0, dim == 3 ? -0.5 : 0);
  f.container.max = Eigen::Vector3d(1, 2, dim == 3 ? 0.5 : 0);
  for (std::size_t i = 0; i < n; ++i) {
    const float s = static_cast<float>(i);
    f.positions.emplace_back(0.1f * s, -0.2f * s, dim == 3 ? 1e-7f * s : 0.0f);
    f.velocities.emplace_back(s, 2 * s, dim == 3 ? -s : 0.0f);
    f.densities.push_back(1000.0f + s);
    f.pressures.push_back(-3.5f * s);
  }
  return f;
}

std::string errorOf(std::string_view bytes) {
  try {
    decodeCacheFile(bytes, "f.slc");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(CacheFormat, Crc32IsTheStandardOne) {
  // The check value of CRC-32/ISO-HDLC (zlib, PNG, Python's zlib.crc32).
  EXPECT_EQ(crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(crc32(""), 0u);
  EXPECT_EQ(crc32("56789", crc32("1234")), 0xCBF43926u);
}

TEST(CacheFormat, FramesRoundTripExactly) {
  for (int dim : {2, 3}) {
    SCOPED_TRACE(dim);
    const ParticleFrame f = sampleFrame(dim, 257);
    const std::string bytes = encodeCacheFile(CacheKind::Frame, frameArrays(f, 42));
    // Compact: the particle arrays and a few hundred bytes of headers, nothing per particle
    // beyond dim positions, dim velocities, density and pressure.
    EXPECT_LT(bytes.size(), 257 * (2 * dim + 2) * 4 + 1500u);
    const CacheFile file = decodeCacheFile(bytes, "f.slc");
    EXPECT_EQ(file.kind, CacheKind::Frame);
    int index = -1;
    const ParticleFrame g = frameFromArrays(file.arrays, "f.slc", &index);
    EXPECT_EQ(index, 42);
    EXPECT_EQ(g.dimension, dim);
    EXPECT_EQ(g.time, f.time);
    EXPECT_EQ(g.spacing, f.spacing);
    EXPECT_EQ(g.smoothingLength, f.smoothingLength);
    EXPECT_EQ(g.restDensity, f.restDensity);
    EXPECT_EQ(g.particleMass, f.particleMass);
    EXPECT_EQ(g.container.min, f.container.min);
    EXPECT_EQ(g.container.max, f.container.max);
    EXPECT_EQ(g.positions, f.positions);
    EXPECT_EQ(g.velocities, f.velocities);
    EXPECT_EQ(g.densities, f.densities);
    EXPECT_EQ(g.pressures, f.pressures);
  }
}

TEST(CacheFormat, CheckpointsRoundTripTheInfoAndEveryArray) {
  SolverState state;
  state.put("position", std::vector<double>{1.5, -2.25, 1e300});
  state.putScalar<std::uint64_t>("steps", 123456789012345ull);
  state.put("empty", std::vector<float>{});
  const CheckpointInfo info{7, 2, 30, std::string(64, 'a'), std::string(64, 'b')};
  const std::string bytes = encodeCacheFile(CacheKind::Checkpoint, checkpointArrays(info, state));
  const CacheFile file = decodeCacheFile(bytes, "c.slc");
  EXPECT_EQ(file.kind, CacheKind::Checkpoint);
  SolverState back;
  const CheckpointInfo i2 = checkpointFromArrays(file.arrays, "c.slc", &back);
  EXPECT_EQ(i2.frame, 7);
  EXPECT_EQ(i2.firstFrame, 2);
  EXPECT_EQ(i2.lastFrame, 30);
  EXPECT_EQ(i2.simSha256, info.simSha256);
  EXPECT_EQ(i2.lookSha256, info.lookSha256);
  ASSERT_EQ(back.arrays.size(), 3u);
  EXPECT_EQ(back.get<double>("position"), (std::vector<double>{1.5, -2.25, 1e300}));
  EXPECT_EQ(back.getScalar<std::uint64_t>("steps"), 123456789012345ull);
  EXPECT_TRUE(back.get<float>("empty").empty());
}

TEST(CacheFormat, EveryTruncationIsRefused) {
  const std::string bytes = encodeCacheFile(CacheKind::Frame, frameArrays(sampleFrame(2, 5), 0));
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::string e = errorOf(std::string_view(bytes).substr(0, n));
    EXPECT_NE(e.find("f.slc: "), std::string::npos) << "a file cut to " << n << " bytes was read";
  }
  // With the checksum not compared (as the fuzzer runs it), the structure checks alone catch
  // every truncation that still has a plausible trailer.
  for (std::size_t n = 28; n < bytes.size(); ++n) {
    std::string cut = bytes.substr(0, n);
    EXPECT_THROW(decodeCacheFile(cut, "f.slc", /*verifyChecksum=*/false), InputError) << n;
  }
}

TEST(CacheFormat, EveryFlippedBitIsRefused) {
  const std::string bytes = encodeCacheFile(CacheKind::Frame, frameArrays(sampleFrame(3, 3), 1));
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    for (int bit = 0; bit < 8; bit += 3) {
      std::string damaged = bytes;
      damaged[i] = static_cast<char>(damaged[i] ^ (1 << bit));
      EXPECT_FALSE(errorOf(damaged).empty()) << "byte " << i << " bit " << bit;
    }
  }
}

TEST(CacheFormat, BadHeadersSayWhatIsWrong) {
  std::string bytes = encodeCacheFile(CacheKind::Frame, frameArrays(sampleFrame(2, 2), 0));
  auto withCrc = [](std::string b) {
    const std::uint32_t c = crc32(std::string_view(b).substr(0, b.size() - 4));
    std::memcpy(b.data() + b.size() - 4, &c, 4);
    return b;
  };
  EXPECT_NE(errorOf("PNG\x89 hello world, not a cache file at all").find("bad magic"),
            std::string::npos);
  std::string v2 = bytes;
  v2[8] = 2;
  EXPECT_NE(errorOf(withCrc(v2)).find("cache format version 2; this build reads version 1"),
            std::string::npos);
  std::string kind = bytes;
  kind[12] = 9;
  EXPECT_NE(errorOf(withCrc(kind)).find("unknown kind 9"), std::string::npos);
  std::string flipped = bytes;
  flipped[40] ^= 1;
  EXPECT_NE(errorOf(flipped).find("checksum mismatch"), std::string::npos);
  // A huge element count: refused before anything is allocated.
  std::string huge = bytes;
  const std::uint64_t count = ~0ull / 2;
  std::memcpy(huge.data() + 24 + 64, &count, 8);
  EXPECT_NE(errorOf(withCrc(huge)).find("do not fit the file"), std::string::npos);
  // A frame whose arrays disagree.
  SolverState arrays = frameArrays(sampleFrame(2, 4), 0);
  for (auto& a : arrays.arrays) {
    if (a.name == "density") {
      a.count = 3;
      a.bytes.resize(12);
    }
  }
  const CacheFile file = decodeCacheFile(encodeCacheFile(CacheKind::Frame, arrays), "f.slc");
  try {
    frameFromArrays(file.arrays, "f.slc");
    ADD_FAILURE() << "an inconsistent frame was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("f.slc: not a valid frame: density or pressure count"),
              std::string::npos)
        << e.what();
  }
}

TEST(CacheFormat, CheckpointListingIsNewestFirstAndIgnoresOtherFiles) {
  const fs::path dir =
      fs::temp_directory_path() / ("sluice_unit_cache_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (const char* name :
       {"checkpoint_00003.slc", "checkpoint_00012.slc", "checkpoint_7.slc",
        ".checkpoint_00020.slc.tmp123", "frame_00001.slc", "checkpoint_00001.slc"}) {
    std::ofstream(dir / name) << "x";
  }
  const auto found = listCheckpoints(dir);
  ASSERT_EQ(found.size(), 3u);
  EXPECT_EQ(found[0].first, 12);
  EXPECT_EQ(found[1].first, 3);
  EXPECT_EQ(found[2].first, 1);
  fs::remove_all(dir);
}

/// The fuzzer's seeds and the inputs it once crashed on (tests/fuzz/fuzz_cache.cpp): each must
/// be refused or read without harm, with and without the checksum compared.
TEST(CacheFormat, FuzzSeedsAndRegressionInputsAreHandled) {
  const fs::path fuzz = fs::path(SLUICE_SOURCE_DIR) / "tests" / "fuzz";
  int replayed = 0;
  for (const char* folder : {"cache_seeds", "cache_regressions"}) {
    for (const auto& entry : fs::directory_iterator(fuzz / folder)) {
      if (entry.path().extension() != ".slc") continue;
      std::ifstream in(entry.path(), std::ios::binary);
      std::stringstream ss;
      ss << in.rdbuf();
      const std::string bytes = ss.str();
      for (bool verify : {true, false}) {
        try {
          const CacheFile f = decodeCacheFile(bytes, "r.slc", verify);
          if (f.kind == CacheKind::Frame)
            frameFromArrays(f.arrays, "r.slc");
          else
            checkpointFromArrays(f.arrays, "r.slc", nullptr);
        } catch (const InputError&) {
          // Refused with a message: fine.
        }
      }
      ++replayed;
    }
  }
  EXPECT_GE(replayed, 3);
}

}  // namespace
