#pragma once
/// @file
/// SHA-256 (FIPS 180-4), small and dependency-free: run.json records the hash of the scene file
/// so a result can be traced to the exact bytes that produced it.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace sluice::app {

/// Incremental SHA-256: update() any number of times, then digest() once.
class Sha256 {
 public:
  Sha256();
  /// Feeds more message bytes.
  void update(std::string_view bytes);
  /// Pads, finishes and returns the 32-byte digest. The object must not be updated afterwards.
  std::array<std::uint8_t, 32> digest();

 private:
  void compress(const std::uint8_t* block);

  std::array<std::uint32_t, 8> mState;
  std::array<std::uint8_t, 64> mBuffer{};
  std::size_t mBufferSize = 0;
  std::uint64_t mLengthBytes = 0;
};

/// SHA-256 of `bytes` as 64 lowercase hex digits.
std::string sha256Hex(std::string_view bytes);

}  // namespace sluice::app
