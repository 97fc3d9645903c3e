#pragma once
// One error hierarchy for the whole product. Per-step outcomes that are part of normal operation
// (saturation, rate limiting, a stuck vehicle) are status enums, never exceptions; an exception
// means the experiment cannot go on.

#include <stdexcept>
#include <string>

namespace duav {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad user input: a config file, a --set override or a command-line value. `duav_run` exits 2.
class ConfigError : public Error {
 public:
  /// line is 1-based; 0 when the value did not come from a file line (e.g. --set).
  ConfigError(std::string file, std::string key, int line, const std::string& message)
      : Error(format(file, key, line, message)),
        file_(std::move(file)),
        key_(std::move(key)),
        line_(line) {}

  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  int line() const { return line_; }

 private:
  static std::string format(const std::string& file, const std::string& key, int line,
                            const std::string& message) {
    std::string where = file;
    if (line > 0) where += ":" + std::to_string(line);
    if (!key.empty()) where += ": key '" + key + "'";
    return where + ": " + message;
  }
  std::string file_;
  std::string key_;
  int line_;
};

/// The ODE solver failed (CVODE returned an error flag). `duav_run` exits 1.
class SolverError : public Error {
 public:
  SolverError(const std::string& message, int flag)
      : Error(message + " (CVODE flag " + std::to_string(flag) + ")"), flag_(flag) {}
  int flag() const { return flag_; }

 private:
  int flag_;
};

/// The serial link to the rig failed: open, framing storm, version mismatch, lost link.
class SerialError : public Error {
 public:
  using Error::Error;
};

/// A safety limit was violated or the run was interrupted; the rig has been brought down.
class SafetyError : public Error {
 public:
  using Error::Error;
};

}  // namespace duav
