#pragma once
/// @file
/// Particle exports of a run (docs/probes.md "Exports"): per output frame, VTK XML unstructured
/// grids (DIR/particles/particles_NNNNN.vtu, one vertex cell per particle, so ParaView draws
/// them) indexed by a ParaView collection DIR/particles/particles.pvd, and plain CSV.
/// Readers for both formats are here too, for the round-trip tests.

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "sim/frame.h"

namespace sluice::app {

/// The VTU file of a frame: VTK XML UnstructuredGrid 1.0, little-endian, raw appended binary
/// data with UInt64 block headers. Point data: velocity (Float32 x 3), density, pressure
/// (Float32), surface (UInt8, 1 at the free surface). 2D frames have z = 0. `surface` may be
/// empty (then the array is left out); otherwise one tag per particle.
std::string vtuOf(const sim::ParticleFrame& frame, const std::vector<std::uint8_t>& surface);

/// The CSV of a frame: x,y,z,vx,vy,vz,rho,p,surface (9 significant digits).
std::string particleCsvOf(const sim::ParticleFrame& frame,
                          const std::vector<std::uint8_t>& surface);

/// The PVD collection listing (time, file name) pairs in order.
std::string pvdOf(const std::vector<std::pair<double, std::string>>& entries);

/// What readVtu() gets back.
struct VtuContents {
  std::vector<Eigen::Vector3f> positions, velocities;
  std::vector<float> densities, pressures;
  std::vector<std::uint8_t> surface;
};
/// Reads a VTU written by vtuOf() (raw appended data, UInt64 headers). Throws InputError on
/// anything else or a truncated file.
VtuContents readVtu(const std::filesystem::path& path);

/// Reads a PVD collection: (timestep, file) per DataSet. Throws InputError.
std::vector<std::pair<double, std::string>> readPvd(const std::filesystem::path& path);

}  // namespace sluice::app
