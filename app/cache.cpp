#include "app/cache.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>

#include "common/errors.h"

namespace sluice::app {
namespace fs = std::filesystem;

// The format is little-endian; arrays are copied as they lie in memory.
static_assert(std::endian::native == std::endian::little,
              "the cache format is little-endian; a big-endian build needs byte swapping");

namespace {

/// PNG's trick: a high byte catches 7-bit transfers, CR LF and LF catch line-ending
/// conversions, 0x1A stops a DOS `type`.
constexpr unsigned char kMagic[8] = {0x89, 'S', 'L', 'C', '\r', '\n', 0x1A, '\n'};
constexpr std::size_t kHeaderBytes = 24;   // magic, version, kind, count, reserved
constexpr std::size_t kSectionBytes = 80;  // name[64], u64 count, u8 type, 7 reserved
constexpr std::size_t kNameBytes = 64;
constexpr std::size_t kMaxSections = 4096;

constexpr std::array<std::uint32_t, 256> makeCrcTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k)
      c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

void append(std::string& out, const void* data, std::size_t n) {
  out.append(static_cast<const char*>(data), n);
}
template <class T>
void appendValue(std::string& out, T v) {
  append(out, &v, sizeof v);
}
template <class T>
T readValue(std::string_view bytes, std::size_t at) {
  T v;
  std::memcpy(&v, bytes.data() + at, sizeof v);
  return v;
}

std::size_t padTo8(std::size_t n) {
  return (n + 7) & ~std::size_t(7);
}

constexpr std::array<std::uint32_t, 256> kCrcTable = makeCrcTable();

bool knownType(std::uint8_t t) {
  return t >= 1 && t <= 5;
}

}  // namespace

std::uint32_t crc32(std::string_view bytes, std::uint32_t crc) {
  crc = ~crc;
  for (unsigned char b : bytes)
    crc = kCrcTable[(crc ^ b) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

std::string encodeCacheFile(CacheKind kind, const sim::SolverState& arrays) {
  std::size_t total = kHeaderBytes + 4;
  for (const auto& a : arrays.arrays)
    total += kSectionBytes + padTo8(a.bytes.size());
  std::string out;
  out.reserve(total);
  append(out, kMagic, sizeof kMagic);
  appendValue<std::uint32_t>(out, kCacheFormatVersion);
  appendValue<std::uint32_t>(out, static_cast<std::uint32_t>(kind));
  appendValue<std::uint32_t>(out, static_cast<std::uint32_t>(arrays.arrays.size()));
  appendValue<std::uint32_t>(out, 0);
  for (const auto& a : arrays.arrays) {
    if (a.name.empty() || a.name.size() >= kNameBytes)
      throw InputError("cache array name '" + a.name + "' must have 1 to 63 bytes");
    if (sim::elementSize(a.type) == 0 || a.bytes.size() != a.count * sim::elementSize(a.type))
      throw InputError("cache array '" + a.name + "' has a bad type or size");
    char name[kNameBytes] = {};
    std::memcpy(name, a.name.data(), a.name.size());
    append(out, name, kNameBytes);
    appendValue<std::uint64_t>(out, a.count);
    appendValue<std::uint8_t>(out, static_cast<std::uint8_t>(a.type));
    out.append(7, '\0');
    append(out, a.bytes.data(), a.bytes.size());
    out.append(padTo8(a.bytes.size()) - a.bytes.size(), '\0');
  }
  appendValue<std::uint32_t>(out, crc32(out));
  return out;
}

CacheFile decodeCacheFile(std::string_view bytes, const std::string& displayName,
                          bool verifyChecksum) {
  auto bad = [&](const std::string& what) -> InputError {
    return InputError(displayName + ": " + what);
  };
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw bad("not a Sluice cache file (bad magic number)");
  if (bytes.size() < kHeaderBytes + 4)
    throw bad("truncated (" + std::to_string(bytes.size()) + " bytes)");
  const auto version = readValue<std::uint32_t>(bytes, 8);
  if (version != kCacheFormatVersion) {
    throw bad("cache format version " + std::to_string(version) + "; this build reads version " +
              std::to_string(kCacheFormatVersion));
  }
  const std::size_t body = bytes.size() - 4;
  if (verifyChecksum) {
    const auto stored = readValue<std::uint32_t>(bytes, body);
    const std::uint32_t actual = crc32(bytes.substr(0, body));
    if (stored != actual) {
      char line[96];
      std::snprintf(line, sizeof line, "checksum mismatch (stored %08x, computed %08x): damaged",
                    stored, actual);
      throw bad(line);
    }
  }
  CacheFile file;
  const auto kind = readValue<std::uint32_t>(bytes, 12);
  if (kind != 1 && kind != 2) throw bad("unknown kind " + std::to_string(kind));
  file.kind = static_cast<CacheKind>(kind);
  const auto count = readValue<std::uint32_t>(bytes, 16);
  if (count > kMaxSections) throw bad("too many arrays (" + std::to_string(count) + ")");
  if (readValue<std::uint32_t>(bytes, 20) != 0) throw bad("reserved header field is not zero");

  std::set<std::string> names;
  std::size_t at = kHeaderBytes;
  for (std::uint32_t s = 0; s < count; ++s) {
    const std::string where = "array " + std::to_string(s);
    if (body - at < kSectionBytes) throw bad(where + ": truncated header");
    const char* name = bytes.data() + at;
    const std::size_t nameLength = strnlen(name, kNameBytes);
    if (nameLength == 0 || nameLength == kNameBytes) throw bad(where + ": bad name");
    sim::StateArray a;
    a.name.assign(name, nameLength);
    for (char c : a.name) {
      if (c < 0x21 || c > 0x7E) throw bad(where + ": name is not printable ASCII");
    }
    for (std::size_t k = nameLength; k < kNameBytes; ++k) {
      if (name[k] != '\0') throw bad(where + " '" + a.name + "': name padding is not zero");
    }
    a.count = readValue<std::uint64_t>(bytes, at + kNameBytes);
    const auto type = readValue<std::uint8_t>(bytes, at + kNameBytes + 8);
    if (!knownType(type)) throw bad("array '" + a.name + "': unknown type " + std::to_string(type));
    a.type = static_cast<sim::ElementType>(type);
    at += kSectionBytes;
    const std::size_t size = sim::elementSize(a.type);
    // Checked by division first: count * size may overflow.
    if (a.count > (body - at) / size) {
      throw bad("array '" + a.name + "': " + std::to_string(a.count) +
                " elements do not fit the file (truncated?)");
    }
    const std::size_t n = static_cast<std::size_t>(a.count) * size;
    if (padTo8(n) > body - at) throw bad("array '" + a.name + "': truncated padding");
    if (!names.insert(a.name).second) throw bad("array '" + a.name + "' appears twice");
    a.bytes.assign(bytes.begin() + static_cast<std::ptrdiff_t>(at),
                   bytes.begin() + static_cast<std::ptrdiff_t>(at + n));
    at += padTo8(n);
    file.arrays.arrays.push_back(std::move(a));
  }
  if (at != body)
    throw bad(std::to_string(body - at) + " bytes after the last array (damaged or not a cache)");
  return file;
}

CacheFile readCacheFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path.string() + "': " + std::strerror(errno));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError("cannot read '" + path.string() + "': " + std::strerror(errno));
  return decodeCacheFile(bytes, path.string());
}

