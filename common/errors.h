#pragma once
/// @file
/// Typed exceptions shared by every module. Libraries throw these; only app/ catches them and
/// maps them to exit codes (see README: 0 success, 1 other failure, 2 bad input, 3 numerical).

#include <stdexcept>
#include <string>
#include <vector>

namespace sluice {

/// Base of every Sluice exception.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad input: scene, arguments, output folder, unreadable or unwritable file. Exit code 2.
class InputError : public Error {
 public:
  explicit InputError(const std::string& message) : Error(message), mMessages{message} {}
  /// Several problems at once (all errors of one scene file are reported together).
  explicit InputError(std::vector<std::string> messages)
      : Error(join(messages)), mMessages(std::move(messages)) {}
  const std::vector<std::string>& messages() const { return mMessages; }

 private:
  static std::string join(const std::vector<std::string>& messages) {
    std::string out;
    for (const auto& m : messages) {
      if (!out.empty()) out += '\n';
      out += m;
    }
    return out;
  }
  std::vector<std::string> mMessages;
};

/// The simulation state went non-finite or blew up. Exit code 3.
class NumericalError : public Error {
 public:
  using Error::Error;
};

}  // namespace sluice
