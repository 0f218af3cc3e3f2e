#pragma once
/// @file
/// Internal to sluice::surface (includes OpenVDB): a leaf and its neighbours' margins as one dense
/// block, for the stencils of the smoothing and the mesher.

#include <openvdb/openvdb.h>

namespace sluice::surface::detail {

/// A leaf's values and the margins its stencil reads from the neighbour leaves, `Lo` voxels below
/// and `Hi` above, as one dense block of (8 + Lo + Hi)^3 floats (index ((x + Lo) * side + y + Lo)
/// * side + z + Lo for the leaf's local x, y, z in -Lo .. 7 + Hi). Only the neighbours across at
/// most `Axes` faces are gathered: 1, the six face slabs (the cross of the WENO5 stencil); 2, also
/// the twelve edge columns (the curvature stencil's mixed differences). A missing neighbour leaf is
/// one tile value.
template <int Lo, int Hi, int Axes>
class LeafBlock {
 public:
  using Leaf = openvdb::FloatTree::LeafNodeType;
  using Accessor = openvdb::tree::ValueAccessor<const openvdb::FloatTree>;
  static constexpr int kSide = 8 + Lo + Hi;

  void gather(const Leaf& leaf, Accessor& acc) {
    const float* self = leaf.buffer().data();
    for (int x = 0; x < 8; ++x)
      for (int y = 0; y < 8; ++y)
        copyRun<8>(self + x * 64 + y * 8, mV + at(x, y, 0));
    gatherMargins(leaf.origin(), acc);
  }

  /// The block around the leaf at `origin` (a multiple of 8), which may be a tile: then its
  /// voxels are the tile's value. `below` false leaves the margins below the leaf as they were.
  void gather(const openvdb::Coord& origin, Accessor& acc, bool below = true) {
    if (const Leaf* leaf = acc.probeConstLeaf(origin)) {
      const float* self = leaf->buffer().data();
      for (int x = 0; x < 8; ++x)
        for (int y = 0; y < 8; ++y)
          copyRun<8>(self + x * 64 + y * 8, mV + at(x, y, 0));
    } else {
      const float tile = acc.getValue(origin);
      for (int x = 0; x < 8; ++x)
        for (int y = 0; y < 8; ++y)
          fillRun<8>(tile, mV + at(x, y, 0));
    }
    gatherMargins(origin, acc, below);
  }

  static int at(int x, int y, int z) { return ((x + Lo) * kSide + y + Lo) * kSide + z + Lo; }
  const float* data() const { return mV; }

 private:
  void gatherMargins(const openvdb::Coord& o, Accessor& acc, bool below = true) {
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c) {
          const int across = (a != 0) + (b != 0) + (c != 0);
          if (across == 0 || across > Axes || (!below && (a < 0 || b < 0 || c < 0))) continue;
          const openvdb::Coord no = o.offsetBy(8 * a, 8 * b, 8 * c);
          const Leaf* nb = acc.probeConstLeaf(no);
          const float tile = nb ? 0.0f : acc.getValue(no);
          const float* d = nb ? nb->buffer().data() : nullptr;
          // Window range along one axis for neighbour offset k: the margin below, the leaf,
          // or the margin above.
          const auto lo = [](int k) { return k < 0 ? -Lo : k == 0 ? 0 : 8; };
          const auto hi = [](int k) { return k < 0 ? 0 : k == 0 ? 8 : 8 + Hi; };
          // z runs, contiguous in the leaf and in the window.
          const int z0 = lo(c);
          for (int x = lo(a); x < hi(a); ++x)
            for (int y = lo(b); y < hi(b); ++y) {
              float* w = mV + at(x, y, z0);
              if (d) {
                const float* from = d + ((x + 8) % 8) * 64 + ((y + 8) % 8) * 8 + (z0 + 8) % 8;
                c == 0 ? copyRun<8>(from, w) : c < 0 ? copyRun<Lo>(from, w) : copyRun<Hi>(from, w);
              } else {
                c == 0 ? fillRun<8>(tile, w) : c < 0 ? fillRun<Lo>(tile, w) : fillRun<Hi>(tile, w);
              }
            }
        }
  }
  // Runs of a length known at compile time, copied inline (std::copy_n of a run length known
  // only at run time was a memmove call per run: 3.5 % of the filter chain's CPU time).
  template <int N>
  static void copyRun(const float* from, float* to) {
    for (int k = 0; k < N; ++k)
      to[k] = from[k];
  }
  template <int N>
  static void fillRun(float v, float* to) {
    for (int k = 0; k < N; ++k)
      to[k] = v;
  }

  float mV[kSide * kSide * kSide];
};

/// The block with margins of `Pad` voxels on every side.
template <int Pad, int Axes>
using LeafWindow = LeafBlock<Pad, Pad, Axes>;

}  // namespace sluice::surface::detail