sim::SolverState frameArrays(const sim::ParticleFrame& frame, int index) {
  sim::SolverState s;
  const int dim = frame.dimension;
  const std::size_t n = frame.size();
  s.putScalar<std::uint32_t>("frame", static_cast<std::uint32_t>(index));
  s.putScalar<std::uint32_t>("dimension", static_cast<std::uint32_t>(dim));
  s.putScalar("time", frame.time);
  s.putScalar("spacing", frame.spacing);
  s.putScalar("smoothing_length", frame.smoothingLength);
  s.putScalar("rest_density", frame.restDensity);
  s.putScalar("particle_mass", frame.particleMass);
  const double box[6] = {frame.container.min.x(), frame.container.min.y(), frame.container.min.z(),
                         frame.container.max.x(), frame.container.max.y(), frame.container.max.z()};
  s.put("container", box, 6);
  // 2D frames keep only x and y: the file stays compact.
  std::vector<float> xs(n * dim), vs(n * dim);
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < dim; ++d) {
      xs[i * dim + d] = frame.positions[i][d];
      vs[i * dim + d] = frame.velocities[i][d];
    }
  }
  s.put("position", xs);
  s.put("velocity", vs);
  s.put("density", frame.densities);
  s.put("pressure", frame.pressures);
  return s;
}

