#pragma once
// A checked view of one YAML mapping: typed getters with ranges, every key read is marked, and
// finish() rejects the keys nobody read. Each error names file, dotted key and line.
//
// The readers of the config formats (src/core/config/config.cpp, the experiment, sweep and
// hardware spec readers) use it; nothing downstream of a parsed config does. yaml-cpp stays out
// of this header: the node is held behind a pointer, and YAML::Node is only declared, for the
// three entry points a reader needs the tree for (load_yaml, the constructor and raw()). A
// translation unit that calls those includes yaml-cpp itself; one that only reads typed values
// needs nothing of yaml-cpp.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "duav/error.hpp"

namespace YAML {
class Node;
}

namespace duav {

struct NumberRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;
  bool max_exclusive = false;
  static NumberRange positive() { return {0.0, std::numeric_limits<double>::infinity(), true}; }
  static NumberRange non_negative() { return {0.0, std::numeric_limits<double>::infinity()}; }
  static NumberRange any() { return {}; }
  static NumberRange closed(double lo, double hi) { return {lo, hi}; }
};

/// Where values came from: a file, or a --set override (reported as such).
struct ConfigOrigin {
  std::string file;
  std::set<std::string> overridden_keys;  ///< dotted keys set by --set
};

/// Most nodes a configuration document may hold, an alias counted each time it is used: the
/// configs are a few hundred nodes, and a document of aliases of aliases would otherwise expand
/// exponentially in every walk of the tree (the duplicate-key check, the effective-config echo).
constexpr std::size_t kMaxYamlNodes = 100000;

/// Parses YAML text into a tree. Throws ConfigError naming `source` (and the line) for a syntax
/// error, for a key given twice in one mapping at any depth (yaml-cpp would silently keep the
/// first; the error names the key and both lines), and for more than kMaxYamlNodes nodes.
YAML::Node load_yaml(const std::string& text, const std::string& source);

class ConfigSection {
 public:
  /// A view of `node` (a mapping, or null/undefined for an absent section) at dotted `path`.
  ConfigSection(const YAML::Node& node, std::shared_ptr<const ConfigOrigin> origin,
                std::string path);
  ConfigSection(const ConfigSection& other);
  ConfigSection(ConfigSection&& other) noexcept;
  ConfigSection& operator=(const ConfigSection& other);
  ConfigSection& operator=(ConfigSection&& other) noexcept;
  ~ConfigSection();

  bool has(const std::string& key) const;
  double number(const std::string& key, double fallback, NumberRange range = NumberRange::any());
  std::int64_t integer(const std::string& key, std::int64_t fallback, std::int64_t min,
                       std::int64_t max);
  bool boolean(const std::string& key, bool fallback);
  std::string string(const std::string& key, const std::string& fallback);
  /// A string that names one folder (run and sweep names become output folders): non-empty, not
  /// "." or "..", at most 200 characters, no '/', '\\' or control characters, so that it can
  /// never reach outside the folder it is put in.
  std::string folder_name(const std::string& key, const std::string& fallback);
  std::vector<double> numbers(const std::string& key, const std::vector<double>& fallback);
  template <typename Enum>
  Enum choice(const std::string& key, Enum fallback,
              const std::vector<std::pair<std::string, Enum>>& names);

  /// A nested mapping (absent: an empty section, so every getter falls back).
  ConfigSection section(const std::string& key);
  /// A sequence of mappings.
  std::vector<ConfigSection> sections(const std::string& key);
  /// The raw node of a key (marked as read).
  YAML::Node raw(const std::string& key);

  /// Throws for the first key of this mapping that no getter read.
  void finish() const;

  [[noreturn]] void fail(const std::string& key, const std::string& message) const;
  std::string dotted(const std::string& key) const;
  int line_of(const std::string& key) const;

 private:
  struct Impl;  ///< holds the YAML::Node (config_reader.cpp)
  YAML::Node child(const std::string& key);
  std::string describe_choices(const std::vector<std::string>& names) const;
  std::unique_ptr<Impl> node_;
  std::shared_ptr<const ConfigOrigin> origin_;
  std::string path_;
  std::set<std::string> read_;
};

template <typename Enum>
Enum ConfigSection::choice(const std::string& key, Enum fallback,
                           const std::vector<std::pair<std::string, Enum>>& names) {
  if (!has(key)) {
    read_.insert(key);
    return fallback;
  }
  const std::string value = string(key, "");
  std::vector<std::string> all;
  for (const auto& [name, e] : names) {
    if (name == value) return e;
    all.push_back(name);
  }
  fail(key, "unknown value '" + value + "'; expected one of " + describe_choices(all));
}

}  // namespace duav
