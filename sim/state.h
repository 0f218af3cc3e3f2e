#pragma once
/// @file
/// SolverState: everything a solver needs to continue a run bit for bit, as a list of named,
/// typed arrays (scalars are arrays of one). The solver fills and reads it; app/ turns it into a
/// checkpoint file (docs/cache-format.md) and knows nothing of what the names mean. A solver
/// that gains state (a new particle attribute, a counter) adds an array here, and a checkpoint
/// without it is refused on restore instead of being continued wrongly.

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "common/errors.h"

namespace sluice::sim {

/// Element type of a StateArray (the numbers are the file format's type codes).
enum class ElementType : std::uint8_t { U8 = 1, U32 = 2, U64 = 3, F32 = 4, F64 = 5 };

/// Bytes per element of `type`; 0 for a code that is not an ElementType.
constexpr std::size_t elementSize(ElementType type) {
  switch (type) {
    case ElementType::U8:
      return 1;
    case ElementType::U32:
      return 4;
    case ElementType::U64:
    case ElementType::F64:
      return 8;
    case ElementType::F32:
      return 4;
  }
  return 0;
}

template <class T>
constexpr ElementType elementTypeOf();
template <>
constexpr ElementType elementTypeOf<std::uint8_t>() {
  return ElementType::U8;
}
template <>
constexpr ElementType elementTypeOf<std::uint32_t>() {
  return ElementType::U32;
}
template <>
constexpr ElementType elementTypeOf<std::uint64_t>() {
  return ElementType::U64;
}
template <>
constexpr ElementType elementTypeOf<float>() {
  return ElementType::F32;
}
template <>
constexpr ElementType elementTypeOf<double>() {
  return ElementType::F64;
}

/// One named array: `count` elements of `type`, as raw little-endian bytes.
struct StateArray {
  std::string name;
  ElementType type = ElementType::U8;
  std::uint64_t count = 0;
  std::vector<unsigned char> bytes;  ///< count * elementSize(type)
};

/// A list of named arrays in a fixed order (the order the writer added them).
struct SolverState {
  std::vector<StateArray> arrays;

  /// Appends `count` elements of T starting at `data`.
  template <class T>
  void put(std::string name, const T* data, std::size_t count) {
    StateArray a;
    a.name = std::move(name);
    a.type = elementTypeOf<T>();
    a.count = count;
    a.bytes.resize(count * sizeof(T));
    if (count > 0) std::memcpy(a.bytes.data(), data, count * sizeof(T));
    arrays.push_back(std::move(a));
  }
  template <class T>
  void put(std::string name, const std::vector<T>& values) {
    put(std::move(name), values.data(), values.size());
  }
  template <class T>
  void putScalar(std::string name, T value) {
    put(std::move(name), &value, 1);
  }

  /// The array called `name`, or nullptr.
  const StateArray* find(const std::string& name) const {
    const auto it = std::find_if(arrays.begin(), arrays.end(),
                                 [&](const StateArray& a) { return a.name == name; });
    return it == arrays.end() ? nullptr : &*it;
  }

  /// Copies array `name` (of element type T, `count` elements when count >= 0) into `out`
  /// (resized). Throws InputError naming the array when it is missing or of another shape.
  template <class T>
  void get(const std::string& name, T* out, std::size_t count) const {
    const StateArray& a = require<T>(name);
    if (a.count != count) {
      throw InputError("state array '" + name + "' has " + std::to_string(a.count) +
                       " elements, expected " + std::to_string(count));
    }
    if (count > 0) std::memcpy(out, a.bytes.data(), count * sizeof(T));
  }
  template <class T>
  std::vector<T> get(const std::string& name) const {
    const StateArray& a = require<T>(name);
    std::vector<T> out(a.count);
    if (a.count > 0) std::memcpy(out.data(), a.bytes.data(), a.count * sizeof(T));
    return out;
  }
  template <class T>
  T getScalar(const std::string& name) const {
    T value{};
    get(name, &value, 1);
    return value;
  }

 private:
  template <class T>
  const StateArray& require(const std::string& name) const {
    const StateArray* a = find(name);
    if (!a) throw InputError("state array '" + name + "' is missing");
    if (a->type != elementTypeOf<T>() || a->bytes.size() != a->count * sizeof(T))
      throw InputError("state array '" + name + "' has the wrong element type");
    return *a;
  }
};

}  // namespace sluice::sim