sim::ParticleFrame frameFromArrays(const sim::SolverState& s, const std::string& displayName,
                                   int* index) {
  try {
    sim::ParticleFrame f;
    const auto dim = s.getScalar<std::uint32_t>("dimension");
    if (dim != 2 && dim != 3) throw InputError("dimension " + std::to_string(dim));
    f.dimension = static_cast<int>(dim);
    const auto frame = s.getScalar<std::uint32_t>("frame");
    if (index) *index = static_cast<int>(std::min<std::uint32_t>(frame, 1u << 30));
    f.time = s.getScalar<double>("time");
    f.spacing = s.getScalar<double>("spacing");
    f.smoothingLength = s.getScalar<double>("smoothing_length");
    f.restDensity = s.getScalar<double>("rest_density");
    f.particleMass = s.getScalar<double>("particle_mass");
    double box[6];
    s.get("container", box, 6);
    f.container.min = Eigen::Vector3d(box[0], box[1], box[2]);
    f.container.max = Eigen::Vector3d(box[3], box[4], box[5]);
    const std::vector<float> xs = s.get<float>("position");
    if (xs.size() % dim != 0) throw InputError("position count is not a multiple of dimension");
    const std::size_t n = xs.size() / dim;
    const std::vector<float> vs = s.get<float>("velocity");
    if (vs.size() != xs.size()) throw InputError("velocity and position counts differ");
    f.densities = s.get<float>("density");
    f.pressures = s.get<float>("pressure");
    if (f.densities.size() != n || f.pressures.size() != n)
      throw InputError("density or pressure count differs from the particle count");
    f.positions.assign(n, Eigen::Vector3f::Zero());
    f.velocities.assign(n, Eigen::Vector3f::Zero());
    for (std::size_t i = 0; i < n; ++i) {
      for (std::uint32_t d = 0; d < dim; ++d) {
        f.positions[i][d] = xs[i * dim + d];
        f.velocities[i][d] = vs[i * dim + d];
      }
    }
    return f;
  } catch (const InputError& e) {
    throw InputError(displayName + ": not a valid frame: " + e.what());
  }
}

std::string cacheFrameName(int i) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "frame_%05d.slc", i);
  return buf;
}

std::string checkpointName(int i) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "checkpoint_%05d.slc", i);
  return buf;
}

sim::SolverState checkpointArrays(const CheckpointInfo& info, const sim::SolverState& state,
                                  const sim::SolverState& probes) {
  sim::SolverState s;
  s.putScalar<std::uint32_t>("run/frame", static_cast<std::uint32_t>(info.frame));
  s.putScalar<std::uint32_t>("run/first_frame", static_cast<std::uint32_t>(info.firstFrame));
  s.putScalar<std::uint32_t>("run/last_frame", static_cast<std::uint32_t>(info.lastFrame));
  s.put("run/sim_sha256", reinterpret_cast<const std::uint8_t*>(info.simSha256.data()),
        info.simSha256.size());
  s.put("run/look_sha256", reinterpret_cast<const std::uint8_t*>(info.lookSha256.data()),
        info.lookSha256.size());
  for (const auto& [prefix, part] : {std::pair{"solver/", &state}, {"probes/", &probes}}) {
    for (const auto& a : part->arrays) {
      sim::StateArray copy = a;
      copy.name = prefix + a.name;
      s.arrays.push_back(std::move(copy));
    }
  }
  return s;
}

CheckpointInfo checkpointFromArrays(const sim::SolverState& s, const std::string& displayName,
                                    sim::SolverState* state, sim::SolverState* probes) {
  try {
    CheckpointInfo info;
    auto frameNumber = [&](const char* name) {
      const auto v = s.getScalar<std::uint32_t>(name);
      if (v > (1u << 30)) throw InputError(std::string(name) + " out of range");
      return static_cast<int>(v);
    };
    info.frame = frameNumber("run/frame");
    info.firstFrame = frameNumber("run/first_frame");
    info.lastFrame = frameNumber("run/last_frame");
    const auto sim = s.get<std::uint8_t>("run/sim_sha256");
    const auto look = s.get<std::uint8_t>("run/look_sha256");
    info.simSha256.assign(sim.begin(), sim.end());
    info.lookSha256.assign(look.begin(), look.end());
    for (const auto& [prefix, part] :
         {std::pair{std::string("solver/"), state}, {std::string("probes/"), probes}}) {
      if (!part) continue;
      part->arrays.clear();
      for (const auto& a : s.arrays) {
        if (a.name.rfind(prefix, 0) != 0) continue;
        sim::StateArray copy = a;
        copy.name = a.name.substr(prefix.size());
        part->arrays.push_back(std::move(copy));
      }
    }
    return info;
  } catch (const InputError& e) {
    throw InputError(displayName + ": not a valid checkpoint: " + e.what());
  }
}

std::vector<std::pair<int, fs::path>> listCheckpoints(const fs::path& cacheDir) {
  std::vector<std::pair<int, fs::path>> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(cacheDir, ec)) {
    const std::string name = entry.path().filename().string();
    int frame = -1;
    char tail = 0;
    // Exactly checkpoint_<digits>.slc; temporary files start with '.'.
    if (std::sscanf(name.c_str(), "checkpoint_%d.sl%c", &frame, &tail) == 2 && tail == 'c' &&
        frame >= 0 && name == checkpointName(frame)) {
      found.emplace_back(frame, entry.path());
    }
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a > b; });
  return found;
}

}  // namespace sluice::app
