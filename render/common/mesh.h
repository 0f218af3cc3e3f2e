#pragma once
/// @file
/// Triangle mesh handed from surface reconstruction to the renderer. Plain value type.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace sluice::render {

/// std::allocator, except that resize() leaves new elements of trivial types uninitialised
/// (default-, not value-initialised): the reconstruction sizes a mesh's arrays first and fills
/// every element in parallel, and zeroing them first would touch all their pages on one thread
/// (on 2 cores, a page fault costs about as much as writing the page).
template <class T>
struct DefaultInitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = DefaultInitAllocator<U>;
  };
  DefaultInitAllocator() = default;
  template <class U>
  DefaultInitAllocator(const DefaultInitAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

using Triangle = std::array<std::uint32_t, 3>;
/// A mesh's triangles (see DefaultInitAllocator).
using TriangleList = std::vector<Triangle, DefaultInitAllocator<Triangle>>;

/// Indexed triangle mesh in world coordinates (metres). Triangles are wound counter-clockwise
/// seen from outside the fluid (OpenGL's default front face); normals point out of the fluid.
struct Mesh {
  std::vector<Eigen::Vector3f> vertices;  ///< m
  /// Unit, one per vertex. May be empty (or any other size than vertices): the renderer then
  /// computes area-weighted normals (render/common/mesh_normals.h).
  std::vector<Eigen::Vector3f> normals;
  TriangleList triangles;

  bool empty() const { return triangles.empty(); }
};

}  // namespace sluice::render
