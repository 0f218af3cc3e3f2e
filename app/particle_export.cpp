#include "app/particle_export.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/errors.h"

namespace sluice::app {
namespace fs = std::filesystem;

namespace {

static_assert(sizeof(float) == 4);

/// One array of the appended block.
struct Block {
  std::string name;
  std::string type;  // Float32, UInt8, Int64
  int components;
  std::string bytes;
};

template <class T>
void append(std::string& out, const T& v) {
  char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  out.append(raw, sizeof(T));
}

std::string fmtTime(double t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", t);
  return buf;
}

std::string attribute(const std::string& tag, const std::string& name) {
  const std::string key = name + "=\"";
  const auto at = tag.find(key);
  if (at == std::string::npos) return "";
  const auto begin = at + key.size();
  const auto end = tag.find('"', begin);
  return end == std::string::npos ? "" : tag.substr(begin, end - begin);
}

std::string readAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path.string() + "': " + std::strerror(errno));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

std::string vtuOf(const sim::ParticleFrame& frame, const std::vector<std::uint8_t>& surface) {
  const std::size_t n = frame.size();
  if (!surface.empty() && surface.size() != n)
    throw Error("vtuOf: " + std::to_string(surface.size()) + " surface tags for " +
                std::to_string(n) + " particles");
  std::vector<Block> point, cells;
  Block positions{"Points", "Float32", 3, {}}, velocity{"velocity", "Float32", 3, {}};
  Block density{"density", "Float32", 1, {}}, pressure{"pressure", "Float32", 1, {}};
  Block tag{"surface", "UInt8", 1, {}};
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) {
      append(positions.bytes, frame.positions[i][d]);
      append(velocity.bytes, frame.velocities[i][d]);
    }
    append(density.bytes, i < frame.densities.size() ? frame.densities[i] : NAN);
    append(pressure.bytes, i < frame.pressures.size() ? frame.pressures[i] : NAN);
    if (!surface.empty()) append(tag.bytes, surface[i]);
  }
  // One VTK_VERTEX (type 1) per particle: ParaView shows an unstructured grid's cells.
  Block connectivity{"connectivity", "Int64", 1, {}}, offsets{"offsets", "Int64", 1, {}};
  Block types{"types", "UInt8", 1, {}};
  for (std::size_t i = 0; i < n; ++i) {
    append(connectivity.bytes, static_cast<std::int64_t>(i));
    append(offsets.bytes, static_cast<std::int64_t>(i + 1));
    append(types.bytes, static_cast<std::uint8_t>(1));
  }
  std::vector<Block*> order{&velocity, &density, &pressure};
  if (!surface.empty()) order.push_back(&tag);
  std::uint64_t offset = 0;
  std::string xml;
  auto dataArray = [&](Block& b) {
    xml += "        <DataArray type=\"" + b.type + "\" Name=\"" + b.name +
           "\" NumberOfComponents=\"" + std::to_string(b.components) +
           "\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
    offset += sizeof(std::uint64_t) + b.bytes.size();
  };
  char head[256];
  std::snprintf(head, sizeof head,
                "<?xml version=\"1.0\"?>\n"
                "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
                "header_type=\"UInt64\">\n"
                "  <UnstructuredGrid>\n"
                "    <Piece NumberOfPoints=\"%zu\" NumberOfCells=\"%zu\">\n",
                n, n);
  xml += head;
  xml +=
      "      <FieldData>\n        <DataArray type=\"Float64\" Name=\"TimeValue\" "
      "NumberOfTuples=\"1\" format=\"ascii\">" +
      fmtTime(frame.time) + "</DataArray>\n      </FieldData>\n";
  xml += "      <PointData Scalars=\"density\" Vectors=\"velocity\">\n";
  for (Block* b : order)
    dataArray(*b);
  xml += "      </PointData>\n      <Points>\n";
  dataArray(positions);
  xml += "      </Points>\n      <Cells>\n";
  dataArray(connectivity);
  dataArray(offsets);
  dataArray(types);
  xml +=
      "      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n  <AppendedData encoding=\"raw\">\n"
      "   _";
  order.push_back(&positions);
  order.push_back(&connectivity);
  order.push_back(&offsets);
  order.push_back(&types);
  for (Block* b : order) {
    append(xml, static_cast<std::uint64_t>(b->bytes.size()));
    xml += b->bytes;
  }
  xml += "\n  </AppendedData>\n</VTKFile>\n";
  return xml;
}

