#pragma once
// One error hierarchy for the whole product: every exception duav throws is a duav::Error, so a
// caller catches one type. Per-step outcomes that are part of normal operation (saturation, rate
// limiting, a stuck vehicle) are status enums, never exceptions; an exception means the
// experiment cannot go on. Which type to throw:
//   - ConfigError: a value the user wrote (a config file, a --set override, a command-line
//     value) is wrong. Raised where the value is read and validated (ConfigSection, the spec
//     readers), naming file, dotted key and line; `duav_run` exits 2 before writing anything.
//     Every value of a config is validated there, before any constructor sees it.
//   - InvalidArgument: a library function or constructor was called in C++ with arguments that
//     break its documented precondition (a user building a controller, plant or reference in
//     code). From a config this cannot happen, the reader having refused the value first, so it
//     marks a programming error; `duav_run` reports it as an internal error and exits 1.
//   - SolverError, SerialError, SafetyError: the solver, the link to the rig or a safety limit
//     failed while running; plain Error: any other failure at run time (a file that cannot be
//     written, a fit the data do not determine). `duav_run` exits 1.
// Throw none of the bare std:: exceptions (std::invalid_argument and the like).

#include <stdexcept>
#include <string>
#include <utility>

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

/// A precondition of a library call is violated (see above: a programming error, never bad input
/// from a config). Not also a std::invalid_argument: that is a std::logic_error, and a class with
/// both a std::runtime_error and a std::logic_error base holds two std::exception bases, so
/// `catch (const std::exception&)` would no longer catch it.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

/// The ODE solver failed (CVODE or ARKODE returned an error flag; the message names which).
/// `duav_run` exits 1.
class SolverError : public Error {
 public:
  SolverError(const std::string& message, int flag)
      : Error(message + " (SUNDIALS flag " + std::to_string(flag) + ")"), flag_(flag) {}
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
