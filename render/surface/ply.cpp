// Binary PLY export of a reconstructed mesh. No OpenVDB here: this file compiles in seconds.

#include <bit>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "common/errors.h"
#include "render/surface/surface.h"

namespace sluice::surface {

void writeFileAtomically(const std::filesystem::path& path,
                         const std::function<void(const std::filesystem::path&)>& write) {
  // A reader (or a crash) never sees half a file: write beside the target, then rename, which
  // replaces the target in one step on POSIX file systems.
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError(path.string() + ": cannot write: " + ec.message());
  }
}

void writePly(const std::filesystem::path& path, const render::Mesh& mesh) {
  static_assert(std::endian::native == std::endian::little, "PLY writer assumes little endian");
  const bool withNormals = mesh.normals.size() == mesh.vertices.size() && !mesh.vertices.empty();
  writeFileAtomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path.string() + ": cannot open for writing");
    out << "ply\nformat binary_little_endian 1.0\ncomment sluice surface mesh, metres\n"
        << "element vertex " << mesh.vertices.size() << "\n"
        << "property float x\nproperty float y\nproperty float z\n";
    if (withNormals) out << "property float nx\nproperty float ny\nproperty float nz\n";
    out << "element face " << mesh.triangles.size() << "\n"
        << "property list uchar uint vertex_indices\nend_header\n";
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      out.write(reinterpret_cast<const char*>(mesh.vertices[i].data()), 3 * sizeof(float));
      if (withNormals) {
        out.write(reinterpret_cast<const char*>(mesh.normals[i].data()), 3 * sizeof(float));
      }
    }
    const std::uint8_t three = 3;
    for (const auto& t : mesh.triangles) {
      out.write(reinterpret_cast<const char*>(&three), 1);
      out.write(reinterpret_cast<const char*>(t.data()), 3 * sizeof(std::uint32_t));
    }
    out.close();
    if (!out) throw InputError(path.string() + ": write failed");
  });
}

}  // namespace sluice::surface