std::string particleCsvOf(const sim::ParticleFrame& frame,
                          const std::vector<std::uint8_t>& surface) {
  std::string out = "x,y,z,vx,vy,vz,rho,p,surface\n";
  char line[320];
  for (std::size_t i = 0; i < frame.size(); ++i) {
    const auto& x = frame.positions[i];
    const auto& v = frame.velocities[i];
    std::snprintf(line, sizeof line, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d\n", x.x(), x.y(),
                  x.z(), v.x(), v.y(), v.z(), i < frame.densities.size() ? frame.densities[i] : NAN,
                  i < frame.pressures.size() ? frame.pressures[i] : NAN,
                  i < surface.size() ? static_cast<int>(surface[i]) : 0);
    out += line;
  }
  return out;
}

std::string pvdOf(const std::vector<std::pair<double, std::string>>& entries) {
  std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const auto& [time, file] : entries) {
    xml += "    <DataSet timestep=\"" + fmtTime(time) + "\" group=\"\" part=\"0\" file=\"" + file +
           "\"/>\n";
  }
  xml += "  </Collection>\n</VTKFile>\n";
  return xml;
}

VtuContents readVtu(const fs::path& path) {
  const std::string text = readAll(path);
  const std::string name = "'" + path.string() + "'";
  if (text.find("type=\"UnstructuredGrid\"") == std::string::npos ||
      text.find("header_type=\"UInt64\"") == std::string::npos)
    throw InputError(name + ": not a VTU with UInt64 headers");
  const auto marker = text.find("<AppendedData encoding=\"raw\">");
  if (marker == std::string::npos) throw InputError(name + ": no raw appended data");
  const auto underscore = text.find('_', marker);
  if (underscore == std::string::npos) throw InputError(name + ": no appended data start");
  const std::size_t base = underscore + 1;
  const std::size_t points = std::strtoull(
      attribute(text.substr(text.find("<Piece"), 200), "NumberOfPoints").c_str(), nullptr, 10);

  VtuContents out;
  // Every DataArray tag before the appended block, with its offset.
  std::size_t at = 0;
  while ((at = text.find("<DataArray", at)) != std::string::npos && at < marker) {
    const auto end = text.find('>', at);
    const std::string tag = text.substr(at, end - at);
    at = end;
    if (attribute(tag, "format") != "appended") continue;
    const std::string array = attribute(tag, "Name"), type = attribute(tag, "type");
    const std::size_t off = std::strtoull(attribute(tag, "offset").c_str(), nullptr, 10);
    if (base + off + 8 > text.size()) throw InputError(name + ": truncated at " + array);
    std::uint64_t bytes = 0;
    std::memcpy(&bytes, text.data() + base + off, 8);
    if (base + off + 8 + bytes > text.size()) throw InputError(name + ": truncated in " + array);
    const char* data = text.data() + base + off + 8;
    auto floats = [&](int components) {
      if (type != "Float32" || bytes != points * components * 4)
        throw InputError(name + ": " + array + " has the wrong type or size");
      std::vector<float> v(points * components);
      // An empty frame has no data: memcpy from or to a null pointer is undefined even for 0
      // bytes (UBSan, unit_particle_export under -DSLUICE_ASAN_ALL_UNITS=ON).
      if (bytes > 0) std::memcpy(v.data(), data, bytes);
      return v;
    };
    auto vectors = [&](std::vector<Eigen::Vector3f>& target) {
      const auto v = floats(3);
      target.resize(points);
      for (std::size_t i = 0; i < points; ++i)
        target[i] = Eigen::Vector3f(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
    };
    if (array == "Points") {
      vectors(out.positions);
    } else if (array == "velocity") {
      vectors(out.velocities);
    } else if (array == "density") {
      out.densities = floats(1);
    } else if (array == "pressure") {
      out.pressures = floats(1);
    } else if (array == "surface") {
      if (type != "UInt8" || bytes != points) throw InputError(name + ": bad surface array");
      out.surface.assign(data, data + bytes);
    }
  }
  if (out.positions.size() != points) throw InputError(name + ": no Points array");
  return out;
}

std::vector<std::pair<double, std::string>> readPvd(const fs::path& path) {
  const std::string text = readAll(path);
  if (text.find("type=\"Collection\"") == std::string::npos)
    throw InputError("'" + path.string() + "': not a PVD collection");
  std::vector<std::pair<double, std::string>> out;
  std::size_t at = 0;
  while ((at = text.find("<DataSet", at)) != std::string::npos) {
    const auto end = text.find('>', at);
    const std::string tag = text.substr(at, end - at);
    at = end;
    out.emplace_back(std::strtod(attribute(tag, "timestep").c_str(), nullptr),
                     attribute(tag, "file"));
  }
  return out;
}

}  // namespace sluice::app
